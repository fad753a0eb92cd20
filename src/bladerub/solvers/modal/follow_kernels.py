"""Compiled steps of the tracked solver's speed (tracking.followed_eigenpairs), each a loop over small blocks that
NumPy and SciPy took as several calls with their temporaries: the stacked sparse product of M, D(Ω), K(Ω), the
static corrections' residuals and updates, the energy quotient's sums. The solves with the constant M and
stiffness stay the caller's (dense inverses or sparse factors: tracking.constant_solve).

Complex blocks come as their real views (modal.as_real: each column's real and imaginary parts side by side).
"""

from __future__ import annotations

import numpy as np

from ...jit import njit
from ..dense_kernels import FAST   # reassociation lets the compiler vectorise the sums over a row's columns


@njit(cache=True, fastmath=FAST)
def stacked_product(data, indices, indptr, x, out):
    """out = A x for the CSR (data, indices, indptr) and a real (n, k) x: every row of out written."""
    columns = x.shape[1]
    for i in range(len(indptr) - 1):
        row = out[i]
        for j in range(columns):
            row[j] = 0.0
        for p in range(indptr[i], indptr[i + 1]):
            a = data[p]
            source = x[indices[p]]
            for j in range(columns):
                row[j] += a * source[j]


@njit(cache=True, fastmath=FAST)
def combined_into(products, to_mass, to_damping, out):
    """out = a M x + b D x + K x column by column (a, b complex per column), from products (3, n, 2m): the real
    views of M x, D x, K x."""
    n, m = products.shape[1], len(to_mass)
    for i in range(n):
        mass, damping, stiffness, row = products[0, i], products[1, i], products[2, i], out[i]
        for j in range(m):
            a, b = to_mass[j], to_damping[j]
            re, im = 2 * j, 2 * j + 1
            row[re] = a.real * mass[re] - a.imag * mass[im] + b.real * damping[re] - b.imag * damping[im] + stiffness[re]
            row[im] = a.real * mass[im] + a.imag * mass[re] + b.real * damping[im] + b.imag * damping[re] + stiffness[im]


@njit(cache=True, fastmath=FAST)
def corrected_into(x, step, data, indices, indptr, products):
    """x ← x − step, then products (3n, 2m) = the stacked CSR (M, D, K at the speed) times the new x (real views)."""
    n, columns = x.shape
    for i in range(n):
        for j in range(columns):
            x[i, j] -= step[i, j]
    stacked_product(data, indices, indptr, x, products)


@njit(cache=True, fastmath=FAST)
def quotient_terms(x, products, lam):
    """The energy Rayleigh quotient μ of each column's (x, λx), with Re xᴴKx and its energy norm
    Re xᴴKx + |λ|² xᴴMx (tracking.energy_quotient), and g = K x + λ D x + μλ M x (real view), from the real views
    of x (n, 2m) and of M x, D x, K x (3, n, 2m)."""
    n, m = x.shape[0], len(lam)
    xmx = np.zeros(m)
    xdx = np.zeros(m, dtype=np.complex128)
    xkx = np.zeros(m, dtype=np.complex128)
    for i in range(n):
        row, mass, damping, stiffness = x[i], products[0, i], products[1, i], products[2, i]
        for j in range(m):
            re, im = 2 * j, 2 * j + 1
            xmx[j] += row[re] * mass[re] + row[im] * mass[im]
            xdx[j] += complex(row[re] * damping[re] + row[im] * damping[im], row[re] * damping[im] - row[im] * damping[re])
            xkx[j] += complex(row[re] * stiffness[re] + row[im] * stiffness[im],
                              row[re] * stiffness[im] - row[im] * stiffness[re])
    norm = np.empty(m)
    mu = np.empty(m, dtype=np.complex128)
    for j in range(m):
        norm[j] = xkx[j].real + abs(lam[j]) ** 2 * xmx[j]
        mu[j] = (lam[j] * xkx[j].real - np.conj(lam[j]) * (xkx[j] + lam[j] * xdx[j])) / norm[j]
    g = np.empty_like(x)
    combined_into(products, mu * lam, lam, g)
    return mu, xkx.real.copy(), norm, g


@njit(cache=True, fastmath=FAST)
def residual_norms(g, inverse_mass_g, lam, mu, xkx, norm):
    """The relative energy-norm residual of each column: sqrt(|(|λ − μ|² Re xᴴKx + Re gᴴM⁻¹g)| / norm)."""
    m = len(lam)
    squared = np.zeros(m)
    for i in range(g.shape[0]):
        a, b = g[i], inverse_mass_g[i]
        for j in range(m):
            squared[j] += a[2 * j] * b[2 * j] + a[2 * j + 1] * b[2 * j + 1]
    rho = np.empty(m)
    for j in range(m):
        rho[j] = np.sqrt(abs(abs(lam[j] - mu[j]) ** 2 * xkx[j] + squared[j]) / norm[j])
    return rho
