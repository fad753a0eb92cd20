"""The fourth floor: the modes of a whole Campbell diagram at once, where the rotating frame makes the
equations constant.

The rotor's θ-harmonics are polynomials in the speed Ω (gyroscopic, Coriolis and parametric
damping ∝ Ω, centrifugal stiffening and spin softening ∝ Ω²), and turning into the rotating frame
adds Coriolis (∝ Ω) and centripetal (∝ Ω²) terms, so that the rotating-frame matrices are

    M̃,   D̃(Ω) = D̃₀ + Ω D̃₁,   K̃(Ω) = K̃₀ + Ω K̃₁ + Ω² K̃₂.

They are taken once per diagram from the assembly at 0 and ±the top speed (exact for a quadratic;
checked at a fourth speed), projected once onto the reduced solver's basis, and combined per speed
(sparse: the check's products with the full matrices are then cheap); the modes of all speeds are
then turned into the fixed frame and described (energy, frames, families, whirl, nodal diameters) in
one batch (mode_set.describe_modes, mode_set.mode_set). Where the bearings depend on the speed (a
bearing table: the Rayleigh coefficients, from each speed's frequencies, then change the damping
everywhere), or the frame does not make the equations constant (Floquet), or the method is frozen,
or the dense solver is asked for (the reference), the diagram is solved speed by speed instead
(at_speed.modes_at).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.sparse

from ...model.assembly import RotorModel
from ...solvers.modal.eigen import (OVERDAMPED_RATIO, ModalBasis, arnoldi_start, nearest_eigenpairs, normalised,
                                    quadratic_eigenproblem)
from ...solvers.modal.periodic_modes import PeriodicModes
from ...solvers.modal.rotating_frame import (ROTATING_FRAME_TOLERANCE, TurnedPattern, csr_entries,
                                             rotating_frame_variation_entries)
from ...solvers.modal.tracking import Follower, Pencil
from .content import HarmonicWeight, fixed_frame_exponents, rotating_frame_content
from .mode_set import ModeSet, describe_modes, mode_set, with_rigid_body
from .solve import CONSTANT_SAMPLES, lateral_pairs

# the polynomial must give the assembled matrices at a fourth speed to this (relative to their largest entry)
POLYNOMIAL_TOLERANCE = 1e-12
# where the fourth speed lies, as a share of the top speed (any speed that is not a node)
CHECK_SPEED = 0.61


@dataclass(frozen=True)
class SpeedPolynomial:
    """The rotating-frame M̃, D̃ = D₀ + ΩD₁, K̃ = K₀ + ΩK₁ + Ω²K₂ and M's θ-harmonics (for the energies), CSR."""

    mass: scipy.sparse.csr_matrix
    damping: tuple[scipy.sparse.csr_matrix, ...]
    stiffness: tuple[scipy.sparse.csr_matrix, ...]
    mass_harmonics: tuple[scipy.sparse.csr_matrix, ...]

    @cached_property
    def pencil(self) -> Pencil:
        """The coefficients on one sparsity pattern, for the matrices and products at a speed (tracking.Pencil)."""
        return Pencil(self.mass, self.damping, self.stiffness)

    def at(self, speed: float):
        """M̃, D̃, K̃ at the speed (rad/s): CSR, or dense for a projected polynomial."""
        if scipy.sparse.issparse(self.mass):
            return self.pencil.at(speed)
        return self.mass, sum(speed**p * c for p, c in enumerate(self.damping)), \
            sum(speed**p * c for p, c in enumerate(self.stiffness))

    def projected(self, basis: ModalBasis) -> "SpeedPolynomial":
        """The same polynomial on the basis, Bᵀ X B for each coefficient (dense)."""
        b = basis.vectors

        def project(x):
            return b.T @ (x @ b)

        return SpeedPolynomial(project(self.mass), tuple(map(project, self.damping)),
                               tuple(map(project, self.stiffness)), ())


def speed_polynomial(model: RotorModel, top_speed: float) -> SpeedPolynomial | None:
    """The rotating-frame matrices' polynomial in Ω (rad/s) up to ``top_speed``; None where it does not hold:
    speed-dependent bearings, or equations that the rotating frame leaves varying at 0 or ±top_speed
    (the harmonics being quadratic in Ω, these three bound every speed between), or a fourth speed
    that the polynomial misses by more than POLYNOMIAL_TOLERANCE."""
    if model.system.speed_dependent_bearings:
        return None
    s = top_speed if top_speed > 0 else 1.0
    pairs = lateral_pairs(model)
    # the harmonics on their entries only (a tenth of the dense (5, n, n) arrays on the rig)
    rows, cols = model.harmonic_pattern
    n = model.n_dof
    harmonics = {v: model.harmonic_entries(v)[:3] for v in (0.0, s, -s)}
    masses, dampings, stiffnesses = zip(*harmonics.values())
    if all(np.array_equal(m, masses[0]) for m in masses):
        masses = masses[:1]   # M's harmonics, the same at every speed, checked once
    # the three speeds checked in one pass
    if rotating_frame_variation_entries(rows, cols, n, masses, dampings, stiffnesses, pairs) > ROTATING_FRAME_TOLERANCE:
        return None
    turning = TurnedPattern(rows, cols, n, pairs)
    (m0, d0, k0), (_, d_up, k_up), (_, d_down, k_down) = (turning.matrices(*harmonics[v], v) for v in (0.0, s, -s))
    csr = turning.csr
    poly = SpeedPolynomial(csr(m0), (csr(d0), csr((d_up - d_down) / (2 * s))),
                           (csr(k0), csr((k_up - k_down) / (2 * s)), csr((k_up + k_down - 2 * k0) / (2 * s**2))),
                           tuple(csr_entries(h, rows, cols, n) for h in harmonics[0.0][0]))
    check = CHECK_SPEED * s
    fresh = turning.matrices(*model.harmonic_entries(check)[:3], check)
    for got, want in zip(poly.at(check), fresh):
        if np.abs((got - csr(want)).data).max(initial=0.0) > POLYNOMIAL_TOLERANCE * np.abs(want).max():
            return None
    return poly


def _constant_modes(lam: np.ndarray, shapes: np.ndarray) -> PeriodicModes:
    """Modes frozen at rest as periodic ones: each unit shape (n × m columns) the same at every sample."""
    return PeriodicModes(lam, np.repeat(shapes.T[:, None, :], CONSTANT_SAMPLES, axis=1).astype(complex), 0.0)


def diagram_modes(model: RotorModel, poly: SpeedPolynomial, speeds: np.ndarray, count: int, solver: str,
                  basis: ModalBasis | None = None, frozen_at_rest: bool = True, solved=None) -> list[ModeSet]:
    """The ModeSet of each speed (rad/s): the ``count`` lowest modes by ``solver`` (sparse or reduced),
    in the rotating frame, or frozen at rest (``frozen_at_rest``: what method "auto" does there). ``solved``,
    where given, is called once after each speed is solved (a progress bar's update)."""
    pairs = lateral_pairs(model)
    projected = poly.projected(basis) if basis is not None else None
    follow = None
    if solver == "tracked":
        follow = Follower(poly.pencil, count, 2.0 * np.abs(speeds).max(initial=0.0))
    found, frozen = [], []
    arnoldi_k = 0   # where the last speed's ARPACK run ended: the next one starts there
    for i, speed in enumerate(speeds):
        if solved is not None and i:
            solved()
        # a mode's |λ| changes by at most Ω between the frames: 2Ω more make the count lowest in the fixed one
        if follow is not None:
            lam, vectors = follow(speed, 2.0 * speed)
            elastic = np.abs(lam) > model.rigid_body_limit   # a rigid-body motion apart (solve.elastic_modes)
            lam, vectors = lam[elastic], vectors[:, elastic]
            if frozen_at_rest and speed == 0.0:   # the rotating frame at rest is the frozen one: the same modes
                frozen.append((i, _constant_modes(lam[:count], normalised(vectors[:, :count]))))
            else:
                found.append((i, speed, lam, vectors))
            continue
        m, d, k = poly.at(speed)
        reduced = projected.at(speed) if projected is not None else None
        if frozen_at_rest and speed == 0.0:
            lam, shapes = quadratic_eigenproblem(m, d, k, count=count, solver=solver, basis=basis, projected=reduced)
            elastic = np.abs(lam) > model.rigid_body_limit
            frozen.append((i, _constant_modes(lam[elastic][:count], shapes[:, elastic][:, :count])))
            continue
        lam, vectors = nearest_eigenpairs(m, d, k, count=count, margin=2.0 * speed, solver=solver, basis=basis,
                                          projected=reduced, arnoldi_k=arnoldi_k)
        arnoldi_k = arnoldi_start(lam, m.shape[0]) if solver == "sparse" else 0
        # one of each conjugate pair: the other's turned mode is the conjugate of this one's; a rigid-body
        # motion's round-off roots left out (solve.elastic_modes)
        upper = (lam.imag >= 0.0) & (np.abs(lam) > model.rigid_body_limit)
        found.append((i, speed, lam[upper], vectors[:, upper]))
    if solved is not None and len(speeds):
        solved()
    frames = [None] * len(speeds)
    if frozen:
        batch = PeriodicModes(np.concatenate([g.exponent for _, g in frozen]),
                              np.concatenate([g.periodic for _, g in frozen]),
                              np.concatenate([np.full(len(g.exponent), g.speed) for _, g in frozen]))
        _spread(frames, [i for i, _ in frozen], [len(g.exponent) for _, g in frozen],
                describe_modes(model, batch, poly.mass_harmonics, "frozen", model.mass(0.0)))
    if found:
        _spread(frames, [f[0] for f in found], *_rotating_frame_table(model, poly, found, pairs, count))
    # a rigid-body motion is reported apart, as modes_at does (mode_set.rigid_body_set)
    return [with_rigid_body(model, f, speed, count) for f, speed in zip(frames, speeds)]


def _spread(frames: list, indices: list, sizes: list, modes: ModeSet) -> None:
    """A ModeSet of many speeds' modes cut into each speed's frame."""
    ends = np.cumsum(sizes)
    for i, stop, start in zip(indices, ends, np.concatenate([[0], ends[:-1]]).astype(int)):
        frames[i] = modes.take(slice(start, stop))


def _rotating_frame_table(model: RotorModel, poly: SpeedPolynomial, found: list, pairs: np.ndarray, count: int):
    """For the (index, speed, λ, φ) found in the rotating frame with Im λ ≥ 0 at each speed: how many modes
    each speed keeps, its ``count`` lowest vibrating ones as the model's coordinates see them
    (content.fixed_frame_exponents: a mode whose frequency comes out negative there is the
    conjugate pair's, an eigenvalue with Im λ = 0 has none), and the ModeSet of all of them, in closed
    form (no samples of P(θ))."""
    lam = np.concatenate([f[2] for f in found])
    speed = np.concatenate([np.full(len(f[2]), f[1]) for f in found])
    where = np.concatenate([np.full(len(f[2]), n) for n, f in enumerate(found)])
    vectors = np.hstack([f[3] for f in found])
    mean_mass = poly.mass_harmonics[0].toarray()
    mean_weight = HarmonicWeight(mean_mass, pairs)
    exponent, conjugated, energies = fixed_frame_exponents(lam, vectors, speed, mean_weight)
    keep = (exponent.imag > 0.0) & (-exponent.real < OVERDAMPED_RATIO * np.abs(exponent))
    chosen = []
    for n in range(len(found)):
        mine = np.flatnonzero(keep & (where == n))
        chosen.append(mine[np.argsort(np.abs(exponent[mine]), kind="stable")][:count])
    take = np.concatenate(chosen)
    shaft = model.dofs.part == "shaft"
    shaft_mass = None if shaft.all() else mean_weight.on_dofs(shaft)
    taken = np.ascontiguousarray(vectors[:, take])   # the rows are read apart below (a column gather is F-ordered)
    content = rotating_frame_content(lam[take], taken, speed[take], energies[:, take], model, poly.mass, shaft_mass)
    flipped = conjugated[take]
    taken.imag[:, flipped] = -taken.imag[:, flipped]   # conjugated in place: the content read taken before
    return [len(c) for c in chosen], mode_set(model, "rotating-frame", exponent[take], speed[take], content, taken)
