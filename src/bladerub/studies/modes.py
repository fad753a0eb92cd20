"""Natural modes at a spin speed, their families, whirl and stability, and the Campbell diagram.

The modes come from mode_content.py: exact at speed (rotating frame or Floquet), or with the
blade angle frozen as the paper does (``method="frozen"``); at 0 rev/min all agree.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import xarray as xr

from .. import __version__
from ..model.assembly import RotorModel, build_model
from ..model.blade import shape_functions
from ..model.system import System, load_system
from ..solvers.modal.periodic_modes import PeriodicModes, growth_rate, onset_speed
from ..solvers.modal.eigen import damped_frequency_hz, damping_ratio, natural_frequency_hz, normalised
from .mode_content import choose_method, frame_frequencies, nodal_diameters, per_dof_energy, periodic_modes, whirl_ratios
from ..units import RPM

FAMILY_TEXT = {
    "axial": "axial vibration",
    "lateral": "conical/lateral mode of the rotor",
    "torsional": "torsional vibration",
    "disk-swing": "swing of the disk",
    "blade-blade": "blade-blade mode (blades only)",
    "lateral+blade": "rotor lateral + blade bending",
    "torsional+blade": "rotor torsion + blade bending",
    "axial+blade": "rotor axial + blade",
}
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


def natural_modes(system_or_model: System | RotorModel | str | Path, speed_rpm: float = 0.0, theta: float = 0.0,
                  count: int | None = None, method: str = "auto", solver: str = "dense") -> xr.Dataset:
    """Frequencies (in the rotating and the fixed frame), damping, stability, families, whirl and shapes at a speed.

    ``system_or_model``: a System, a preset name or path, or an assembled model. ``method``: ``auto``
    (exact: the rotating frame where it makes the equations constant, Floquet otherwise, e.g. with
    anisotropic or cross-coupled bearings; at 0 rev/min the ordinary eigenproblem),
    ``rotating-frame``, ``floquet`` or ``frozen`` (the blade angle frozen at ``theta``, parametric
    terms dropped). See mode_content.py. ``solver``: ``dense`` (the whole eigenproblem, the
    reference, repeatable to the last digit) or ``sparse`` (only the ``count`` lowest modes, what a
    Campbell diagram uses: the same frequencies to 1e-8, their last digits depending on round-off).
    """
    model = at_speed(system_or_model, speed_rpm)
    table = mode_table(model, speed_rpm, theta, count, method, solver)
    shapes = table["shapes"]
    chosen = table["method"]
    n_stages = len(model.system.stages)
    dofs = model.dofs
    shaft_line, blade_line, stations = _deflection_lines(model, shapes)
    lam = table["exponent"]
    growth = -lam.real / np.abs(lam)
    ds = xr.Dataset(
        {
            "frequency_hz": ("mode", table["frequency_hz"],
                             {"units": "Hz", "long_name": "natural frequency |λ|/2π, in the frame of the DOFs holding most of the mode"}),
            "damped_frequency_hz": ("mode", damped_frequency_hz(lam), {"units": "Hz", "long_name": "Im(λ)/2π"}),
            "rotating_hz": ("mode", table["rotating_hz"], {"units": "Hz", "long_name": "natural frequency in the frame spinning with the disk"}),
            "stationary_hz": (("mode", "stationary_component"), table["stationary_hz"],
                              {"units": "Hz", "long_name": "frequencies the shaft shows in the fixed frame, strongest first (NaN: none)"}),
            "nodal_diameter": ("mode", table["nodal_diameter"], {"long_name": "nodal diameters of the blades' motion (-1: not a blade mode)"}),
            "damping_ratio": ("mode", table["damping_ratio"], {"units": "1"}),
            "log_decrement": ("mode", 2 * np.pi * growth / np.sqrt(np.clip(1 - growth**2, 1e-300, None)),
                              {"units": "1", "long_name": "logarithmic decrement -2π Re(λ)/Im(λ)"}),
            "stable": ("mode", table["stable"], {"long_name": f"Re(λ) <= {MARGINAL_GROWTH:g}|λ|: the mode does not grow"}),
            "family": ("mode", table["family"]),
            "whirl": ("mode", table["whirl"]),
            "whirl_ratio": ("mode", table["whirl_ratio"], {"units": "1", "long_name": "+1 forward circular, -1 backward"}),
            "blade_energy_share": ("mode", table["blade_energy_share"], {"units": "1"}),
            "mode_stage": ("mode", table["mode_stage"],
                           {"long_name": "the stage whose blades a blade family's mode moves most (0: a rotor mode)"}),
            "stage_blade_energy_share": (("mode", "stage"), table["stage_blade_energy_share"],
                                         {"units": "1", "long_name": "kinetic-energy share of each stage's blades"}),
            "shape_real": (("dof", "mode"), shapes.real),
            "shape_imag": (("dof", "mode"), shapes.imag),
            "shaft_deflection": (("mode", "node", "component"), shaft_line,
                                 {"long_name": "real part of the mode shape at the shaft nodes"}),
            "blade_deflection": (("mode", "blade", "station"), blade_line,
                                 {"long_name": "real part of the blade bending v along each blade"}),
        },
        coords={
            "mode": np.arange(1, len(lam) + 1),
            "stationary_component": np.arange(table["stationary_hz"].shape[1]),
            "dof": np.arange(len(dofs)),
            "dof_part": ("dof", dofs.part.astype(object)),
            "dof_number": ("dof", dofs.number),
            "dof_kind": ("dof", dofs.kind.astype(object)),
            "dof_mode": ("dof", dofs.mode),
            "node": np.arange(1, model.system.shaft.n_nodes + 1),
            "node_z": ("node", np.array(model.system.shaft.node_positions), {"units": "m"}),
            "component": ["X", "Y", "Z", "TX", "TY", "TZ"],
            "blade": np.arange(1, len(model.blade_models) + 1),
            "station": np.arange(stations.shape[-1]),
            "blade_x": (("blade", "station"), stations, {"units": "m", "long_name": "distance from blade root"}),
            "blade_angle_deg": ("blade", np.array([b.angle_deg for st in model.system.stages for b in st.blades.blades],
                                                  dtype=float)),
            "blade_stage": ("blade", np.array([k for k, st in enumerate(model.system.stages, 1)
                                               for _ in st.blades.blades], dtype=int)),
            "stage": np.arange(1, n_stages + 1),
        },
        attrs={"speed_rpm": float(speed_rpm), "system": model.system.name, "bladerub_version": __version__,
               "tip_radius_m": _tip_radius(model.system), "method": chosen,
               "analysis": ANALYSIS_TEXT[chosen] % theta if chosen == "frozen" else ANALYSIS_TEXT[chosen]},
    )
    return ds


def mode_table(model: RotorModel, speed_rpm: float, theta: float = 0.0, count: int | None = None,
               method: str = "auto", solver: str = "dense", basis=None) -> dict:
    """What natural_modes tells of each mode, as plain arrays along the mode (no Dataset, no deflection
    lines): what a Campbell diagram gathers at each of its speeds. ``model`` must hold the bearing
    coefficients of this speed (see at_speed); ``shapes`` is (dof, mode), complex, normalised.
    ``basis``: the reduced solver's (campbell.reduction_basis)."""
    speed = speed_rpm * RPM
    harmonics = model.equation_harmonics(speed)[:3]
    chosen = choose_method(model, speed, method, harmonics)
    modes = periodic_modes(model, speed, chosen, theta, count, harmonics, solver, basis)
    if count is not None:
        modes = PeriodicModes(modes.exponent[:count], modes.periodic[:count], speed)
    frozen_mass = model.mass(theta) if chosen == "frozen" else None
    return {"method": chosen, **describe_modes(model, modes, harmonics[0], frozen_mass)}


def describe_modes(model: RotorModel, modes: PeriodicModes, mass_harmonics: np.ndarray,
                   frozen_mass: np.ndarray | None = None) -> dict:
    """mode_table's arrays (less the method) of modes found at one speed or, with ``modes.speed`` one per
    mode, at many: what their energy, frame and blade content say, from P(θ)'s samples.
    ``mass_harmonics``: M's θ-harmonics (5, n, n), dense or a list of sparse matrices; ``frozen_mass``:
    M at the frozen angle (frozen modes)."""
    rotating_hz, stationary_hz, shaft_share = frame_frequencies(
        modes, model, frozen_mass if frozen_mass is not None else mass_harmonics[0])
    content = {"energy": per_dof_energy(modes, mass_harmonics, frozen_mass), "whirl_ratio": whirl_ratios(modes, model),
               "rotating_hz": rotating_hz, "stationary_hz": stationary_hz, "shaft_share": shaft_share,
               "nodal_diameter": nodal_diameters(modes, model)}
    return mode_fields(model, modes.exponent, np.broadcast_to(modes.speed, modes.exponent.shape), content,
                       modes.periodic[:, 0, :].T)


def mode_fields(model: RotorModel, lam: np.ndarray, speed: np.ndarray, content: dict, shapes: np.ndarray) -> dict:
    """mode_table's arrays (less the method) from each mode's exponent, speed, shape at θ = 0 (dof, mode) and
    ``content``: its per-DOF energy (mode, DOF), whirl ratio, frame frequencies, the shaft's share and the
    blades' nodal diameter (describe_modes from samples, mode_content.rotating_frame_content in closed form)."""
    shares = energy_shares(model, content["energy"])
    families = classify(shares)
    n_stages = len(model.system.stages)
    ratios = content["whirl_ratio"]
    stationary_hz = np.array(content["stationary_hz"], dtype=float)
    stationary_hz[content["shaft_share"] < BLADE_ONLY_ROTOR_SHARE] = np.nan  # the shaft stays at rest
    stationary_hz = stationary_hz[:, :max(1, int(np.isfinite(stationary_hz).sum(axis=1).max(initial=0)))]
    lateral = np.isin(families, LATERAL_FAMILIES) & (speed != 0.0)
    return {
        "exponent": lam,
        "frequency_hz": natural_frequency_hz(lam),
        "rotating_hz": content["rotating_hz"],
        "stationary_hz": stationary_hz,
        "nodal_diameter": np.where(["blade" in f for f in families], content["nodal_diameter"], -1),
        "damping_ratio": damping_ratio(lam),
        "stable": lam.real <= MARGINAL_GROWTH * np.abs(lam),
        "family": families,
        "whirl": np.where(lateral, np.where(ratios > 0, "forward", "backward"), "-").astype(object),
        "whirl_ratio": ratios,
        "blade_energy_share": shares["blade"],
        "mode_stage": blade_stage(shares, families),
        "stage_blade_energy_share": np.array([shares[f"blade_stage_{k}"] for k in range(1, n_stages + 1)],
                                             dtype=float).reshape(n_stages, len(lam)).T,
        "shapes": normalised(shapes),
    }


ANALYSIS_TEXT = {
    "frozen": "frozen blade angle theta=%g rad; parametric terms dropped",
    "rotating-frame": "exact: constant equations in the frame spinning with the disk",
    "floquet": "exact: Floquet multipliers of the equations over a period (tolerance about 1e-6 in frequency)",
}
# a mode counts as stable while Re(λ) stays below this share of |λ| (round-off of undamped modes)
MARGINAL_GROWTH = 1e-7


def at_speed(system_or_model: System | RotorModel | str | Path, speed_rpm: float) -> RotorModel:
    """The rotor's model with the bearing coefficients at this speed (a preset name or path is loaded)."""
    if isinstance(system_or_model, (str, Path)):
        system_or_model = load_system(system_or_model)
    model = system_or_model if isinstance(system_or_model, RotorModel) else build_model(system_or_model, speed_rpm)
    if model.system.speed_dependent_bearings and model.bearing_speed_rpm != speed_rpm:
        model = build_model(model.system, speed_rpm)
    return model


def growth_at(model: RotorModel, speed_rpm: float, method: str = "auto", count: int | None = None,
              solver: str = "dense") -> float:
    """max Re(λ)/|λ| of the (first ``count``) modes at a speed: positive where one grows."""
    model = at_speed(model, speed_rpm)
    speed = speed_rpm * RPM
    harmonics = model.equation_harmonics(speed)[:3]
    modes = periodic_modes(model, speed, choose_method(model, speed, method, harmonics), 0.0, count, harmonics, solver)
    return growth_rate(PeriodicModes(modes.exponent[:count], modes.periodic[:count], speed))


def stability_onset(system_or_model: System | RotorModel, speeds_rpm, method: str = "auto",
                    count: int | None = None, growth: np.ndarray | None = None, solver: str = "dense") -> float | None:
    """The lowest speed (rev/min) where a mode starts to grow, None where all are stable at the speeds given.

    The speeds are scanned in order (``growth`` may give their max Re(λ)/|λ| already); between the
    last stable and the first unstable one, the threshold of stability is found by Brent's method.
    """
    model = at_speed(system_or_model, 0.0)
    speeds = np.asarray(speeds_rpm, float)
    if growth is None:
        growth = np.array([growth_at(model, s, method, count, solver) for s in speeds])
    unstable = np.flatnonzero(growth > MARGINAL_GROWTH)
    if unstable.size == 0:
        return None
    first = unstable[0]
    if first == 0:
        return float(speeds[0])
    return onset_speed(lambda s: growth_at(model, s, method, count, solver) - MARGINAL_GROWTH, speeds[first - 1], speeds[first])


def _tip_radius(system: System) -> float:
    """Stage 1's largest tip radius."""
    disk = system.bladed_disk
    if disk is None:
        return 0.0
    return float(disk.radius + max(b.length for b in system.blades.blades))


def _deflection_lines(model: RotorModel, shapes: np.ndarray, n_stations: int = 21):
    """Mode shapes as deflection lines: shaft nodes × 6 components, and blade bending v(x)."""
    n_nodes = model.system.shaft.n_nodes
    full = np.zeros((len(model.dofs_full), shapes.shape[1]))
    full[model.free] = shapes.real
    shaft_line = full[:6 * n_nodes].T.reshape(shapes.shape[1], n_nodes, 6)
    n_blades = len(model.blade_models)
    stations = np.zeros((n_blades, n_stations))
    blade_line = np.zeros((shapes.shape[1], n_blades, n_stations))
    offset = 6 * n_nodes
    for b, bm in enumerate(model.blade_models):
        xi = np.linspace(0.0, 1.0, n_stations)
        phi, _ = shape_functions(bm.n_modes, xi)
        v = full[offset + bm.n_modes: offset + 2 * bm.n_modes]
        blade_line[:, b, :] = v.T @ phi
        stations[b] = xi * bm.length
        offset += bm.n_dof
    return shaft_line, blade_line, stations
