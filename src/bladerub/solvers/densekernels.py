"""Small dense and banded kernels that the compiled step loops inline, and the constant core's factors.

- :func:`dense_matvec`: the short dense products (the core's inverse blocks, the hub and contact
  solvers' blocks, the benchmark's ceiling kernel), four rows at a time;
- :func:`lu_factor_in_place` / :func:`lu_solve_in_place`: the small LU with partial pivoting (the hub
  block, Woodbury's weights, Newton's penetration step);
- :func:`coupled_blocks`, :func:`band_lu`, :func:`core_solve`: the constant core put in block-diagonal
  order, factorised as a band or inverted block by block (whichever applies faster), and solved.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg.lapack
import scipy.sparse
import scipy.sparse.csgraph

from ..jit import njit


# Reassociation lets the compiler vectorise the dot products; no flag that assumes finite values,
# so that a diverging run still shows its NaN.
FAST = {"reassoc", "contract", "nsz"}


@njit(cache=True, fastmath=FAST, inline="always")
def dense_matvec(matrix, x, y, rows: int, cols: int) -> None:
    """y[:rows] = matrix[:rows, :cols] @ x[:cols], four rows at a time (inlined where it is used: the products are short).

    Four rows share each load of x and keep four sums going at once: measured on products of 11 to 67
    rows, 1.24–1.5 times as fast as row by row.
    """
    i = 0
    while i + 4 <= rows:
        r0, r1, r2, r3 = matrix[i], matrix[i + 1], matrix[i + 2], matrix[i + 3]
        a0 = a1 = a2 = a3 = 0.0
        for j in range(cols):
            xj = x[j]
            a0 += r0[j] * xj
            a1 += r1[j] * xj
            a2 += r2[j] * xj
            a3 += r3[j] * xj
        y[i], y[i + 1], y[i + 2], y[i + 3] = a0, a1, a2, a3
        i += 4
    while i < rows:
        row = matrix[i]
        acc = 0.0
        for j in range(cols):
            acc += row[j] * x[j]
        y[i] = acc
        i += 1


# A dense product with the inverse (2n² flops) runs about four times as fast per flop as the band's
# substitutions (2n(k + u) flops, in n short loops each waiting for the last: measured on the rig's
# 67-DOF core, 0.47 against 0.9 µs): the inverse's diagonal blocks of sizes n_b are kept where
# Σ n_b² <= DENSE_BELOW_BAND n (k + u + 1).
DENSE_BELOW_BAND = 4


def coupled_blocks(matrix: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """An order of the rows and columns that makes ``matrix`` block diagonal, and where each block starts.

    The blocks are the connected sets of its nonzero pattern (a shaft's lateral, axial and torsional
    DOFs, each casing's X and Y), each in its original order, so that a banded block stays banded.
    """
    pattern = scipy.sparse.csr_matrix((matrix != 0.0) | (matrix != 0.0).T)
    count, labels = scipy.sparse.csgraph.connected_components(pattern, directed=False)
    first = np.full(count, matrix.shape[0])
    np.minimum.at(first, labels, np.arange(matrix.shape[0]))
    rank = np.argsort(np.argsort(first))          # blocks in the order of their first DOF
    order = np.lexsort((np.arange(matrix.shape[0]), rank[labels]))
    sizes = np.bincount(rank[labels], minlength=count)
    return order.astype(np.int64), np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)


def band_lu(matrix: np.ndarray, blocks: np.ndarray | None = None) -> tuple:
    """The LU factors of a banded matrix with partial pivoting: (lower, upper, inverse diagonal, pivots, inverse,
    blocks).

    lower[j, :k] holds column j's multipliers below the diagonal (rows j+1 …), upper[j, :u] column
    j's entries of U above it (rows j−u …, u the band of U, which pivoting may widen from the
    matrix's own; it is cut to what the factors fill), each row contiguous for :func:`core_solve`.
    ``blocks`` (starts, with the end; default one block) says where the matrix is block diagonal:
    ``inverse`` is then its inverse on those diagonal blocks, where that is the faster to apply
    (DENSE_BELOW_BAND), else empty. (Pivoting stays within a block: its columns are zero outside it.)
    """
    n = matrix.shape[0]
    blocks = np.array([0, n], dtype=np.int64) if blocks is None else np.asarray(blocks, dtype=np.int64)
    rows, cols = np.nonzero(matrix)
    kl = int(max((rows - cols).max(initial=0), 0))
    ku = int(max((cols - rows).max(initial=0), 0))
    ab = np.zeros((2 * kl + ku + 1, n))
    for d in range(-ku, kl + 1):         # row kl + ku + i − j holds A[i, j]
        j = np.arange(max(0, -d), min(n, n - d))
        ab[kl + ku + d, j] = matrix[j + d, j]
    lu, pivots, info = scipy.linalg.lapack.dgbtrf(ab, kl, ku)
    if info != 0:
        raise np.linalg.LinAlgError(f"the core matrix is singular (dgbtrf info = {info})")
    kv = kl + ku
    above = lu[:kv][::-1]                 # above[r, j] = U[j − 1 − r, j]
    filled = np.flatnonzero(np.any(above != 0.0, axis=1))
    u = int(filled[-1]) + 1 if filled.size else 0
    upper = np.ascontiguousarray(above[:u][::-1].T)   # upper[j, r] = U[j − u + r, j]
    lower = np.ascontiguousarray(lu[kv + 1:].T)
    sizes = np.diff(blocks)
    inverse = np.zeros((0, 0))
    if np.sum(sizes**2) <= DENSE_BELOW_BAND * n * (kl + u + 1):
        inverse = np.zeros((n, n))
        for lo, hi in zip(blocks[:-1], blocks[1:]):
            inverse[lo:hi, lo:hi] = np.linalg.inv(matrix[lo:hi, lo:hi])
    return lower, upper, 1.0 / lu[kv], pivots.astype(np.int64), inverse, blocks


@njit(cache=True, fastmath=FAST, inline="always")
def core_solve(band: tuple, r: np.ndarray, x: np.ndarray) -> None:
    """x = A⁻¹ r for the factors of :func:`band_lu`: the inverse's product block by block, or LAPACK's dgbtrs on one
    right-hand side."""
    lower, upper, inverse_diagonal, pivots, inverse, blocks = band
    n, kl = lower.shape
    if inverse.shape[0] > 0:
        for b in range(blocks.size - 1):
            lo, hi = blocks[b], blocks[b + 1]
            dense_matvec(inverse[lo:hi, lo:hi], r[lo:hi], x[lo:hi], hi - lo, hi - lo)
        return
    for i in range(n):
        x[i] = r[i]
    u = upper.shape[1]
    for j in range(n):
        p = pivots[j]
        if p != j:
            x[j], x[p] = x[p], x[j]
        m = min(kl, n - 1 - j)
        xj, column, below = x[j], lower[j, :m], x[j + 1:j + 1 + m]
        for k in range(m):
            below[k] -= column[k] * xj
    for j in range(n - 1, -1, -1):
        x[j] *= inverse_diagonal[j]
        m = min(u, j)
        xj, column, above = x[j], upper[j, u - m:], x[j - m:j]
        for k in range(m):
            above[k] -= column[k] * xj


@njit(cache=True, fastmath=FAST, inline="always")
def lu_factor_in_place(lu, pivot, n):
    """The LU factors of lu[:n, :n] with partial pivoting, in place (L's multipliers below the diagonal)."""
    for k in range(n):
        p = k
        for i in range(k + 1, n):
            if abs(lu[i, k]) > abs(lu[p, k]):
                p = i
        pivot[k] = p
        if p != k:
            for j in range(n):
                lu[k, j], lu[p, j] = lu[p, j], lu[k, j]
        for i in range(k + 1, n):
            lu[i, k] /= lu[k, k]
            for j in range(k + 1, n):
                lu[i, j] -= lu[i, k] * lu[k, j]


@njit(cache=True, fastmath=FAST, inline="always")
def lu_solve_in_place(lu, pivot, s, n):
    """s = A⁻¹ s on the first n entries, for the factors of :func:`lu_factor_in_place`."""
    for k in range(n):
        p = pivot[k]
        if p != k:
            s[k], s[p] = s[p], s[k]
    for i in range(n):
        for j in range(i):
            s[i] -= lu[i, j] * s[j]
    for i in range(n - 1, -1, -1):
        for j in range(i + 1, n):
            s[i] -= lu[i, j] * s[j]
        s[i] /= lu[i, i]
