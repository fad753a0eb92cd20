"""The interference (SAFE, ZZENF) diagram of one tuned stage at one speed: its blade-family frequencies
against nodal diameter in the rotating frame, the engine orders folded onto the nodal diameters they
excite, and the coincidences.

A stationary disturbance of k lobes (engine order k) seen by a stage of N identical, evenly spaced
blades loads blade j with the phase 2πkj/N: the travelling wave of nodal diameter n ≡ ±k (mod N), n in
0..⌊N/2⌋ (``engine_order_nodal_diameter``), at kΩ in the rotating frame. A coincidence is a blade-family
frequency at that nodal diameter within ``tolerance`` (relative) of kΩ/2π.

The frequencies are the cyclic method's (studies.modes, method "cyclic": every blade-family mode comes
with its exact nodal diameter); nothing is derived again here. On the rigid-disk model the ND ≥ 2 modes
leave the disk at rest: they are the clamped rotating blade's, the same at every ND ≥ 2 (flat lines);
only ND 0 and 1 couple to the shaft's torsion, axial motion, lateral motion and tilt.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import xarray as xr

from ..errors import ConfigError
from ..model.system import System, load_system
from ..units import RPM
from .modes import modes_at

# frequencies of one nodal diameter this close (relative) are one (the ±n travelling waves, the copies)
SAME_FREQUENCY = 1e-9
TUNED_STAGE = "a tuned stage (identical, evenly spaced blades): nodal diameters need cyclic symmetry"
FLAT_NOTE = ("rigid disk: the ND >= 2 lines are flat, the clamped rotating blade's frequencies; "
             "only ND 0 and 1 couple to the shaft")


def engine_order_nodal_diameter(order: int, n_blades: int) -> int:
    """The nodal diameter that engine order ``order`` excites on ``n_blades`` blades: n ≡ ±k (mod N), 0 ≤ n ≤ N/2."""
    if n_blades < 1:
        raise ValueError(f"a stage needs at least one blade, not {n_blades}")
    rest = int(order) % int(n_blades)
    return min(rest, n_blades - rest)


def tuned(blades) -> bool:
    """Whether these blades are identical and evenly spaced (cyclic symmetry: exact nodal diameters)."""
    first = replace(blades[0], angle_deg=0.0)
    step = np.diff(np.unwrap(np.deg2rad([b.angle_deg for b in blades] + [blades[0].angle_deg + 360.0])))
    return (all(replace(b, angle_deg=0.0) == first for b in blades)
            and np.allclose(step, 2 * np.pi / len(blades), rtol=0.0, atol=1e-9))


def interference(system: System | str | Path, speed_rpm: float, stage: int = 1, orders=range(1, 61),
                 tolerance: float = 0.05) -> xr.Dataset:
    """The interference diagram of ``stage`` (from 1) at ``speed_rpm``: ``frequency_hz`` (nodal_diameter,
    blade_mode) in the rotating frame, lowest first, NaN-padded; the ``orders``' nodal diameters and
    frequencies kΩ/2π; the coincidences (order, ND, frequency, relative detuning (f − kΩ/2π)/(kΩ/2π))."""
    system = load_system(system)
    if not 1 <= stage <= len(system.stages):
        raise ConfigError("--stage", stage, f"a stage from 1 to {len(system.stages)}")
    if not (np.isfinite(speed_rpm) and speed_rpm > 0):
        raise ConfigError("--speed-rpm", speed_rpm, "a positive speed (rev/min): engine orders need rotation")
    if not (np.isfinite(tolerance) and 0 < tolerance < 1):
        raise ConfigError("--tolerance", tolerance, "a relative tolerance between 0 and 1")
    orders = np.asarray(list(orders), dtype=int)
    blades = system.stages[stage - 1].blades
    n_blades = blades.count
    if n_blades < 3:
        raise ConfigError("--stage", stage, "a stage of 3 or more blades (nodal diameters need a cyclic stage)")
    if not tuned(blades.blades):     # else the cyclic method's NDs of this stage are dominant waves, not exact
        raise ConfigError("--stage", stage, TUNED_STAGE)
    modes = modes_at(system, speed_rpm, method="cyclic")
    ours = (modes.nodal_diameter >= 0) & (modes.mode_stage == stage)
    per_nd = []
    for nd in range(n_blades // 2 + 1):
        found = np.sort(np.abs(modes.rotating_hz[ours & (modes.nodal_diameter == nd)]))
        distinct = found[np.r_[True, np.diff(found) > SAME_FREQUENCY * found[1:]]] if found.size else found
        per_nd.append(distinct)
    width = max(len(f) for f in per_nd)
    table = np.full((len(per_nd), width), np.nan)
    for nd, f in enumerate(per_nd):
        table[nd, :len(f)] = f
    # each frequency's blade family: the nearest (in log) of the highest ND's, where for N >= 4 the blade
    # alone vibrates; the ND 0 and 1 lines split from it by their coupling to the shaft
    anchors = per_nd[-1]
    family = np.where(np.isfinite(table), 1 + np.argmin(np.abs(np.log(np.where(np.isfinite(table), table, 1.0))[..., None]
                                                             - np.log(anchors)), axis=-1), 0)
    order_nd = np.array([engine_order_nodal_diameter(k, n_blades) for k in orders], dtype=int)
    order_hz = orders * speed_rpm * RPM / (2 * np.pi)
    hits = [(k, nd, f, (f - fk) / fk) for k, nd, fk in zip(orders, order_nd, order_hz)
            for f in per_nd[nd] if abs(f - fk) <= tolerance * fk]
    hit = np.array(hits, dtype=float).reshape(-1, 4)
    return xr.Dataset(
        {
            "frequency_hz": (("nodal_diameter", "blade_mode"), table,
                             {"units": "Hz", "long_name": "blade-family frequency, rotating frame"}),
            "blade_family": (("nodal_diameter", "blade_mode"), family,
                             {"long_name": "blade family (1: lowest; 0: no mode)"}),
            "order_nodal_diameter": ("order", order_nd, {"long_name": "nodal diameter the engine order excites"}),
            "order_frequency_hz": ("order", order_hz, {"units": "Hz", "long_name": "k·Ω/2π, rotating frame"}),
            "coincidence_order": ("coincidence", hit[:, 0].astype(int)),
            "coincidence_nodal_diameter": ("coincidence", hit[:, 1].astype(int)),
            "coincidence_frequency_hz": ("coincidence", hit[:, 2], {"units": "Hz"}),
            "coincidence_detuning": ("coincidence", hit[:, 3], {"long_name": "(f - kΩ/2π)/(kΩ/2π)"}),
        },
        coords={"nodal_diameter": np.arange(len(per_nd)), "blade_mode": np.arange(1, width + 1), "order": orders},
        attrs={"system": system.name, "stage": stage, "n_blades": n_blades, "speed_rpm": float(speed_rpm),
               "tolerance": float(tolerance), "method": modes.method, "note": FLAT_NOTE},
    )
