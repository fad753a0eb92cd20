"""Modes followed from one speed to the next (the ``tracked`` solver of a Campbell diagram).

At each speed the basis is the real and imaginary parts of the previous speed's T followed modes,
M-orthonormalised (m ≤ 2T real vectors), and
1. Rayleigh-Ritz on it: the 2m × 2m first-order projected problem (M projects to I), dense; the
   Ritz vectors' products with M, D, K come from the basis's;
2. two static-correction steps on the full matrices, x ← x − K̂⁻¹(λ²M + λD + K)x with λ the Ritz
   value and K̂ the symmetric stiffness at rest (a sparse LU made once per diagram), then λ ← the
   energy Rayleigh quotient of (x, λx): the residual's content in the modes above, which so few
   vectors cannot hold, falls by about (|λ|/ω_k)² a step (measured: one step leaves 2-11 modes
   failing the check at every speed of the rig, a third grows the content of the modes below
   again);
3. the check of modal.py on each mode, from the lowest up past those asked: ρ the energy-norm
   residual of (x, λx) against its Rayleigh quotient λ, min(ρ, ρ²/δ) ≤ 1e-6|λ| (Bauer-Fike and
   Kato-Temple for a normal operator, δ the gap to the other modes' values); and the corrected
   vectors must stay independent (two drawn to one mode would pass the bound, and the count too,
   the mode they left being missing);
4. the count: by Sylvester's law of inertia, the number of negative eigenvalues of the Hermitian
   Q(iω) = K_s − ω²M + iωG (K_s, G: the symmetric part of K and the skew part of D, the undamped
   gyroscopic system) is the number of its eigenfrequencies below ω where K_s > 0 (Duffin's
   minimax principle for gyroscopic systems); taken from a sparse LDLᴴ (SuperLU with diagonal
   pivots and a symmetric ordering) at an ω in a gap of at least SEPARATION above the modes asked,
   it must equal the number of followed modes below ω, or a mode is missing: one entering from
   above between the speeds, or one that the basis never held.
Where any step fails, None: the caller solves that speed the sparse way (ARPACK, with its proof
that no mode below those asked is missing) and follows from there.

What this does not prove: with damping the first-order operator is not normal (the bound holds to
first order in the damping, as for the reduced solver) and the count is that of the undamped
gyroscopic system, whose frequencies the damped |λ| only approach (on the rig within 0.1 %; the
gap demanded around ω is 2 %): a damped mode shifted across ω by its damping would make the count
fail (a sparse solve, not a wrong answer), one mode missing while another is shifted the other way
across the same ω would not be seen. The gaps δ are measured to the followed modes' values, not to
the exact spectrum, as in the reduced solver.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg
import scipy.sparse
import scipy.sparse.linalg

from .modal import TOLERANCE, gap_bound, m_orthonormal, nearest_eigenpairs, static_stiffness, vibrating

# a sparse solve asks this many modes more than the count, so that some are followed beyond those asked
GUARD = 2
# static-correction steps at each speed (module docstring)
CORRECTIONS = 2
# the smallest eigenvalue the corrected vectors' normalised M-Gram matrix may have (two vectors drawn to one
# mode make it 0; measured over the benchmark's 50 speeds: 0.67 or more on the rig, 0.65 on the 48-element rotor)
INDEPENDENCE = 0.05
# the count is taken in a gap between followed modes at least this wide (relative), above those asked
SEPARATION = 0.02


class Pencil:
    """M, D(Ω) = Σ Ω^p D_p, K(Ω) = Σ Ω^p K_p (scipy.sparse coefficients), for following modes along Ω: the
    products a speed needs from one sparse product of all coefficients, stacked, per block of vectors, and
    the matrices at a speed on one symmetric sparsity pattern (the Hermitian Q(iω) from its entries)."""

    def __init__(self, mass, damping: tuple, stiffness: tuple):
        self.n = n = mass.shape[0]
        coefficients = (mass,) + tuple(damping) + tuple(stiffness)
        self.powers = (len(damping), len(stiffness))
        self.mass = scipy.sparse.csr_matrix(mass)
        self.stacked = scipy.sparse.vstack(coefficients + tuple(k.T for k in stiffness)).tocsr()
        pattern = sum(abs(scipy.sparse.csr_matrix(c)) + abs(scipy.sparse.csr_matrix(c)).T for c in coefficients).tocsr()
        pattern.sum_duplicates()
        pattern.sort_indices()
        rows = np.repeat(np.arange(n), np.diff(pattern.indptr))
        keys = rows * n + pattern.indices
        self.indices, self.indptr = pattern.indices, pattern.indptr
        self.transpose = np.searchsorted(keys, pattern.indices * n + rows)   # entry (j, i) of each (i, j)

        def entries(c):
            c = scipy.sparse.coo_matrix(c)
            out = np.zeros(len(keys))
            np.add.at(out, np.searchsorted(keys, c.row * n + c.col), c.data)
            return out

        self.entries = np.array([entries(c) for c in coefficients])
        self.transposed_entries = self.entries[:, self.transpose]

    def _weights(self, speed: float) -> np.ndarray:
        """Rows: M, D, K as combinations of the coefficients (M, D_0 …, K_0 …), and Kᵀ of the transposed K_p."""
        nd, nk = self.powers
        weights = np.zeros((4, 1 + nd + 2 * nk))
        weights[0, 0] = 1.0
        weights[1, 1:1 + nd] = speed ** np.arange(nd)
        weights[2, 1 + nd:1 + nd + nk] = weights[3, 1 + nd + nk:] = speed ** np.arange(nk)
        return weights

    def products(self, x: np.ndarray, speed: float):
        """M x, D x, K x and Kᵀx at the speed."""
        blocks = (self.stacked @ x).reshape(-1, self.n * x.shape[1])
        return tuple((self._weights(speed) @ blocks).reshape(4, self.n, x.shape[1]))

    def at(self, speed: float):
        """M, D, K at the speed (CSR, on the common pattern)."""
        entries = self._weights(speed)[:3, :len(self.entries)] @ self.entries
        return tuple(scipy.sparse.csr_matrix((e, self.indices, self.indptr), shape=(self.n, self.n)) for e in entries)

    def hermitian(self, omega: float, speed: float) -> scipy.sparse.csc_matrix:
        """K_s − ω²M + iωG at the speed (module docstring), CSC."""
        weights = self._weights(speed)[:3, :len(self.entries)]
        (m, d, k), (_, d_t, k_t) = weights @ self.entries, weights @ self.transposed_entries
        h = 0.5 * (k + k_t) - omega**2 * m + 0.5j * omega * (d - d_t)
        # a Hermitian matrix's columns are its conjugated rows
        return scipy.sparse.csc_matrix((np.conj(h), self.indices, self.indptr), shape=(self.n, self.n))


class Follower:
    """The modes of a Pencil (M, D(Ω), K(Ω)) followed along the speeds: each
    speed's from the last one's (followed_eigenpairs), or solved the sparse way (ARPACK, with its proof
    that none below those asked is missing) at the first speed and wherever the check or the count fails.
    ``top_margin``: the largest margin any speed will ask (the sparse solves reach past it, so that the
    followed modes keep reaching past those asked as the margin grows); ``sparse_solves`` counts them."""

    def __init__(self, pencil: "Pencil", count: int, top_margin: float):
        self.pencil = pencil
        self.count, self.top_margin = count, top_margin
        mass, _, at_rest = pencil.at(0.0)
        self.mass_factor = scipy.sparse.linalg.splu(mass.tocsc())
        self.static_factor = scipy.sparse.linalg.splu(static_stiffness(0.5 * (at_rest + at_rest.T), mass).tocsc())
        self.previous = None
        self.sparse_solves = 0

    def __call__(self, speed: float, margin: float):
        """(λ, x): every vibrating mode (Im λ > 0, by |λ|) up to the count-th smallest |λ| plus ``margin``, and some
        beyond; displacement vectors (n, m)."""
        followed = None
        if self.previous is not None:
            followed = followed_eigenpairs(self.pencil, speed, self.previous, self.count, margin, self.mass_factor,
                                           self.static_factor)
        if followed is None:
            self.sparse_solves += 1
            lam, vectors = nearest_eigenpairs(*self.pencil.at(speed), count=self.count + GUARD, margin=self.top_margin,
                                              solver="sparse")
            keep = np.flatnonzero(vibrating(lam))
            keep = keep[np.argsort(np.abs(lam[keep]))]
            followed = lam[keep], vectors[:, keep]
        self.previous = followed[1]
        return followed


def followed_eigenpairs(pencil: Pencil, speed: float, previous: np.ndarray, count: int, margin: float,
                        mass_factor, static_factor, tolerance: float = TOLERANCE):
    """(λ, x) of the modes followed from ``previous`` (n, T complex, the last speed's), Im λ > 0, by |λ|: every
    mode up to the ``count``-th smallest |λ| plus ``margin``, and those above it that pass the check, or None
    where the check or the count fails (module docstring). ``mass_factor`` and ``static_factor``: sparse LU
    factors (splu) of M and of the symmetric stiffness at rest."""
    mass = pencil.mass
    basis = m_orthonormal(np.hstack([previous.real, previous.imag]), mass)
    p = basis.shape[1]
    on_basis = pencil.products(basis, speed)
    state = np.zeros((2 * p, 2 * p))
    state[:p, p:] = np.eye(p)
    state[p:, :p] = -(basis.T @ on_basis[2])
    state[p:, p:] = -(basis.T @ on_basis[1])
    ritz, vectors = scipy.linalg.eig(state, overwrite_a=True, check_finite=False)
    keep = np.flatnonzero(vibrating(ritz))
    keep = keep[np.argsort(np.abs(ritz[keep]))]
    if len(keep) < count + 1:
        return None
    lam, coordinates = ritz[keep], vectors[:p, keep]
    # the Ritz vectors' products from the basis's; then each correction's own
    x, (mx, dx, kx, ktx) = basis @ coordinates, (y @ coordinates for y in on_basis)
    for _ in range(CORRECTIONS):
        x = x - _solve(static_factor, lam**2 * mx + lam * dx + kx)
        mx, dx, kx, ktx = (y[:, :x.shape[1]] + 1j * y[:, x.shape[1]:]
                           for y in pencil.products(np.hstack([x.real, x.imag]), speed))
    lam, rho = energy_quotient(lam, x, mx, dx, kx, ktx, mass_factor)
    rest = np.ones(len(ritz), dtype=bool)
    rest[keep] = False
    others = np.concatenate([lam, np.conj(lam), ritz[rest]])
    passing = gap_bound(lam, rho, others) <= tolerance * np.abs(lam)
    followed = int(np.argmin(passing)) if not passing.all() else len(lam)   # the passing ones from the lowest up
    order = np.argsort(np.abs(lam[:followed]))
    lam, x, mx = lam[:followed][order], x[:, :followed][:, order], mx[:, :followed][:, order]
    if followed < count + 1 or not _independent(x, mx):
        return None
    frequency = np.abs(lam)
    asked = int(np.sum(frequency <= frequency[count - 1] + margin))
    ratios = frequency[asked:] / frequency[asked - 1:-1]
    if not len(ratios) or ratios.max() < 1.0 + SEPARATION:
        return None
    below = asked + int(np.argmax(ratios))     # the widest gap above the modes asked
    omega = np.sqrt(frequency[below - 1] * frequency[below])
    if not count_agrees(pencil, speed, omega, below):
        return None
    return lam, x


def count_agrees(pencil: Pencil, speed: float, omega: float, below: int) -> bool:
    """Whether the undamped gyroscopic system has ``below`` eigenfrequencies below ω at the speed (the count)."""
    return undamped_count(pencil.hermitian(omega, speed)) == below


def _independent(x: np.ndarray, mx: np.ndarray) -> bool:
    """Whether no two of the corrected vectors were drawn to one mode: the smallest eigenvalue of their
    normalised M-Gram matrix above INDEPENDENCE (the modes of a lightly damped rotor are nearly M-orthogonal)."""
    gram = np.conj(x.T) @ mx
    scale = 1.0 / np.sqrt(np.real(np.diag(gram)))
    return bool(np.linalg.eigvalsh(gram * scale[:, None] * scale[None, :]).min() > INDEPENDENCE)


def _solve(factor, b: np.ndarray) -> np.ndarray:
    """A real sparse LU factor (splu) applied to complex right-hand sides."""
    both = factor.solve(np.ascontiguousarray(np.hstack([b.real, b.imag])))
    return both[:, :b.shape[1]] + 1j * both[:, b.shape[1]:]


def energy_quotient(lam, x, mx, dx, kx, ktx, mass_factor):
    """The Rayleigh quotient μ of z = (x, λx) for the first-order operator in the energy inner product
    ⟨(u, v), (u', v')⟩ = u'ᴴK_s u + v'ᴴMv (K_s = (K + Kᵀ)/2), and the relative residual ‖Az − μz‖/‖z‖,
    for each column, from the products M x, D x, K x, Kᵀx."""
    xkx = np.real(np.einsum("ij,ij->j", np.conj(x), 0.5 * (kx + ktx)))
    xmx = np.real(np.einsum("ij,ij->j", np.conj(x), mx))
    norm = xkx + np.abs(lam) ** 2 * xmx
    mu = (lam * xkx - np.conj(lam) * np.einsum("ij,ij->j", np.conj(x), kx + lam * dx)) / norm
    g = kx + lam * dx + mu * lam * mx
    residual = np.abs(lam - mu) ** 2 * xkx + np.real(np.einsum("ij,ij->j", np.conj(g), _solve(mass_factor, g)))
    return mu, np.sqrt(np.abs(residual) / norm)


def undamped_count(hermitian: scipy.sparse.csc_matrix) -> int:
    """The number of negative eigenvalues of a Hermitian matrix (K_s − ω²M + iωG: module docstring), or -1
    where the sparse LDLᴴ had to leave its diagonal pivots (its count would not be the inertia)."""
    try:
        factor = scipy.sparse.linalg.splu(hermitian, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                                          options={"SymmetricMode": True})
    except RuntimeError:   # exactly singular: ω an eigenfrequency
        return -1
    if not np.array_equal(factor.perm_r, factor.perm_c):
        return -1
    return int(np.sum(factor.U.diagonal().real < 0.0))
