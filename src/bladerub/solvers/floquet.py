"""Natural modes of a linear time-periodic system M(θ) q̈ + D(θ) q̇ + K(θ) q = 0, θ = Ωt.

Each X(θ) = Σ_h b_h(θ) X_h on the basis b = (1, cos θ, sin θ, cos 2θ, sin 2θ). A mode is a
Floquet solution q(t) = e^{λt} P(Ωt) with P 2π-periodic; λ is defined modulo iΩ, and the
representative chosen here is the one whose frequency is that of P's dominant harmonic
(mass-weighted), so that λ is what the coordinates holding most of the mode's energy see.

Two solvers give modes in this one form (:class:`PeriodicModes`):

- :func:`rotating_frame_modes`: some coordinate pairs (x, y) turned into the frame that rotates
  at Ω, q = R(θ) p, where the equations may become time-invariant (checked, never assumed); the
  constant eigenproblem there is exact and P(θ) = R(θ) φ.
- :func:`floquet_modes`: the monodromy matrix over one period T = 2π/Ω, by a fourth-order
  commutator-free Magnus integrator (two matrix exponentials per step, all columns at once), on
  the mean system's complex modes up to a cutoff (:func:`state_basis`); its multipliers give
  λ = log(ρ)/T and its eigenvectors P.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.optimize
import scipy.sparse

from .modal import OVERDAMPED_RATIO, nearest_eigenpairs

# the rotating frame is used where the turned matrices vary by less than this, relative
ROTATING_FRAME_TOLERANCE = 1e-9
# Tolerance of the Floquet frequencies: 1e-5 (tests/test_floquet.py). With these steps per period
# the fourth-order Magnus scheme gives the test rig's frequencies to about 1e-6 at 1000 rev/min
# and above; a strongly varying system (a 2.5:1 anisotropic Jeffcott rotor at 600 rev/min) to 2e-6.
STEPS_PER_PERIOD = 32
SAMPLES_PER_PERIOD = 16
_GAUSS = 0.5 - np.sqrt(3.0) / 6.0, 0.5 + np.sqrt(3.0) / 6.0
_CF4 = (3.0 + 2.0 * np.sqrt(3.0)) / 12.0, (3.0 - 2.0 * np.sqrt(3.0)) / 12.0


@dataclass(frozen=True)
class PeriodicModes:
    """Modes q(t) = e^{λt} P(Ωt): exponents (m,), P sampled at θ_j = 2πj/S, shape (m, S, n); the speed Ω,
    or one per mode (m,) where modes of many speeds are gathered (a Campbell diagram's)."""

    exponent: np.ndarray
    periodic: np.ndarray
    speed: float

    @property
    def angles(self) -> np.ndarray:
        s = self.periodic.shape[1]
        return 2.0 * np.pi * np.arange(s) / s


def matrices_at(harmonics: np.ndarray, angle: float) -> np.ndarray:
    return np.tensordot(basis_at(angle), harmonics, 1)


def harmonic_content(periodic: np.ndarray, weight: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(k, e_k): P's harmonics k (P = Σ_k c_k e^{ikθ}) and their weighted content Re(c_kᴴ W c_k).

    ``periodic`` is (..., S, n); the content has shape (..., S), k in FFT order.
    """
    s = periodic.shape[-2]
    c = np.fft.fft(periodic, axis=-2) / s
    content = np.real(np.sum(np.conj(c) * times_transpose(c, weight), axis=-1))
    return np.fft.fftfreq(s, 1.0 / s).astype(int), content


def times_transpose(vectors: np.ndarray, weight: np.ndarray) -> np.ndarray:
    """vectors @ weightᵀ for vectors (..., n), through a sparse copy of the weight (a rotor's
    matrices are mostly zeros: the shaft's bands and the blades' blocks)."""
    flat = vectors.reshape(-1, vectors.shape[-1])
    # the product reads its right-hand side row by row: a contiguous copy first is twice as fast
    return (scipy.sparse.csr_matrix(weight) @ np.ascontiguousarray(flat.T)).T.reshape(vectors.shape)


def shift_harmonic(modes: PeriodicModes, k: np.ndarray) -> PeriodicModes:
    """The same modes written with λ + ikΩ and P e^{-ikθ} (k per mode)."""
    k = np.asarray(k)
    phase = np.exp(-1j * np.outer(k, modes.angles))
    return PeriodicModes(modes.exponent + 1j * k * modes.speed, modes.periodic * phase[:, :, None], modes.speed)


def resolve_aliases(modes: PeriodicModes, weight: np.ndarray, near: np.ndarray | int = 0) -> PeriodicModes:
    """Each λ moved to its P's dominant (W-weighted) harmonic.

    S samples tell the harmonics apart only modulo S: ``near`` (a harmonic per mode, where its
    content is expected to lie) picks the alias within S/2 of it.
    """
    k, content = harmonic_content(modes.periodic, weight)
    s = len(k)
    near = np.broadcast_to(np.asarray(near, dtype=int), modes.exponent.shape)
    dominant = near + np.mod(k[np.argmax(content, axis=1)] - near + s // 2, s) - s // 2
    return shift_harmonic(modes, dominant)


def vibrating_modes(modes: PeriodicModes) -> PeriodicModes:
    """The modes with Im λ > 0, by ascending |λ|: one of each conjugate pair (their harmonics mirror).

    Static and overdamped roots (damping ratio 0.99 or more) are dropped, as in the eigenproblem.
    """
    lam = modes.exponent
    keep = (lam.imag > 0.0) & (-lam.real < OVERDAMPED_RATIO * np.abs(lam))
    order = np.flatnonzero(keep)[np.argsort(np.abs(lam[keep]))]
    return PeriodicModes(lam[order], modes.periodic[order], modes.speed if np.ndim(modes.speed) == 0 else modes.speed[order])


# ----------------------------------------------------------------------------- rotating frame
def rotating_frame_matrices(mass_h, damping_h, stiffness_h, speed: float, pairs: np.ndarray, angle: float):
    """M̃, D̃, K̃ of the equations in p, q = R(θ)p, at constant Ω (Rᵀ applied from the left).

    q̇ = R ṗ + ΩR′p and q̈ = R p̈ + 2ΩR′ṗ + Ω²R″p give M̃ = RᵀMR, D̃ = Rᵀ(DR + 2ΩMR′),
    K̃ = Rᵀ(KR + ΩDR′ + Ω²MR″): Coriolis and centripetal terms of the turned coordinates.
    R and its derivatives touch only the pairs' 2 × 2 blocks, so they are applied as such.
    """
    m, d, k = (matrices_at(h, angle) for h in (mass_h, damping_h, stiffness_h))
    turned_m = _times_rotation(m, pairs, angle, 0)
    turned_d = _times_rotation(d, pairs, angle, 0) + 2.0 * speed * _times_rotation(m, pairs, angle, 1)
    turned_k = (_times_rotation(k, pairs, angle, 0) + speed * _times_rotation(d, pairs, angle, 1)
                + speed**2 * _times_rotation(m, pairs, angle, 2))
    return tuple(_times_rotation(x.T, pairs, angle, 0).T for x in (turned_m, turned_d, turned_k))


def csr_entries(values: np.ndarray, rows: np.ndarray, cols: np.ndarray, n: int) -> scipy.sparse.csr_matrix:
    """An n × n CSR matrix of the values on the entries (rows, cols) (duplicates summed), without its zeros."""
    out = scipy.sparse.csr_matrix((values, (rows, cols)), shape=(n, n))
    out.eliminate_zeros()
    return out


class TurnedPattern:
    """rotating_frame_matrices at θ = 0 (where the turned coordinates are the model's) on entries: for
    harmonics given on their entries (rows, cols) of n × n, (5, entries) each (RotorModel.harmonic_entries),
    the turned matrices' entries (``rows``, ``cols``, row by row) and their values at a speed.

    At θ = 0, R = I, and R′ and R″ act on the pairs' columns only: X R′ moves column y to x and −x to y,
    X R″ is −X on the pairs' columns; the terms are added in the dense function's order.
    """

    def __init__(self, rows: np.ndarray, cols: np.ndarray, n: int, pairs: np.ndarray):
        partner = np.full(n, -1)
        partner[pairs[:, 0]], partner[pairs[:, 1]] = pairs[:, 1], pairs[:, 0]
        sign = np.zeros(n)
        sign[pairs[:, 0]], sign[pairs[:, 1]] = -1.0, 1.0
        self.paired = np.flatnonzero(partner[cols] >= 0)
        self.flip = sign[cols[self.paired]]
        place, where = np.unique(np.concatenate([rows * n + cols, rows[self.paired] * n + partner[cols[self.paired]]]),
                                 return_inverse=True)
        self.rows, self.cols, self.n = place // n, place % n, n
        self.own, self.first = where[:len(rows)], where[len(rows):]

    def _spread(self, values: np.ndarray) -> np.ndarray:
        out = np.zeros(len(self.rows))
        out[self.own] = values
        return out

    def matrices(self, mass: np.ndarray, damping: np.ndarray, stiffness: np.ndarray, speed: float):
        """M̃, D̃, K̃'s values on the entries at the speed, from the harmonics' (5, entries) values."""
        at_rest = basis_at(0.0)
        m, d, k = (at_rest @ h for h in (mass, damping, stiffness))
        m_paired, d_paired = m[self.paired], d[self.paired]
        turned_d, turned_k = self._spread(d), self._spread(k)
        turned_d[self.first] += 2.0 * speed * (m_paired * self.flip)
        turned_k[self.first] += speed * (d_paired * self.flip)
        turned_k[self.own[self.paired]] += speed**2 * -m_paired
        return self._spread(m), turned_d, turned_k

    def csr(self, values: np.ndarray) -> scipy.sparse.csr_matrix:
        """The n × n CSR matrix of values on the entries."""
        return csr_entries(values, self.rows, self.cols, self.n)


def _times_rotation(a: np.ndarray, pairs: np.ndarray, angle: float, derivative: int) -> np.ndarray:
    """a @ R(θ) or a @ the θ-derivative of R (a rotation by θ of every (x, y) pair, identity elsewhere: q = R p),
    the pairs' columns combined in place of a dense product."""
    c, s = np.cos(angle), np.sin(angle)
    (r00, r01), (r10, r11) = {0: ((c, -s), (s, c)), 1: ((-s, -c), (c, -s)), 2: ((-c, s), (-s, -c))}[derivative]
    out = a.copy() if derivative == 0 else np.zeros_like(a)
    x, y = a[:, pairs[:, 0]], a[:, pairs[:, 1]]
    out[:, pairs[:, 0]] = x * r00 + y * r10
    out[:, pairs[:, 1]] = x * r01 + y * r11
    return out


def rotating_frame_variation(mass_h, damping_h, stiffness_h, speed: float, pairs: np.ndarray) -> float:
    """Largest relative change of M̃, D̃, K̃ over the angle: 0 (to round-off) where the frame makes them constant.

    R′ = RJ and R″ = RJ² with J constant, so M̃, D̃, K̃ are constant where RᵀXR is for X = M, D, K.
    In complex coordinates z = x + iy of the pairs R is diagonal, e^{isθ} (s = 1 for z, -1 for z̄,
    0 elsewhere), and entry (i, j) of the turned X(θ) = Σ_k C_k e^{ikθ} (k = -2 … 2) holds
    (C_k)_ij e^{i(k + s_j - s_i)θ}: constant exactly where (C_k)_ij vanishes for every k ≠ s_i - s_j.
    The largest such coefficient over the largest of all is returned (``speed`` enters through
    the harmonics only).
    """
    groups = []
    for harmonics in (mass_h, damping_h, stiffness_h):
        # the pattern of all harmonics at once: one pass over an n × n map instead of nonzero on (5, n, n)
        rows, cols = np.nonzero(np.any(harmonics != 0.0, axis=0))
        groups.append((rows, cols, [harmonics[:, rows, cols]]))
    return _variation(mass_h.shape[1], groups, pairs)


def rotating_frame_variation_entries(rows: np.ndarray, cols: np.ndarray, n: int, mass, damping, stiffness,
                                     pairs: np.ndarray) -> float:
    """rotating_frame_variation of harmonics given on their entries (rows, cols) of an n × n pattern: each
    argument a sequence of (5, entries) arrays, one per speed (RotorModel.harmonic_entries)."""
    return _variation(n, [(rows, cols, [*mass, *damping, *stiffness])], pairs)   # one pattern for all


def _variation(n: int, groups, pairs: np.ndarray) -> float:
    """The largest varying coefficient over the largest, for (rows, cols, [(5, entries) per speed]) groups."""
    sign = np.zeros(n, dtype=int)
    sign[pairs[:, 0]], sign[pairs[:, 1]] = 1, -1   # x's place holds z, y's place z̄
    exponents = np.array([0, 1, -1, 2, -2])[:, None]
    worst = 0.0
    for rows, cols, values in groups:
        place, real_part, imaginary_part = _in_pair_coordinates(n, rows, cols, pairs)
        varying = sign[place // n] - sign[place % n] != exponents   # (exponent, place)
        # one speed's matrix at a time: small arrays, each against its own largest coefficient
        for block in values:
            flat = np.ascontiguousarray(block.T)
            c = (real_part @ flat + 1j * (imaginary_part @ flat)).T
            size = np.abs(np.stack([c[0], 0.5 * (c[1] - 1j * c[2]), 0.5 * (c[1] + 1j * c[2]),
                                    0.5 * (c[3] - 1j * c[4]), 0.5 * (c[3] + 1j * c[4])]))
            scale = float(size.max(initial=0.0))
            if scale > 0:
                worst = max(worst, float(size[varying].max(initial=0.0)) / scale)
    return worst


def _in_pair_coordinates(n: int, rows: np.ndarray, cols: np.ndarray, pairs: np.ndarray):
    """Tᴴ X T for X given on its entries (rows, cols) of n × n, T the unitary change to z = (x + iy)/√2
    (x's place) and z̄ (y's place), as a linear map of the entries' values.

    Returns the places (row·n + column) and the map's real and imaginary parts, sparse (places × entries).
    Row x goes to z and z̄ with 1/√2, row y with ±i/√2; column x likewise with 1/√2 and column y with ∓i/√2.
    """
    r = 1.0 / np.sqrt(2.0)
    partner = np.full(n, -1)
    partner[pairs[:, 0]], partner[pairs[:, 1]] = pairs[:, 1], pairs[:, 0]
    is_x, is_y = np.zeros(n, bool), np.zeros(n, bool)
    is_x[pairs[:, 0]], is_y[pairs[:, 1]] = True, True
    # each index i maps to up to two new places, with coefficients for rows and for columns
    first = np.where(is_y, partner, np.arange(n))     # the x place (z) of i's pair, or i itself
    second = np.where(is_x, partner, np.where(is_y, np.arange(n), -1))   # the y place (z̄), -1 for singles
    row_c1 = np.where(is_x, r, np.where(is_y, 1j * r, 1.0))
    row_c2 = np.where(is_x, r, np.where(is_y, -1j * r, 0.0))
    col_c1, col_c2 = np.conj(row_c1), np.conj(row_c2)
    out_place, out_entry, out_weight = [], [], []
    for rt, rc in ((first, row_c1), (second, row_c2)):
        for ct, cc in ((first, col_c1), (second, col_c2)):
            ok = np.flatnonzero((rt[rows] >= 0) & (ct[cols] >= 0))
            out_place.append(rt[rows[ok]] * n + ct[cols[ok]])
            out_entry.append(ok)
            out_weight.append(rc[rows[ok]] * cc[cols[ok]])
    place, where = np.unique(np.concatenate(out_place), return_inverse=True)
    entry, weight = np.concatenate(out_entry), np.concatenate(out_weight)
    shape = (len(place), len(rows))
    return (place, scipy.sparse.csr_matrix((weight.real, (where, entry)), shape=shape),
            scipy.sparse.csr_matrix((weight.imag, (where, entry)), shape=shape))


def rotating_frame_modes(mass_h, damping_h, stiffness_h, speed: float, pairs: np.ndarray,
                         samples: int = SAMPLES_PER_PERIOD, largest: float = np.inf,
                         solver: str = "dense", count: int | None = None, basis=None) -> PeriodicModes:
    """Exact modes where the rotating frame makes the equations constant (check rotating_frame_variation first).

    Returned in the original coordinates, P(θ) = R(θ)φ, every eigenvalue up to |λ| = ``largest``
    with its alias resolved (see :func:`vibrating_modes` to keep one of each pair); the eigenvalues
    by ``solver`` (modal.nearest_eigenpairs). With ``count`` (sparse solver), at least the
    ``count`` vibrating modes of lowest |λ| in the original coordinates: R(θ)φ holds the harmonics
    -1, 0, 1 only, so turning moves |λ| by Ω at most, and a margin of 2Ω on the rotating frame's
    |λ| leaves none out. ``basis``: the reduced solver's (modal.ModalBasis), in the rotating
    coordinates at θ = 0, which are the model's.
    """
    m, d, k = rotating_frame_matrices(mass_h, damping_h, stiffness_h, speed, pairs, 0.0)
    lam, vectors = nearest_eigenpairs(m, d, k, radius=largest, count=count, margin=2.0 * speed, solver=solver,
                                      basis=basis)
    return turned_modes(lam, vectors, speed, pairs, samples, mass_h[0])


def turned_modes(lam: np.ndarray, vectors: np.ndarray, speed: float, pairs: np.ndarray, samples: int,
                 weight) -> PeriodicModes:
    """Eigenpairs (λ, φ) of the rotating-frame equations as modes in the model's coordinates, P(θ) = R(θ)φ,
    aliases resolved by the ``weight`` (the θ-mean mass, dense or sparse)."""
    shapes = vectors / np.linalg.norm(vectors, axis=0)
    return to_fixed_frame(PeriodicModes(lam, np.repeat(shapes.T[:, None, :], samples, axis=1), speed), pairs, weight)


def to_fixed_frame(modes: PeriodicModes, pairs: np.ndarray, weight: np.ndarray) -> PeriodicModes:
    """Modes found in the rotating coordinates p written in q = R(θ)p, aliases resolved again there."""
    periodic = _turned(modes.periodic, pairs, modes.angles)
    # turning moves a pair's content by one harmonic: the dominant one is within a few of 0
    return resolve_aliases(PeriodicModes(modes.exponent, periodic, modes.speed), weight, 0)


def to_rotating_frame(modes: PeriodicModes, pairs: np.ndarray) -> PeriodicModes:
    """The periodic parts seen in the rotating coordinates p = R(θ)ᵀq (the exponents unchanged)."""
    return PeriodicModes(modes.exponent, _turned(modes.periodic, pairs, -modes.angles), modes.speed)


def _turned(periodic: np.ndarray, pairs: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """R(θ_j) applied to each sample j of (m, S, n) periodic parts."""
    out = periodic.copy()
    c, s = np.cos(angles)[None, :, None], np.sin(angles)[None, :, None]
    x, y = periodic[:, :, pairs[:, 0]], periodic[:, :, pairs[:, 1]]
    out[:, :, pairs[:, 0]] = c * x - s * y
    out[:, :, pairs[:, 1]] = s * x + c * y
    return out


def basis_at(angle: float) -> np.ndarray:
    """(1, cos θ, sin θ, cos 2θ, sin 2θ): the harmonics' basis at an angle.

    The model's kinematics.harmonic_basis, which a solver may not import; hubsolve's compiled one
    would load numba into every modal analysis.
    """
    return np.array([1.0, np.cos(angle), np.sin(angle), np.cos(2.0 * angle), np.sin(2.0 * angle)])


# ----------------------------------------------------------------------------- Floquet
def period_order(*harmonics: np.ndarray) -> int:
    """2 where only the 2θ harmonics vary (the equations repeat every half turn), else 1."""
    return 2 if all(not np.any(h[1:3]) for h in harmonics) else 1


def first_order_harmonics(mass_h, damping_h, stiffness_h) -> tuple[np.ndarray, np.ndarray]:
    """E_h, F_h of E(θ) ẋ = F(θ) x, x = (q, q̇): E = diag(I, M), F = [[0, I], [-K, -D]]."""
    n = mass_h.shape[1]
    e = np.zeros((5, 2 * n, 2 * n))
    f = np.zeros((5, 2 * n, 2 * n))
    e[0, :n, :n] = np.eye(n)
    f[0, :n, n:] = np.eye(n)
    e[:, n:, n:] = mass_h
    f[:, n:, :n] = -stiffness_h
    f[:, n:, n:] = -damping_h
    return e, f


@dataclass(frozen=True)
class StateBasis:
    """Right and left eigenvectors (2n × r) of the θ-mean first-order system, Wᴴ E₀ V = I, and its eigenvalues."""

    right: np.ndarray
    left: np.ndarray
    eigenvalues: np.ndarray


def state_basis(mass_h, damping_h, stiffness_h, cutoff_hz: float = np.inf) -> StateBasis:
    """The mean system's complex modes with |λ| up to 2π·cutoff_hz, gyroscopic and damping terms included.

    Left out are modes far above the ones wanted and overdamped roots (damping ratio 0.99 or
    more, which stiffness-proportional damping makes of most high modes: they vibrate at nothing
    and would only cost); the periodic terms' coupling to them is what the reduction neglects
    (tests/test_floquet.py measures it on the test rig).
    """
    e, f = first_order_harmonics(mass_h, damping_h, stiffness_h)
    lam, left, right = scipy.linalg.eig(np.linalg.solve(e[0], f[0]), left=True, right=True)
    keep = (np.abs(lam) <= 2.0 * np.pi * cutoff_hz) & (-lam.real < OVERDAMPED_RATIO * np.abs(lam))
    lam, right = lam[keep], right[:, keep]
    left = np.linalg.solve(e[0].T, left[:, keep])      # a left vector of the pencil (F₀, E₀)
    n = mass_h.shape[1]
    right = right / np.sqrt(np.real(np.sum(np.conj(right[:n]) * (mass_h[0] @ right[:n]), axis=0)))
    left = left / np.conj(np.sum(np.conj(left) * (e[0] @ right), axis=0))
    return StateBasis(right, left, lam)


def monodromy(state_at, size: int, period: float, steps: int = STEPS_PER_PERIOD,
              samples: int = SAMPLES_PER_PERIOD, blocks: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """The propagators of ẋ = A(t)x (``state_at(t)`` gives A) over each of ``blocks`` equal parts of
    a period, (blocks, n, n), and from the start of its part to each sample time t_j = j·period/S.

    Fourth-order commutator-free Magnus: Φ ← exp(h(a₂A₁ + a₁A₂)) exp(h(a₁A₁ + a₂A₂)) Φ with A
    at the two Gauss points of each step; exact for constant A, so the stiff high modes of a
    beam model cost no step-size restriction.
    """
    if steps % samples or samples % blocks:
        raise ValueError(f"steps ({steps}) must be a multiple of samples ({samples}), samples of blocks ({blocks})")
    h = period / steps
    per_sample, per_block = steps // samples, steps // blocks
    phi = np.eye(size, dtype=complex)
    maps = np.empty((blocks, size, size), dtype=complex)
    at_samples = np.empty((samples, size, size), dtype=complex)
    for step in range(steps):
        if step % per_block == 0:
            phi = np.eye(size, dtype=complex)
        if step % per_sample == 0:
            at_samples[step // per_sample] = phi
        a1, a2 = (state_at((step + c) * h) for c in _GAUSS)
        phi = scipy.linalg.expm(h * (_CF4[1] * a1 + _CF4[0] * a2)) @ (scipy.linalg.expm(h * (_CF4[0] * a1 + _CF4[1] * a2)) @ phi)
        if (step + 1) % per_block == 0:
            maps[step // per_block] = phi
    return maps, at_samples


# multipliers (per block of the period) below this are left out: their exponents drown in round-off
SMALLEST_MULTIPLIER = 1e-11
# the period is cut into blocks over which no mode of the basis decays by more than e^-23, and the
# multipliers come from the block-cyclic matrix of their propagators (whose eigenvalues are the
# blocks-th roots of the monodromy's): heavily damped modes at low speed stay resolved
DECAY_PER_BLOCK = 23.0
MAX_BLOCKS = 8   # the block-cyclic eigenproblem grows as blocks × basis size


def floquet_modes(mass_h, damping_h, stiffness_h, speed: float, basis: StateBasis,
                  steps: int = STEPS_PER_PERIOD, samples: int = SAMPLES_PER_PERIOD,
                  resolve_hz: float = np.inf) -> PeriodicModes:
    """Floquet modes from the monodromy of the system reduced to x = V z (speed > 0).

    Every exponent is returned with its alias resolved near the mean system's eigenvalue that
    dominates its Floquet vector at t = 0 (see :func:`vibrating_modes` to keep one of each
    pair), except those that decay by more than 1/SMALLEST_MULTIPLIER over a block. The blocks
    (at most MAX_BLOCKS) are chosen for the modes up to ``resolve_hz``; at very low speed the most
    heavily damped of them may still be left out. Where only 2θ terms vary, the period is half a turn.
    """
    n = mass_h.shape[1]
    e, f = first_order_harmonics(mass_h, damping_h, stiffness_h)
    w_h = np.conj(basis.left.T)
    e_r = np.matmul(w_h, np.matmul(e, basis.right))
    f_r = np.matmul(w_h, np.matmul(f, basis.right))
    order = period_order(mass_h, damping_h, stiffness_h)
    period = 2.0 * np.pi / (order * speed)
    if np.any(e_r[1:]):
        def state_at(t):
            return np.linalg.solve(matrices_at(e_r, speed * t), matrices_at(f_r, speed * t))
    else:  # a constant mass (e.g. in the rotating frame): A(θ) is a Fourier series itself
        a_h = np.linalg.solve(e_r[0], f_r)

        def state_at(t):
            return matrices_at(a_h, speed * t)

    per_period = samples // order
    wanted = np.abs(basis.eigenvalues) <= 2.0 * np.pi * resolve_hz
    decay = float(np.max(-basis.eigenvalues.real[wanted], initial=0.0)) * period
    blocks = 1
    while blocks < min(per_period, MAX_BLOCKS) and decay / blocks > DECAY_PER_BLOCK:
        blocks *= 2
    maps, at_samples = monodromy(state_at, e_r.shape[1], period, steps, per_period, blocks)
    r = e_r.shape[1]
    cyclic = np.zeros((blocks * r, blocks * r), dtype=complex)
    for j in range(blocks):
        nxt = (j + 1) % blocks
        cyclic[nxt * r:(nxt + 1) * r, j * r:(j + 1) * r] = maps[j]
    mu, vectors = scipy.linalg.eig(cyclic)
    # the eigenvalues come in sets μ·e^{2πik/blocks}, one set per multiplier ρ = μ^blocks: one of each
    keep = (np.abs(mu) > SMALLEST_MULTIPLIER) & (np.abs(np.angle(mu)) <= np.pi / blocks * (1 - 1e-12))
    mu, vectors = mu[keep], vectors[:, keep]
    lam = blocks * np.log(mu.astype(complex)) / period
    per_block = per_period // blocks
    block_start = np.repeat(np.arange(blocks), per_block)
    times = period * np.arange(per_period) / per_period
    start_vectors = vectors.reshape(blocks, r, -1)[block_start]               # (sample, r, mode)
    states = np.matmul(at_samples, start_vectors).transpose(2, 0, 1)          # (mode, sample, r)
    since_start = times - times[block_start * per_block]
    periodic = (states @ basis.right[:n].T) * np.exp(-np.outer(lam, since_start))[:, :, None]
    periodic = np.tile(periodic, (1, order, 1))  # P repeats every 2π/order
    periodic /= np.linalg.norm(periodic[:, 0, :], axis=1)[:, None, None]
    dominant = basis.eigenvalues[np.argmax(np.abs(vectors[:r]), axis=0)]
    near = np.rint((dominant.imag - lam.imag) / speed).astype(int)
    return resolve_aliases(PeriodicModes(lam, periodic, speed), mass_h[0], near)


def growth_rate(modes: PeriodicModes) -> float:
    """The largest Re(λ)/|λ| (minus the smallest damping ratio): positive where some mode grows."""
    lam = modes.exponent
    return float((lam.real / np.abs(lam)).max()) if lam.size else -np.inf


def onset_speed(growth_at, low: float, high: float, tolerance: float = 1e-6) -> float:
    """The speed between low (stable, growth < 0) and high (unstable) where the growth crosses 0 (Brent)."""
    return float(scipy.optimize.brentq(growth_at, low, high, xtol=tolerance * high, rtol=1e-12))
