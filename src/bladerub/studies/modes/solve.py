"""The first floor of modal analysis: the model at a speed, the method, and the modes as periodic ones.

``model_at_speed`` gives the rotor's model with its bearing coefficients at the speed;
``choose_method`` resolves ``auto`` to the exact method the equations allow; ``periodic_modes``
returns the modes, q(t) = e^{λt}P(Ωt) in the model's coordinates (solvers/modal/periodic_modes.py),
by one of three methods:

- ``rotating-frame`` (exact): the shaft's lateral pairs (X, Y) and (θX, θY) of every node turned
  into the frame spinning with the disk. With isotropic bearings the equations there are constant
  for any blade layout (one blade, mistuned, unevenly spaced: the blades ride in that frame and
  the axisymmetric shaft and disk do not notice the turn); this is checked numerically, to
  1e-9, never assumed.
- ``floquet`` (exact to the integrator's and the reduction's tolerance, a few 1e-6 in frequency):
  anything else, e.g. anisotropic bearings. The time-varying equations in the model's coordinates,
  reduced to the θ-mean system's complex modes up to FLOQUET_CUTOFF_FACTOR times the highest
  frequency wanted, and their monodromy matrix over one turn.
- ``frozen`` (the paper's approximation): the blade angle frozen at θ and the parametric terms
  dropped; exact at 0 rev/min.

The casing is left out: without contact it is not coupled to the rotor, and its own two modes
are √(k/m) (they are listed apart, as ``casing_frequency_hz``, in a simulation's result).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ...errors import ConfigError
from ...model.assembly import RotorModel, build_model, undamped_frequencies
from ...model.system import System, load_system
from ...solvers.modal.eigen import quadratic_eigenproblem
from ...solvers.modal.floquet import floquet_modes, state_basis
from ...solvers.modal.periodic_modes import PeriodicModes, vibrating_modes
from ...solvers.modal.rotating_frame import ROTATING_FRAME_TOLERANCE, rotating_frame_modes, rotating_frame_variation

METHODS = ("auto", "rotating-frame", "floquet", "frozen")
# the Floquet basis: the mean system's modes up to this multiple of the highest frequency wanted
FLOQUET_CUTOFF_FACTOR = 2.5
FLOQUET_MIN_CUTOFF_HZ = 3000.0
# P(θ) of the frozen and the rotating-frame modes holds the harmonics -1, 0, 1 only (R(θ)φ), -2 … 2
# once its alias is resolved, and what is taken of it is exact from S samples where no two of
# those harmonics alias (S ≥ 5) and the mean of the energy P̄ ⊙ M(θ)P, a trigonometric polynomial
# of degree 4 (M's harmonics reach 2θ), is exact (S ≥ 5): six samples, one spare (Floquet modes keep
# SAMPLES_PER_PERIOD)
CONSTANT_SAMPLES = 6


def model_at_speed(system_or_model: System | RotorModel | str | Path, speed_rpm: float) -> RotorModel:
    """The rotor's model with the bearing coefficients at this speed (a preset name or path is loaded)."""
    if isinstance(system_or_model, (str, Path)):
        system_or_model = load_system(system_or_model)
    if not isinstance(system_or_model, RotorModel):
        return build_model(system_or_model, speed_rpm)
    if system_or_model.bearing_speed_rpm == speed_rpm:
        return system_or_model
    return system_or_model.with_bearings_at(speed_rpm)   # only the bearings' blocks and the Rayleigh coefficients


def lateral_pairs(model: RotorModel) -> np.ndarray:
    """(X, Y) and (θX, θY) indices of every shaft node, on the free DOFs."""
    dofs = model.dofs
    shaft = dofs.part == "shaft"
    columns = []
    for kind in ("X", "Y", "TX", "TY"):
        at = np.flatnonzero(shaft & (dofs.kind == kind))
        columns.append(at[np.argsort(dofs.number[at], kind="stable")])   # node by node
    return np.stack([np.stack(columns[:2], axis=1), np.stack(columns[2:], axis=1)], axis=1).reshape(-1, 2)


def choose_method(model: RotorModel, speed: float, method: str, harmonics) -> str:
    if method not in METHODS:
        raise ConfigError("--method", method, f"one of {', '.join(METHODS)}")
    if method == "frozen" or (method in ("auto", "floquet") and speed == 0.0):
        return "frozen"  # at rest the equations are constant: the ordinary eigenproblem is exact
    constant = rotating_frame_variation(*harmonics, speed, lateral_pairs(model)) <= ROTATING_FRAME_TOLERANCE
    if method == "rotating-frame" and not constant:
        raise ConfigError("--method", method, "a system whose equations the rotating frame makes constant "
                          "(isotropic bearings); use floquet")
    if method == "auto":
        return "rotating-frame" if constant else "floquet"
    return method


def periodic_modes(model: RotorModel, speed: float, method: str, theta: float, count: int | None,
                   harmonics, solver: str = "dense", basis=None) -> PeriodicModes:
    """The modes by the chosen (resolved) method, one of each conjugate pair, by ascending |λ|.

    ``solver`` (modal.SOLVERS): ``sparse`` computes only the modes asked for (``count``; every
    one where count is None), ``dense`` solves the whole eigenproblem (the reference), ``reduced``
    solves on ``basis`` (modal.ModalBasis, with ``count``) where its check passes, the sparse way
    otherwise. Floquet's basis is solved densely either way.
    """
    pairs = lateral_pairs(model)
    if method == "frozen":
        mass = model.mass(theta)
        lam, shapes = quadratic_eigenproblem(mass, model.damping(theta) + model.gyroscopic(theta, speed),
                                             model.stiffness(speed), count=count, solver=solver, basis=basis)
        periodic = np.repeat(shapes.T[:, None, :], CONSTANT_SAMPLES, axis=1).astype(complex)
        return PeriodicModes(lam, periodic, speed)
    if method == "rotating-frame" and count and solver in ("sparse", "reduced", "tracked"):
        return vibrating_modes(rotating_frame_modes(*harmonics, speed, pairs, CONSTANT_SAMPLES, solver=solver,
                                                    count=count, basis=basis))
    frozen = undamped_frequencies(model.mass(theta), model.stiffness(speed))
    wanted = frozen[min(count, len(frozen)) - 1] if count else np.inf
    if method == "rotating-frame":
        # a mode's |λ| changes by at most Ω between frames; the frozen estimate is within 1e-3
        largest = 2 * np.pi * (1.5 * wanted) + 2 * speed
        return vibrating_modes(rotating_frame_modes(*harmonics, speed, pairs, CONSTANT_SAMPLES, largest=largest))
    basis = state_basis(*harmonics, max(FLOQUET_CUTOFF_FACTOR * wanted, FLOQUET_MIN_CUTOFF_HZ))
    return vibrating_modes(floquet_modes(*harmonics, speed, basis, resolve_hz=1.25 * wanted))
