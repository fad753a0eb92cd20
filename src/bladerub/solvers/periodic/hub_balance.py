"""The harmonic balance's linear part condensed through HubHill's structure.

The harmonic balance (:mod:`.harmonic_balance`) needs, at each parameter value, the receptance
R = C A⁻¹ Cᵀ and Z_lin = C A⁻¹ F of its linear operator A on the contact coordinates z = C q, and the
response A⁻¹ (F + Cᵀ Φ) once Φ is known. A is Hill's operator of the same truncation in the real
basis (0, c1, s1, ..., cH, sH): with T the map from a real coefficient vector to its exponential
coefficients x̂_k, k = −H..H (x̂_0 = x_0, x̂_{±k} = (x_ck ∓ i x_sk)/2), the real and the exponential
balance are the same equations, A = T⁻¹ Z T, DOF by DOF.

:class:`~.forced_response.HubHill` eliminates the DOFs O outside the hubs H (the disks' nodes and a
cover of the θ-varying entries) harmonic by harmonic, in A_OO(j)'s small blocks (each blade, the
shaft's pieces), and leaves the Schur complement S on (2H+1) n_H unknowns (12 DOFs on the two-stage
compressor). The contact coordinates touch H (a disk's X, Y, twist) and O (the casings, the rubbing
blades' modal DOFs), so Cᵀ rides along as extra loads E of the same block solves, and

    R = C_O A_OO⁻¹ C_Oᵀ + (C_H − C_O A_OO⁻¹ A_OH) S⁻¹ (C_Hᵀ − A_HO A_OO⁻¹ C_Oᵀ),
    Z_lin = C_O A_OO⁻¹ F_O + (C_H − C_O A_OO⁻¹ A_OH) S⁻¹ g,     g = F_H − A_HO A_OO⁻¹ F_O,

the first term block-diagonal in the harmonic, the factors banded (two harmonics apart at most), all
turned to the real basis before the products (T⁻¹ X T is real), and S factorised once. The response
takes q_H = S⁻¹ (g + (C_Hᵀ − A_HO A_OO⁻¹ C_Oᵀ) Φ) and q_O from HubHill's back-substitution with the
extra loads' weights Φ. Nothing of size n (2H+1) is formed or factorised.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

from .forced_response import HubHill
from .harmonic_balance import Condensed


def exponential_to_real(x: np.ndarray, axis: int = 0) -> np.ndarray:
    """T⁻¹ along ``axis``: exponential coefficients k = −H..H ↦ real (0, c1, s1, ..., cH, sH) (complex kept)."""
    x = np.moveaxis(x, axis, 0)
    h = (x.shape[0] - 1) // 2
    up, down = x[h + 1:], x[h - 1::-1] if h else x[:0]      # k = 1..H and −1..−H
    out = np.empty_like(x, dtype=complex)
    out[0], out[1::2], out[2::2] = x[h], up + down, 1j * (up - down)
    return np.moveaxis(out, 0, axis)


def times_exponential_map(x: np.ndarray, axis: int = 0) -> np.ndarray:
    """x T, T's rows along ``axis``: x's index there k = −H..H, the result's the real coefficient."""
    x = np.moveaxis(x, axis, 0)
    h = (x.shape[0] - 1) // 2
    up, down = x[h + 1:], x[h - 1::-1] if h else x[:0]
    out = np.empty_like(x, dtype=complex)
    out[0], out[1::2], out[2::2] = x[h], (up + down) / 2, 0.5j * (down - up)
    return np.moveaxis(out, 0, axis)


def real_to_exponential(x: np.ndarray, axis: int = 0) -> np.ndarray:
    """T along ``axis``: real (0, c1, s1, ...) ↦ exponential coefficients k = −H..H."""
    x = np.moveaxis(np.asarray(x), axis, 0)
    h = (x.shape[0] - 1) // 2
    out = np.empty(x.shape, dtype=complex)
    out[h] = x[0]
    half = (x[1::2] - 1j * x[2::2]) / 2
    out[h + 1:] = half
    out[:h] = (x[1::2] + 1j * x[2::2])[::-1] / 2
    return np.moveaxis(out, 0, axis)


def operator_to_real(x: np.ndarray) -> np.ndarray:
    """T⁻¹ X T of X (2H+1, a, 2H+1, b) on exponential harmonics (rows and columns), real (round-off dropped)."""
    return exponential_to_real(times_exponential_map(x, axis=2)).real


def conjugate_operator_to_real(x: np.ndarray) -> np.ndarray:
    """:func:`operator_to_real` of X with X_{−k,−l} = conj X_{k,l} (a real operator's, as HubHill's products are):
    from its rows k ≥ 0 alone, whose (X T)_{−k} = conj (X T)_k give the cosine rows 2 Re and the sine rows −2 Im."""
    h = (x.shape[0] - 1) // 2
    y = times_exponential_map(x[h:], axis=2)
    out = np.empty((x.shape[0],) + y.shape[1:])
    out[0], out[1::2], out[2::2] = y[0].real, 2 * y[1:].real, -2 * y[1:].imag
    return out


def _add_block_diagonal_in_real(out: np.ndarray, blocks: np.ndarray) -> None:
    """out += T⁻¹ X T of X block-diagonal in the harmonic, blocks X_k (2H+1, a, b), k = −H..H, X_{−k} = conj X_k,
    out (2H+1, a, 2H+1, b): each harmonic's cosine and sine coupled by [[Re X_k, Im X_k], [−Im X_k, Re X_k]].
    Added in place, on its few blocks, rather than formed whole: at H = 40 on case 4 the whole array is 50 MB of
    zeros, whose first touch cost up to 0.18 s a condensation on this machine (transparent huge pages compacted)."""
    n_coef = blocks.shape[0]
    h = (n_coef - 1) // 2
    out[0, :, 0, :] += blocks[h].real
    cos, sin, up = np.arange(1, n_coef, 2), np.arange(2, n_coef, 2), blocks[h + 1:]
    out[cos, :, cos, :] += up.real
    out[sin, :, sin, :] += up.real
    out[cos, :, sin, :] += up.imag
    out[sin, :, cos, :] -= up.imag


def _banded_product(left: np.ndarray, x: np.ndarray) -> np.ndarray:
    """left @ x, left (2H+1, a, 2H+1, b) real in the real basis of an operator that couples harmonics
    two apart at most (the coefficients of harmonic k meet those of l only where |k − l| ≤ 2 or k + l ≤ 2),
    x ((2H+1) b, columns): harmonic by harmonic on the band, a few dense products instead of a whole one."""
    n_coef, a, _, b = left.shape
    out = np.empty((n_coef * a, x.shape[1]))
    for k in range((n_coef - 1) // 2 + 1):
        rows = slice(0, a) if k == 0 else slice((2 * k - 1) * a, (2 * k + 1) * a)
        coefs = slice(0 if k <= 2 else 2 * k - 5, min(2 * k + 5, n_coef))
        block = left[rows.start // a:rows.stop // a, :, coefs, :].reshape(rows.stop - rows.start, -1)
        out[rows] = block @ x[coefs.start * b:coefs.stop * b]
    return out


def condense_on_hubs(hill: HubHill, mass, damping, stiffness, force, coupling: np.ndarray, speed: float,
                     n_harmonics: int) -> Condensed:
    """:func:`~.harmonic_balance.condense` of the harmonic balance's operator at Ω = ``speed``, through
    ``hill`` (whose pattern the harmonics are given on, (5, entries) each, the force (5, n))."""
    reduced = hill.reduce(mass, damping, stiffness, force, speed, n_harmonics, extra=coupling.T)
    hub, n_coef = reduced.hub, 2 * n_harmonics + 1
    n_h, nz = hub.size, coupling.shape[0]
    on_force, on_hub, on_extra = reduced.project(coupling)
    # C A⁻¹ Cᵀ = C_O A_OO⁻¹ C_Oᵀ + (C_H − C_O A_OO⁻¹ A_OH) S⁻¹ (C_Hᵀ − A_HO A_OO⁻¹ C_Oᵀ), all per harmonic pair
    # and turned to the real basis: rows (coefficient, coordinate), columns (coefficient, hub DOF) and so on
    diagonal = np.arange(n_coef)
    left = -on_hub.reshape(n_coef, nz, n_coef, n_h)
    left[diagonal, :, diagonal, :] += coupling[:, hub]
    right = -reduced.extra_to_hub.reshape(n_coef, n_h, n_coef, nz)
    right[diagonal, :, diagonal, :] += coupling[:, hub].T
    left = conjugate_operator_to_real(left)
    right = conjugate_operator_to_real(right).reshape(n_coef * n_h, -1)
    reduced_forcing = exponential_to_real(reduced.rhs.reshape(n_coef, n_h)).real.ravel()
    z_linear = exponential_to_real(on_force).real.ravel()
    if n_h:
        schur = conjugate_operator_to_real(reduced.schur.reshape(n_coef, n_h, n_coef, n_h))
        lu = scipy.linalg.lu_factor(schur.reshape(n_coef * n_h, -1),
                                    check_finite=False)
        receptance = _banded_product(left, scipy.linalg.lu_solve(lu, right, check_finite=False))
        z_linear += _banded_product(left, scipy.linalg.lu_solve(lu, reduced_forcing[:, None], check_finite=False))[:, 0]
    else:
        receptance = np.zeros((n_coef * nz, n_coef * nz))
    _add_block_diagonal_in_real(receptance.reshape(n_coef, nz, n_coef, nz), on_extra)

    def response(phi: np.ndarray) -> np.ndarray:
        q_hub = (scipy.linalg.lu_solve(lu, reduced_forcing + right @ phi.ravel(), check_finite=False) if n_h
                 else np.zeros(0))
        q = reduced.response(real_to_exponential(q_hub.reshape(n_coef, n_h)), real_to_exponential(phi))
        out = np.empty((n_coef, q.shape[1]))
        out[0], out[1::2], out[2::2] = q[0].real, 2 * q[1:].real, -2 * q[1:].imag
        return out

    return Condensed(receptance, z_linear, response, coupling)
