"""Periodic steady state of a linear system whose matrices are Fourier series in θ = Ωt.

M(θ) q̈ + D(θ) q̇ + K(θ) q = f(θ), each X(θ) = Σ_h b_h(θ) X_h on the basis
(1, cos θ, sin θ, cos 2θ, sin 2θ). The response is sought as q = Σ_{|k|≤K} Q_k e^{ikΩt} and the
harmonics are balanced exactly (harmonic balance on a linear, time-periodic system): a
frequency-domain solution independent of any time stepping.
"""

from __future__ import annotations

import numpy as np


def _exponential_coefficients(x: np.ndarray) -> dict[int, np.ndarray]:
    """X̂_m with X(θ) = Σ_m X̂_m e^{imθ}, m = -2..2, from the (1, cos, sin, cos 2, sin 2) coefficients."""
    return {0: x[0].astype(complex), 1: (x[1] - 1j * x[2]) / 2, -1: (x[1] + 1j * x[2]) / 2,
            2: (x[3] - 1j * x[4]) / 2, -2: (x[3] + 1j * x[4]) / 2}


def periodic_response(mass_h, damping_h, stiffness_h, force_h, speed: float, n_harmonics: int = 4):
    """Q_k for k = 0..n_harmonics (the real response is Q_0 + Σ_k 2 Re(Q_k e^{ikΩt}))."""
    n = mass_h.shape[1]
    mh, dh, kh = (_exponential_coefficients(a) for a in (mass_h, damping_h, stiffness_h))
    fh = _exponential_coefficients(force_h)
    ks = range(-n_harmonics, n_harmonics + 1)
    size = len(ks) * n
    a = np.zeros((size, size), dtype=complex)
    rhs = np.zeros(size, dtype=complex)
    for r, k in enumerate(ks):
        rows = slice(r * n, (r + 1) * n)
        if abs(k) <= 2:
            rhs[rows] = fh[k]
        for c, j in enumerate(ks):
            m = k - j
            if abs(m) > 2:
                continue
            w = j * speed
            a[rows, c * n:(c + 1) * n] = -w**2 * mh[m] + 1j * w * dh[m] + kh[m]
    q = np.linalg.solve(a, rhs).reshape(len(ks), n)
    return q[n_harmonics:]
