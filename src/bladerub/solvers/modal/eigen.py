"""The quadratic eigenproblem (λ²M + λD + K)φ = 0, knowing nothing of where M, D, K came from.

Three solvers give the same eigenpairs: ``dense`` (every eigenvalue of the first-order form, the
reference), ``sparse`` (shift-invert Arnoldi, ARPACK through scipy.sparse.linalg.eigs, on the
sparse first-order pencil: only the eigenvalues nearest 0, as many as the question needs) and
``reduced`` (on a basis made once for many speeds, see below; the sparse solve takes over at a
speed where a mode fails the check). The sparse one falls back to the dense one where it would
cost more or does not converge. A fourth, ``tracked`` (tracking.py), follows a Campbell diagram's
modes from speed to speed; asked for one speed on its own, it is the sparse one.

The reduction (ModalBasis). Once per model: the lowest ``size`` undamped modes at rest (K₀, M)
and the static responses K₀⁻¹F to what the speed-dependent and non-proportional terms do to the
lowest modes (F = ΔD φ, ΔK φ: a mode's first-order change by those terms lies in that span),
M-orthonormal, directions adding less than DIRECTION_CUTOFF dropped. Per speed: the projected
problem (2m × 2m first-order, dense) and, for each mode kept, its residual r = (λ²M + λD + K)x on
the FULL matrices. The check: for an undamped gyroscopic system the first-order operator is
skew-adjoint in the energy inner product ⟨(u, v), (u', v')⟩ = u'ᴴKu + v'ᴴMv (K, M symmetric
positive definite) and the Galerkin projection on diag(B, B) is its Rayleigh-Ritz, so a Ritz value
λ̃ with energy-norm residual ρ = ‖M⁻¹r‖_M / ‖(x, λ̃x)‖_E lies within ρ of an eigenvalue
(Bauer-Fike for a normal operator) and within ρ²/δ of it (Kato-Temple), δ the distance from λ̃
to the rest of the spectrum, here to the other Ritz values with a cluster (a lateral pair at
rest) counting as one. A speed's modes are accepted where min(ρ, ρ²/δ) ≤ 1e-6·|λ̃| for each, and
the basis reaches past the modes asked; otherwise that speed is solved by the sparse solver.
Light damping makes the operator slightly non-normal, where the bound holds to first order in the
damping; the tests compare with the dense solve at every speed (measured: the bound exceeds the
actual error by 10³ to 10⁶).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.sparse
import scipy.sparse.linalg


OVERDAMPED_RATIO = 0.99
SOLVERS = ("sparse", "dense", "reduced", "tracked")
# past this share of the 2n eigenvalues the dense solve is the cheaper one
SPARSE_SHARE = 0.4
# the shift used where K is singular (a free rigid-body motion): a point on the negative real axis,
# in rad/s, where no vibrating mode lies
SINGULAR_SHIFT = -1.0
# K counts as singular where its LU leaves a pivot below this share of the largest: a free rigid-body motion
# leaves one at round-off (4e-20 on the test rig with its twist free), a structure that holds every motion
# far above (the presets' smallest: 1.4e-9 to 4.7e-9). Factored at σ = 0 regardless, such a K gave the rig's
# tenth mode 1e-3 off the dense solve.
SINGULAR_PIVOT = 1e-13
# ARPACK's restarts before the dense solve takes over (well-separated eigenvalues need two or three, a
# cluster hundreds), and its tolerance on |μ|, far below the 1e-6 asked of the frequencies
ARNOLDI_RESTARTS = 10
# how many eigenvalues more ARPACK is asked for where a run ended short of what was asked
ARNOLDI_STEP = 6
ARNOLDI_TOLERANCE = 1e-12


def state_matrix(mass: np.ndarray, damping: np.ndarray, stiffness: np.ndarray) -> np.ndarray:
    """The first-order form d/dt (q, q̇) = A (q, q̇) of M q̈ + D q̇ + K q = 0."""
    n = mass.shape[0]
    a = np.zeros((2 * n, 2 * n))
    a[:n, n:] = np.eye(n)
    a[n:, :n] = -np.linalg.solve(mass, stiffness)
    a[n:, n:] = -np.linalg.solve(mass, damping)
    return a


def vibrating(lam: np.ndarray) -> np.ndarray:
    """Which eigenvalues are vibrating modes: Im λ > 0 and a damping ratio below OVERDAMPED_RATIO."""
    return (lam.imag > 0.0) & (-lam.real < OVERDAMPED_RATIO * np.abs(lam))


def nearest_eigenpairs(mass: np.ndarray, damping: np.ndarray, stiffness: np.ndarray, radius: float = np.inf,
                       count: int | None = None, margin: float = 0.0,
                       solver: str = "sparse", basis: "ModalBasis | None" = None,
                       projected: tuple | None = None, arnoldi_k: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues λ (both of each conjugate pair) and displacement vectors (n, m), at least every one with |λ| ≤ radius.

    With ``count``, at least every λ with |λ| up to the ``count``-th smallest |λ| among the
    vibrating ones plus ``margin`` (all of them where there are fewer), and none beyond radius.
    The dense solver returns every eigenvalue with |λ| ≤ radius; the sparse one those it found, a
    superset of what was asked and complete up to the largest |λ| it returns (less the shift). The
    reduced one (with ``count`` and a ``basis``) those that pass its check, else the sparse one's;
    ``projected``: Bᵀ(M, D, K)B where the caller has them (reduced_eigenpairs); ``arnoldi_k``: how many
    eigenvalues the sparse solver asks ARPACK for first, at least (a Campbell diagram's last speed's: each
    ARPACK run that ends short of what was asked is started again with more). M, D, K may be
    scipy.sparse matrices.
    """
    if solver not in SOLVERS:
        raise ValueError(f"solver {solver!r}: one of {SOLVERS}")
    n = mass.shape[0]
    if solver == "reduced" and basis is not None and count is not None and not np.isfinite(radius):
        found = reduced_eigenpairs(basis, mass, damping, stiffness, count, margin, projected=projected)
        if found is not None:
            lam, x = found
            return np.concatenate([lam, np.conj(lam)]), np.hstack([x, np.conj(x)])
    if solver in ("sparse", "reduced", "tracked") and (np.isfinite(radius) or count is not None):
        found = _shift_invert(mass, damping, stiffness, radius, count, margin, arnoldi_k)
        if found is not None:
            return found
    lam, vec = scipy.linalg.eig(state_matrix(*(x.toarray() if scipy.sparse.issparse(x) else x
                                               for x in (mass, damping, stiffness))))
    keep = np.abs(lam) <= radius
    return lam[keep], vec[:n, keep]


def arnoldi_start(lam: np.ndarray, n: int) -> int:
    """nearest_eigenpairs' ``arnoldi_k`` for the next speed after a sparse solve (radius ∞) that returned ``lam``:
    the k its last ARPACK run used (every value it returned), 0 where the dense solve answered (all 2n)."""
    return len(lam) if len(lam) < 2 * n else 0


def _shift_invert(mass, damping, stiffness, radius: float, count: int | None, margin: float, arnoldi_k: int = 0):
    """ARPACK on μ = 1/(λ - σ) of the pencil A x = λ B x, A = [[0, I], [-K, -D]], B = diag(I, M).

    (A - σB)y = Bx reduces to one solve with Q(σ) = K + σD + σ²M (sparse LU, once). The k
    eigenvalues of largest |μ| are the k nearest σ: k grows until the farthest lies beyond
    what was asked, which proves that none inside is missing. None where the dense solve is
    the cheaper one or ARPACK does not converge (as inside a cluster of eigenvalues, such as
    the overdamped roots near -1/η that stiffness-proportional damping gives the high modes).
    """
    n = mass.shape[0]
    m_s, d_s, k_s = (scipy.sparse.csc_matrix(x) for x in (mass, damping, stiffness))
    for shift in (0.0, SINGULAR_SHIFT):
        try:
            factor = scipy.sparse.linalg.splu((k_s + shift * d_s + shift**2 * m_s).tocsc())
        except RuntimeError:  # exactly singular
            continue
        pivots = np.abs(factor.U.diagonal())
        if pivots.min(initial=np.inf) > SINGULAR_PIVOT * pivots.max(initial=0.0):
            break
    else:
        return None
    d_shift = (d_s + shift * m_s).tocsr()
    m_r = m_s.tocsr()

    def apply(x):
        u, v = x[:n], x[n:]
        y1 = -factor.solve(m_r @ v + d_shift @ u)
        return np.concatenate([y1, u + shift * y1])

    operator = scipy.sparse.linalg.LinearOperator((2 * n, 2 * n), matvec=apply, dtype=float)
    # a fixed start, so that a run repeats to the last digit (ARPACK's own is random); a random
    # one, so that no mode is missed for being orthogonal to it by a symmetry of the structure
    start = np.random.default_rng(0).standard_normal(2 * n)
    k = max(2 * (count or 8) + 4, arnoldi_k)   # a few beyond the count: more may reach into a cluster
    while k <= SPARSE_SHARE * 2 * n:
        try:
            mu, vectors = scipy.sparse.linalg.eigs(operator, k=k, which="LM", tol=ARNOLDI_TOLERANCE,
                                                   maxiter=ARNOLDI_RESTARTS, v0=start)
        except scipy.sparse.linalg.ArpackNoConvergence as failed:
            # ARPACK may report a failure with all k converged (a conjugate pair split at the k-th)
            if len(failed.eigenvalues) < k:
                return None
            mu, vectors = failed.eigenvalues, failed.eigenvectors
        lam = shift + 1.0 / mu
        reach = np.abs(lam - shift).max() - abs(shift)  # every λ with |λ| < reach is among these
        wanted, short = radius, 0
        if count is not None:
            moving = np.sort(np.abs(lam[vibrating(lam)]))
            short = max(count - len(moving), 0)
            wanted = min(radius, moving[count - 1] + margin if not short else np.inf)
        if reach > wanted:
            keep = np.abs(lam) <= radius
            return lam[keep], vectors[:n, keep]
        k += 2 * short + ARNOLDI_STEP
    return None


def quadratic_eigenproblem(mass: np.ndarray, damping: np.ndarray, stiffness: np.ndarray,
                           count: int | None = None, solver: str = "dense", basis: "ModalBasis | None" = None,
                           projected: tuple | None = None):
    """Eigenvalues with positive imaginary part, by ascending |λ|, and their displacement vectors.

    Returns (λ, Φ) with Φ[:, k] normalised to unit length and its largest entry real. Static and
    (nearly) overdamped roots, damping ratio 0.99 or more, are left out: with gyroscopic terms an
    overdamped pair picks up a vanishing imaginary part and would pose as a mode near 0 Hz.
    With ``count``, at least the ``count`` lowest (the sparse solver may return a few more).
    """
    lam, vec = nearest_eigenpairs(mass, damping, stiffness, count=count, solver=solver, basis=basis, projected=projected)
    keep = vibrating(lam)
    lam, vec = lam[keep], vec[:, keep]
    order = np.argsort(np.abs(lam))
    return lam[order], normalised(vec[:, order])


def normalised(vectors: np.ndarray) -> np.ndarray:
    """The columns at unit length, each one's largest entry real and positive."""
    vectors = vectors / np.linalg.norm(vectors, axis=0)
    peak = vectors[np.abs(vectors).argmax(axis=0), np.arange(vectors.shape[1])]
    return vectors * (np.abs(peak) / peak)


def natural_frequency_hz(lam: np.ndarray) -> np.ndarray:
    """Natural frequency |λ|/2π (the undamped one for proportional damping)."""
    return np.abs(lam) / (2.0 * np.pi)


def damped_frequency_hz(lam: np.ndarray) -> np.ndarray:
    """Damped natural frequency Im(λ)/2π, at which a free vibration oscillates."""
    return lam.imag / (2.0 * np.pi)


def damping_ratio(lam: np.ndarray) -> np.ndarray:
    return -lam.real / np.abs(lam)


# ----------------------------------------------------------------------------- reduction
# the error a mode's bound may show, relative to |λ|
TOLERANCE = 1e-6
# a correction direction is kept where it adds more than this (relative singular value)
DIRECTION_CUTOFF = 1e-10
# Ritz values closer than this (relative) form a cluster (a lateral pair split by a slow spin): the
# gap is measured from the cluster, whose block residual bounds its members
CLUSTER = 0.05


@dataclass(frozen=True)
class ModalBasis:
    """M-orthonormal real basis (n, m), and the factors the check needs (M's Cholesky)."""

    vectors: np.ndarray
    mass_factor: tuple

    @property
    def size(self) -> int:
        return self.vectors.shape[1]


def modal_basis(mass: np.ndarray, stiffness: np.ndarray, size: int, loads: list[np.ndarray] = ()) -> ModalBasis:
    """The ``size`` lowest undamped modes of (K, M) and the static responses K⁻¹F to ``loads`` (each (n, k),
    from the modes: see modal_loads), M-orthonormalised; K symmetric part used, a singular K shifted."""
    n = mass.shape[0]
    k_sym = 0.5 * (stiffness + stiffness.T)
    m_sym = 0.5 * (mass + mass.T)
    _, phi = scipy.linalg.eigh(k_sym, m_sym, subset_by_index=(0, min(size, n) - 1))
    columns = [phi]
    if len(loads):
        static = scipy.linalg.cho_solve(scipy.linalg.cho_factor(static_stiffness(k_sym, m_sym)), np.hstack(loads))
        # what the modes already hold is removed (M-orthogonally), the rest compressed by its SVD
        static = static - phi @ (phi.T @ (m_sym @ static))
        weight = np.sqrt(np.einsum("ij,ij->j", static, m_sym @ static))
        weight[weight == 0] = 1.0
        u, s, _ = np.linalg.svd(static / weight, full_matrices=False)
        columns.append(u[:, s > DIRECTION_CUTOFF * s.max(initial=0.0)] if s.size and s.max() > 0 else u[:, :0])
    return ModalBasis(m_orthonormal(np.hstack(columns), m_sym), scipy.linalg.cho_factor(m_sym))


def static_stiffness(k_sym, m_sym):
    """The symmetric stiffness (dense or sparse) for static responses, shifted by a little mass where it is
    singular (a free rigid-body motion)."""
    dense_k, dense_m = (x.toarray() if scipy.sparse.issparse(x) else x for x in (k_sym, m_sym))
    try:
        np.linalg.cholesky(dense_k)
        return k_sym
    except np.linalg.LinAlgError:
        return k_sym + m_sym * max(1.0, np.trace(dense_k) / np.trace(dense_m)) * 1e-6


def m_orthonormal(vectors: np.ndarray, mass, weighted: np.ndarray | None = None) -> np.ndarray:
    """An M-orthonormal basis (real or complex) of the columns' span (M symmetric, dense or sparse), directions
    adding less than DIRECTION_CUTOFF (relative, the columns scaled to unit M-norm first) dropped.
    ``weighted``: M @ vectors, where the caller has it."""
    weighted = mass @ vectors if weighted is None else weighted
    gram = (vectors.conj().T if np.iscomplexobj(vectors) else vectors.T) @ weighted
    # the columns scaled to unit M-norm on the Gram matrix's two sides, and in the combination taken
    scale = 1.0 / np.sqrt(np.maximum(np.real(np.diagonal(gram)), np.finfo(float).tiny))
    gram *= scale[:, None]
    gram *= scale
    w, v = np.linalg.eigh(gram)
    keep = w > DIRECTION_CUTOFF * w.max()
    return vectors @ (v[:, keep] * (scale[:, None] / np.sqrt(w[keep])))


def modal_loads(modes: np.ndarray, *terms: np.ndarray) -> list[np.ndarray]:
    """The loads term @ modes whose static responses enrich a basis (``terms``: the speed-dependent and the
    non-proportional parts of D and K, e.g. their change from rest to the top speed)."""
    return [t @ modes for t in terms if np.any(t)]


def reduced_eigenpairs(basis: ModalBasis, mass: np.ndarray, damping: np.ndarray, stiffness: np.ndarray,
                       count: int, margin: float = 0.0, tolerance: float = TOLERANCE, projected: tuple | None = None):
    """Eigenvalues (Im λ > 0, vibrating, by |λ|) and displacement vectors of the ``count`` lowest modes
    plus those within ``margin`` of the count-th, from the basis; None where one fails the check
    (module docstring) or the basis holds too few (the caller then solves in full). ``projected``:
    Bᵀ(M, D, K)B where the caller has them (a Campbell diagram projects its matrices' speed
    coefficients once); the check always uses the full M, D, K (dense or scipy.sparse)."""
    b = basis.vectors
    reduced = projected if projected is not None else [b.T @ (x @ b) for x in (mass, damping, stiffness)]
    lam, vec = scipy.linalg.eig(state_matrix(*reduced))
    vec = vec[:basis.size]
    modes = vibrating(lam)
    everything = lam
    lam, vec = lam[modes], vec[:, modes]
    order = np.argsort(np.abs(lam))
    lam, vec = lam[order], vec[:, order]
    if len(lam) < count:
        return None
    limit = np.abs(lam[count - 1]) + margin
    take = np.abs(lam) <= limit
    if take.all():   # the basis must reach beyond what is asked, or a mode may be missing above it
        return None
    lam, x = lam[take], b @ vec[:, take]
    bound = error_bound(lam, x, mass, damping, stiffness, basis.mass_factor, everything)
    if not np.all(bound <= tolerance * np.abs(lam)):
        return None
    return lam, x


def error_bound(lam, x, mass, damping, stiffness, mass_factor, ritz) -> np.ndarray:
    """min(ρ, ρ²/δ) for each pair (λ̃, x) (module docstring), ``ritz`` every Ritz value, for the gaps."""
    mx, kx = real_times(mass, x), real_times(stiffness, x)
    residual = lam**2 * mx + lam * real_times(damping, x) + kx
    inverse_mass_residual = scipy.linalg.cho_solve(mass_factor, residual)
    top = np.sqrt(np.abs(np.einsum("ij,ij->j", np.conj(residual), inverse_mass_residual)))
    energy = np.real(np.einsum("ij,ij->j", np.conj(x), kx) + np.abs(lam) ** 2 * np.einsum("ij,ij->j", np.conj(x), mx))
    return gap_bound(lam, top / np.sqrt(np.abs(energy)), ritz)


def gap_bound(lam: np.ndarray, rho: np.ndarray, ritz: np.ndarray) -> np.ndarray:
    """min(ρ, ρ²/δ) for approximate eigenvalues λ̃ with energy-norm residuals ρ (module docstring), the gap δ
    measured to the values ``ritz`` (every other approximate eigenvalue, both of each conjugate pair)."""
    # a cluster (values within CLUSTER of each other): its block residual, the root sum of its members'
    # squared residuals, over its gap to the values outside
    inside = np.abs(lam[:, None] - lam[None, :]) <= CLUSTER * np.abs(lam)[:, None]
    rho_cluster = np.sqrt(inside.astype(float) @ rho**2)
    distance = np.abs(lam[:, None] - ritz[None, :])
    gap = np.where(distance > CLUSTER * np.abs(lam)[:, None], distance, np.inf).min(axis=1)
    return np.minimum(rho, rho_cluster**2 / gap)


def as_real(x: np.ndarray) -> np.ndarray:
    """A complex (n, m) block as the real (n, 2m) one holding each column's real and imaginary parts side by side
    (a view where x is C-contiguous): a real matrix times it is the real view of that matrix times x."""
    return np.ascontiguousarray(x).view(np.float64)


def real_times(a, x: np.ndarray) -> np.ndarray:
    """a @ x for a real (dense or sparse) a and a complex (n, m) x, as one real product with x's real view
    (as_real): NumPy would copy a dense a to complex first, SciPy a sparse one's entries, and multiply in
    complex arithmetic. A real x is multiplied as it is."""
    if not np.iscomplexobj(x):
        return a @ x
    return np.ascontiguousarray(a @ as_real(x)).view(np.complex128)
