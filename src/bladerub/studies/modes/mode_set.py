"""The third floor: ``ModeSet``, the one description of a set of modes that every analysis reads.

A ModeSet holds, along the mode, what is known of each: its exponent λ and frequency in its own
frame, in the rotating frame and in the fixed one, its damping and stability, its family, stage,
nodal diameter, multiplicity, whirl and energy shares, and its shape at θ = 0. It is built once, by
``describe_modes`` from samples of P(θ) (any method) or ``mode_set`` from the closed forms of the
rotating frame (``diagram``), and read by ``modes``, ``campbell``, the features, the accuracy check and
the sweeps, which re-derive none of it.

A family comes from the mode's kinetic energy: the shares of the rotor's axial, torsional and
lateral DOFs, of the blades and of the disk's tilt (``energy_shares``, ``classify``); a rigid-body motion (a
free twist, λ = 0, reported by every method alike: ``rigid_body_set``) is "rigid twist" (``ModeSet.rigid``). The
multiplicity counts the modes of the same speed and family whose frequencies agree to
REPEATED_FREQUENCY: a lateral pair at rest (×2), the blade-only modes of a tuned stage of N blades on
its rigid disk (×(N − 3): nodal diameters 2 to N/2 share the clamped blade's frequency). Within such a
repeated frequency the solver may return any mixture of the shapes, so a mode's nodal diameter
(its dominant wave) is then one of the NDs the repeated frequency holds, not a property of it; the cyclic
methods return every blade-only mode as one travelling wave, whose ND is exact, and count the copies they
leave out beyond the modes asked for.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace

import numpy as np

from ...model.assembly import RotorModel
from ...solvers.modal.cyclic import CyclicModes
from ...solvers.modal.eigen import damped_frequency_hz, damping_ratio, natural_frequency_hz, normalised
from ...solvers.modal.periodic_modes import PeriodicModes
from .solve import CONSTANT_SAMPLES
from .content import blade_only_content, frame_frequencies, nodal_diameters, per_dof_energy, whirl_ratios

FAMILY_TEXT = {
    "axial": "axial vibration",
    "lateral": "conical/lateral mode of the rotor",
    "torsional": "torsional vibration",
    "disk-swing": "swing of the disk",
    "blade-blade": "blade-blade mode (blades only)",
    "lateral+blade": "rotor lateral + blade bending",
    "torsional+blade": "rotor torsion + blade bending",
    "axial+blade": "rotor axial + blade",
    "rigid twist": "rigid-body twist (no torsional restraint): 0 Hz, strains nothing",
    "rigid axial": "rigid-body axial motion: 0 Hz, strains nothing",
    "rigid lateral": "rigid-body lateral motion: 0 Hz, strains nothing",
}
# a rigid-body motion's family from the rotor family its energy gives
RIGID_FAMILY = {"torsional": "rigid twist", "axial": "rigid axial"}
DISK_SWING_SHARE = 0.05
LATERAL_FAMILIES = ("lateral", "disk-swing", "lateral+blade")

# A mode whose rotor DOFs hold less than this share of its kinetic energy moves the blades alone
# (for identical evenly spaced blades such modes leave the disk exactly at rest).
BLADE_ONLY_ROTOR_SHARE = 1e-4
# From this blade share on, a rotor mode is a coupled rotor-blade mode: the blades' own
# deformation holds a quarter of the kinetic energy or more.
COUPLED_BLADE_SHARE = 0.25


def energy_shares(model: RotorModel, per_dof: np.ndarray) -> dict[str, np.ndarray]:
    """Split of each mode's mass-weighted content (``per_dof`` (mode, DOF), Re(φ̄ ⊙ Mφ)) between blades and
    the rotor's axial, torsional, lateral DOFs: one array along the mode per share.

    ``blade_stage_k`` is the share of stage k's blades; ``disk_tilt`` and ``disk_translation``
    are those of the bladed disk that tilts most (of any disk where none carries blades).
    """
    total = per_dof.sum(axis=1)
    dofs = model.dofs
    shaft = dofs.part == "shaft"

    def share(where):
        return per_dof[:, where].sum(axis=1) / total

    shares = {
        "blade": share(~shaft),
        "axial": share(shaft & (dofs.kind == "Z")),
        "torsion": share(shaft & (dofs.kind == "TZ")),
        "lateral": share(shaft & np.isin(dofs.kind, ("X", "Y", "TX", "TY"))),
    }
    for k in range(1, len(model.system.stages) + 1):
        shares[f"blade_stage_{k}"] = share(dofs.stage == k)
    disks = model.system.stage_disks or model.system.disks[:1]
    tilt = translation = np.zeros(len(total))
    for disk in disks:
        at_disk = shaft & (dofs.number == disk.node)
        disk_tilt = share(at_disk & np.isin(dofs.kind, ("TX", "TY")))
        larger = disk_tilt >= tilt
        tilt = np.where(larger, disk_tilt, tilt)
        translation = np.where(larger, share(at_disk & np.isin(dofs.kind, ("X", "Y"))), translation)
    shares["disk_tilt"] = tilt
    shares["disk_translation"] = translation
    return shares


def blade_stage(shares: dict[str, np.ndarray], families: np.ndarray) -> np.ndarray:
    """The stage whose blades a blade family's mode moves most (from 1); 0 for a rotor mode."""
    stages = sorted((k for k in shares if k.startswith("blade_stage_")), key=lambda k: int(k.rsplit("_", 1)[1]))
    if not stages:
        return np.zeros(len(families), dtype=int)
    most = 1 + np.argmax(np.stack([shares[k] for k in stages]), axis=0)
    return np.where(["blade" in f for f in families], most, 0).astype(int)


def classify(shares: dict[str, np.ndarray]) -> np.ndarray:
    """Each mode's family (FAMILY_TEXT) from its energy shares."""
    rotor = np.stack([shares[k] for k in ("axial", "torsion", "lateral")])
    dominant = np.argmax(rotor, axis=0)        # the first of equal ones, as max() of a dict
    rotor_total = np.clip(rotor, 0.0, None).sum(axis=0)
    # the disk swings when its tilt holds a noticeable share of the kinetic energy, and more
    # than its translation does
    swing = shares["disk_tilt"] > np.maximum(shares["disk_translation"], DISK_SWING_SHARE)
    alone = np.array(["axial", "torsional", "disk-swing"], dtype=object)[np.where(dominant == 2, 2, dominant)]
    alone[(dominant == 2) & ~swing] = "lateral"
    coupled = np.array(["axial+blade", "torsional+blade", "lateral+blade"], dtype=object)[dominant]
    family = np.where(shares["blade"] > COUPLED_BLADE_SHARE, coupled, alone)
    family[rotor_total < BLADE_ONLY_ROTOR_SHARE] = "blade-blade"
    return family.astype(object)
# a mode counts as stable while Re(λ) stays below this share of |λ| (round-off of undamped modes)
MARGINAL_GROWTH = 1e-7
# frequencies this close (relative) are one repeated frequency: above the Floquet method's tolerance
# (a few 1e-6), far below the splitting of any two distinct modes of a real rotor (the rig's closest,
# the blade-blade and the rotor-lateral + blade bending modes, differ by 2e-3)
REPEATED_FREQUENCY = 1e-5


@dataclass(frozen=True)
class ModeSet:
    """Modes along one axis (index ``i`` of every array is mode ``i``), of one speed or gathered from many.

    ``speed`` (rad/s) is one per mode; ``stationary_hz`` is (mode, component), NaN-padded, strongest first,
    all NaN where the shaft stays at rest; ``stage_blade_energy_share`` is (mode, stage); ``shapes`` is
    (dof, mode), complex, normalised; ``method`` the exact or frozen analysis that found them.
    """

    method: str
    speed: np.ndarray
    exponent: np.ndarray
    frequency_hz: np.ndarray
    rotating_hz: np.ndarray
    stationary_hz: np.ndarray
    nodal_diameter: np.ndarray
    damping_ratio: np.ndarray
    stable: np.ndarray
    family: np.ndarray
    whirl: np.ndarray
    whirl_ratio: np.ndarray
    blade_energy_share: np.ndarray
    mode_stage: np.ndarray
    stage_blade_energy_share: np.ndarray
    multiplicity: np.ndarray
    shapes: np.ndarray

    def __len__(self) -> int:
        return len(self.exponent)

    @property
    def rigid(self) -> np.ndarray:
        """Which modes are rigid-body motions (family "rigid …": λ = 0, see rigid_body_set)."""
        return np.array([str(f).startswith("rigid") for f in self.family], dtype=bool)

    @property
    def damped_frequency_hz(self) -> np.ndarray:
        return damped_frequency_hz(self.exponent)

    @property
    def log_decrement(self) -> np.ndarray:
        """-2π Re(λ)/Im(λ) of each mode."""
        growth = self.damping_ratio
        return 2 * np.pi * growth / np.sqrt(np.clip(1 - growth**2, 1e-300, None))

    def take(self, index) -> "ModeSet":
        """The modes at ``index`` (an index array, a boolean mask or a slice), in that order."""
        picked = {f.name: getattr(self, f.name)[:, index] if f.name == "shapes" else getattr(self, f.name)[index]
                  for f in fields(self) if f.name != "method"}
        return replace(self, **picked)

    def first(self, count: int | None) -> "ModeSet":
        """The ``count`` lowest (all where None)."""
        return self if count is None else self.take(slice(0, count))

    def up_to(self, max_hz: float) -> "ModeSet":
        """The modes of frequency_hz up to max_hz."""
        return self.take(np.flatnonzero(self.frequency_hz <= max_hz))

    @property
    def repeated_group(self) -> np.ndarray:
        """Each mode's repeated frequency, numbered from 0 in the order of its first mode (repeated_groups)."""
        return repeated_groups(self.exponent, self.speed, self.family)


def joined(first: ModeSet, second: ModeSet) -> ModeSet:
    """The modes of ``first`` then those of ``second`` (``second``'s method)."""
    width = max(first.stationary_hz.shape[1], second.stationary_hz.shape[1])

    def both(name):
        a, b = getattr(first, name), getattr(second, name)
        if name == "shapes":
            return np.hstack([a, b])
        if name == "stationary_hz":
            a, b = (np.pad(x, ((0, 0), (0, width - x.shape[1])), constant_values=np.nan) for x in (a, b))
        return np.concatenate([a, b])

    return replace(second, **{f.name: both(f.name) for f in fields(second) if f.name != "method"})


def rigid_body_set(model: RotorModel, speed: float, method: str) -> ModeSet:
    """The rigid-body motions of the model (RotorModel.rigid_body_shapes: the modes the
    stiffness holds only at round-off, model.assembly.rigid_body_split) as modes at ``speed`` (rad/s): λ = 0, damping ratio 0, the
    family "rigid twist" (or "rigid axial", "rigid lateral"), the shape at rest. The same whichever method and
    solver found the others, which leave their round-off roots of these out (solve.elastic_modes)."""
    shapes = model.rigid_body_shapes.astype(complex)
    lam = np.zeros(shapes.shape[1], dtype=complex)
    modes = PeriodicModes(lam, np.repeat(shapes.T[:, None, :], CONSTANT_SAMPLES, axis=1), speed)
    found = describe_modes(model, modes, None, method, model.mass(0.0))
    family = np.array([RIGID_FAMILY.get(f, "rigid lateral") for f in found.family], dtype=object)
    return replace(found, family=family, multiplicity=multiplicities(lam, found.speed, family))


def with_rigid_body(model: RotorModel, modes: ModeSet, speed: float, count: int | None = None) -> ModeSet:
    """The model's rigid-body motions (rigid_body_set, at ``speed``, rad/s) first, then ``modes`` (of that
    speed), the ``count`` lowest of all; ``modes`` as it is where the model has none."""
    if not model.rigid_body_shapes.shape[1]:
        return modes
    return joined(rigid_body_set(model, speed, modes.method), modes).first(count)


def repeated_groups(lam: np.ndarray, speed: np.ndarray, families: np.ndarray) -> np.ndarray:
    """Each mode's repeated frequency, numbered from 0 by its first mode: modes of the same speed and family
    whose neighbours in |λ| lie within REPEATED_FREQUENCY of each other share one."""
    size = np.abs(lam)
    group = np.arange(len(lam))
    members_of: dict = {}
    for i, key in enumerate(zip(np.broadcast_to(speed, size.shape).tolist(), families.tolist())):
        members_of.setdefault(key, []).append(i)
    for members in members_of.values():
        if len(members) < 2:
            continue
        members = np.array(members)[np.argsort(size[members], kind="stable")]
        ordered = size[members]
        run = np.cumsum(np.concatenate([[True], np.diff(ordered) > REPEATED_FREQUENCY * ordered[1:]]))
        for r in np.unique(run):
            together = members[run == r]
            group[together] = together.min()
    _, first = np.unique(group, return_inverse=True)
    return first


def multiplicities(lam: np.ndarray, speed: np.ndarray, families: np.ndarray) -> np.ndarray:
    """How many modes share each mode's repeated frequency (repeated_groups)."""
    group = repeated_groups(lam, speed, families)
    return np.bincount(group)[group]


def sampled_content(model: RotorModel, modes: PeriodicModes, mass_harmonics, frozen_mass: np.ndarray | None = None) -> dict:
    """What the energy, frame and blade content of modes say, from P(θ)'s samples (mode_set's ``content``)."""
    rotating_hz, stationary_hz, shaft_share = frame_frequencies(
        modes, model, frozen_mass if frozen_mass is not None else mass_harmonics[0])
    return {"energy": per_dof_energy(modes, mass_harmonics, frozen_mass), "whirl_ratio": whirl_ratios(modes, model),
            "rotating_hz": rotating_hz, "stationary_hz": stationary_hz, "shaft_share": shaft_share,
            "nodal_diameter": nodal_diameters(modes, model)}


def describe_modes(model: RotorModel, modes: PeriodicModes, mass_harmonics: np.ndarray, method: str,
                   frozen_mass: np.ndarray | None = None) -> "ModeSet":
    """The ModeSet of modes found by ``method`` at one speed or, with ``modes.speed`` one per mode, at many:
    what their energy, frame and blade content say, from P(θ)'s samples.
    ``mass_harmonics``: M's θ-harmonics (5, n, n), dense or a list of sparse matrices; ``frozen_mass``:
    M at the frozen angle (frozen modes)."""
    return mode_set(model, method, modes.exponent, np.broadcast_to(modes.speed, modes.exponent.shape),
                    sampled_content(model, modes, mass_harmonics, frozen_mass), modes.periodic[:, 0, :].T)


def describe_cyclic(model: RotorModel, modes: CyclicModes, mass_harmonics, method: str) -> "ModeSet":
    """The ModeSet of a cyclic split's ``count`` lowest modes at one speed: the hub problem's from their samples,
    the blade-only ones in closed form with their exact nodal diameters (content.blade_only_content); the
    blade-only modes beyond the count still count in the multiplicities (N − 3 of each blade frequency a
    stage)."""
    hub, blades = modes.hub, modes.blade_only
    order = np.argsort(np.abs(np.concatenate([hub.exponent, blades.exponent])), kind="stable")
    taken = order if modes.count is None else order[:modes.count]
    from_blades = taken[taken >= len(hub.exponent)] - len(hub.exponent)
    left_out = np.setdiff1d(np.arange(len(blades.exponent)), from_blades)
    shapes = blades.shapes(from_blades)
    parts = [sampled_content(model, hub, mass_harmonics),
             blade_only_content(shapes, blades.exponent[from_blades], blades.diameter[from_blades], mass_harmonics[0])]
    width = max(p["stationary_hz"].shape[1] for p in parts)
    for p in parts:
        p["stationary_hz"] = np.pad(p["stationary_hz"], ((0, 0), (0, width - p["stationary_hz"].shape[1])),
                                    constant_values=np.nan)
    content = {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
    content["left_out"] = blades.exponent[left_out]
    lam = np.concatenate([hub.exponent, blades.exponent[from_blades]])
    every = mode_set(model, method, lam, np.full(len(lam), float(hub.speed)), content,
                     np.hstack([hub.periodic[:, 0, :].T, shapes]))
    return every.take(np.argsort(np.abs(lam), kind="stable"))


def _multiplicities(lam: np.ndarray, speed: np.ndarray, families: np.ndarray, left_out: np.ndarray | None) -> np.ndarray:
    """multiplicities of the modes, with the blade-only modes a cyclic split left out of them (``left_out``,
    their exponents, at the one speed of all) counted as blade-blade ones."""
    if left_out is None or not len(left_out) or not len(lam):
        return multiplicities(lam, speed, families)
    every = multiplicities(np.concatenate([lam, left_out]), np.concatenate([speed, np.full(len(left_out), speed[0])]),
                           np.concatenate([families, np.full(len(left_out), "blade-blade", dtype=object)]))
    return every[:len(lam)]


def mode_set(model: RotorModel, method: str, lam: np.ndarray, speed: np.ndarray, content: dict,
             shapes: np.ndarray) -> "ModeSet":
    """The ModeSet from each mode's exponent, speed (rad/s), shape at θ = 0 (dof, mode) and ``content``: its
    per-DOF energy (mode, DOF), whirl ratio, frame frequencies, the shaft's share and the blades' nodal
    diameter (describe_modes from samples, content.rotating_frame_content in closed form), and, from a cyclic
    split, ``left_out``: the exponents of blade-only modes beyond these, which count in the multiplicities."""
    shares = energy_shares(model, content["energy"])
    families = classify(shares)
    n_stages = len(model.system.stages)
    ratios = content["whirl_ratio"]
    stationary_hz = np.array(content["stationary_hz"], dtype=float)
    stationary_hz[content["shaft_share"] < BLADE_ONLY_ROTOR_SHARE] = np.nan  # the shaft stays at rest
    stationary_hz = stationary_hz[:, :max(1, int(np.isfinite(stationary_hz).sum(axis=1).max(initial=0)))]
    lateral = np.isin(families, LATERAL_FAMILIES) & (speed != 0.0)
    nodal_diameter = np.where(["blade" in f for f in families], content["nodal_diameter"], -1)
    return ModeSet(method=method, speed=speed, exponent=lam, **{
        "frequency_hz": natural_frequency_hz(lam),
        "rotating_hz": content["rotating_hz"],
        "stationary_hz": stationary_hz,
        "nodal_diameter": nodal_diameter,
        "damping_ratio": damping_ratio(lam) if np.all(lam != 0) else np.divide(
            -lam.real, np.abs(lam), out=np.zeros(len(lam)), where=lam != 0),   # a rigid-body motion's λ = 0
        "stable": lam.real <= MARGINAL_GROWTH * np.abs(lam),
        "family": families,
        "whirl": np.where(lateral, np.where(ratios > 0, "forward", "backward"), "-").astype(object),
        "whirl_ratio": ratios,
        "blade_energy_share": shares["blade"],
        "mode_stage": blade_stage(shares, families),
        "stage_blade_energy_share": np.array([shares[f"blade_stage_{k}"] for k in range(1, n_stages + 1)],
                                             dtype=float).reshape(n_stages, len(lam)).T,
        "multiplicity": _multiplicities(lam, speed, families, content.get("left_out")),
        "shapes": normalised(shapes),
    })
