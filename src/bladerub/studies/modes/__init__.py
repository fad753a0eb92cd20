"""Modal analysis of a system at a speed: one entry point, ``modes_at``, which returns a ``ModeSet``.

The floors, each importing only those below it:

1. ``solve``: the model with its bearings at the speed, the exact method the equations allow
   (rotating frame, the cyclic split of tuned stages, Floquet) or the paper's frozen one, the modes as
   periodic ones q = e^{λt}P(Ωt);
2. ``content``: what the rotating and the fixed frame see of them (frequencies, per-DOF energy,
   whirl, nodal diameters), from samples of P or in closed form from rotating-frame eigenpairs;
3. ``mode_set``: the ModeSet, built once from that content: frequencies in each frame, damping and
   stability, family, stage, nodal diameter, multiplicity, whirl, energy shares, shapes;
4. ``diagram``: a whole Campbell diagram's ModeSets at once on the rotating frame's speed polynomial;
5. ``at_speed``: ``modes_at``, ``modes_reaching`` (the modes a feature up to a frequency may lie near),
   the labelled Dataset of ``natural_modes``, ``stability_onset``.

The Campbell diagram (``studies.campbell``), the accuracy check, the result files' natural
frequencies and the sweeps read a ModeSet instead of deriving any of it again.
"""

from .at_speed import growth_at, modes_at, modes_reaching, natural_modes, stability_onset
from .mode_set import FAMILY_TEXT, ModeSet, classify, energy_shares

__all__ = ["FAMILY_TEXT", "ModeSet", "classify", "energy_shares", "growth_at", "modes_at", "modes_reaching",
           "natural_modes", "stability_onset"]
