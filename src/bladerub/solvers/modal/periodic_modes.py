"""Modes of a linear time-periodic system M(θ) q̈ + D(θ) q̇ + K(θ) q = 0, θ = Ωt, in one form for every solver.

Each X(θ) = Σ_h b_h(θ) X_h on the basis b = (1, cos θ, sin θ, cos 2θ, sin 2θ). A mode is a
Floquet solution q(t) = e^{λt} P(Ωt) with P 2π-periodic; λ is defined modulo iΩ, and the
representative chosen here is the one whose frequency is that of P's dominant harmonic
(mass-weighted), so that λ is what the coordinates holding most of the mode's energy see.
:class:`PeriodicModes` holds them; the rotating frame (``rotating_frame``) and the monodromy
(``floquet``) both return it, and the helpers here (harmonic content, aliases, growth, the onset
of instability) read it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.optimize
import scipy.sparse

from .eigen import OVERDAMPED_RATIO

# samples of P(θ) over a period that the solvers return (the rotating frame's and Floquet's modes alike)
SAMPLES_PER_PERIOD = 16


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


def basis_at(angle: float) -> np.ndarray:
    """(1, cos θ, sin θ, cos 2θ, sin 2θ): the harmonics' basis at an angle.

    The model's kinematics.harmonic_basis, which a solver may not import; hub_solve's compiled one
    would load numba into every modal analysis.
    """
    return np.array([1.0, np.cos(angle), np.sin(angle), np.cos(2.0 * angle), np.sin(2.0 * angle)])


def growth_rate(modes) -> float:
    """The largest Re(λ)/|λ| (minus the smallest damping ratio) of modes' ``exponent`` (PeriodicModes, or
    cyclic.CyclicModes): positive where some mode grows."""
    lam = modes.exponent
    return float((lam.real / np.abs(lam)).max()) if lam.size else -np.inf


def onset_speed(growth_at, low: float, high: float, tolerance: float = 1e-6) -> float:
    """The speed between low (stable, growth < 0) and high (unstable) where the growth crosses 0 (Brent)."""
    return float(scipy.optimize.brentq(growth_at, low, high, xtol=tolerance * high, rtol=1e-12))
