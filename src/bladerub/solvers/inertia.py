"""The inertia of a sparse Hermitian matrix: the number of its negative eigenvalues, by LDLᴴ (the tracked
solver's count, tracking.py).

By Sylvester's law of inertia a congruence A = L D Lᴴ (L unit lower triangular, D real diagonal) keeps the
number of negative eigenvalues, so that it is the number of negative pivots in D. The factorisation is
taken without pivoting, in a fill-reducing order fixed by the pattern alone (minimum degree, made once
per pattern), as SuperLU does with diagonal pivots in a symmetric ordering; a pivot that comes out
exactly zero (a singular leading block in that order: ω an eigenfrequency, or one of those blocks) gives
no count. The elimination tree and the column counts of L are made once per pattern, the numeric part
(an up-looking sparse LDLᴴ, row k of L from a sparse triangular solve along the tree) is compiled: on the
test rig's 137 DOFs (885 entries in L) it takes some 20 µs, where SuperLU's call took 0.3 ms.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse
import scipy.sparse.linalg

from ..jit import njit


class HermitianInertia:
    """Negative eigenvalue counts of Hermitian matrices on one symmetric sparsity pattern (CSR ``indices``,
    ``indptr``, n × n): given each matrix as its entries on that pattern (row i, column j: A_ij)."""

    def __init__(self, indices: np.ndarray, indptr: np.ndarray, n: int):
        order = fill_reducing_order(indices, indptr, n)
        position = np.empty(n, dtype=np.int64)
        position[order] = np.arange(n)
        rows = position[np.repeat(np.arange(n), np.diff(indptr))]
        cols = position[indices]
        # the upper triangle of the reordered matrix by columns (entries i ≤ k of column k)
        upper = np.flatnonzero(rows <= cols)
        upper = upper[np.lexsort((rows[upper], cols[upper]))]
        self.n = n
        self.select = upper
        self.rows = rows[upper].astype(np.int64)
        self.start = np.searchsorted(cols[upper], np.arange(n + 1)).astype(np.int64)
        self.parent, counts = _elimination_tree(n, self.start, self.rows)
        self.column_start = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)

    def negative_count(self, entries: np.ndarray) -> int:
        """The number of negative eigenvalues of the Hermitian matrix with these entries on the pattern, or -1
        where a pivot came out exactly zero (its count would not be the inertia)."""
        values = np.ascontiguousarray(entries[self.select], dtype=np.complex128)
        return _negative_pivots(self.n, self.start, self.rows, values, self.parent, self.column_start)


def fill_reducing_order(indices: np.ndarray, indptr: np.ndarray, n: int) -> np.ndarray:
    """A symmetric fill-reducing order of the pattern (new index t is old index order[t]): SuperLU's minimum
    degree on A + Aᵀ, taken from the factors of a diagonally dominant matrix on the pattern (measured on the
    test rig: 885 entries in L, against 1765 by reverse Cuthill-McKee, whose band the blades widen to 61)."""
    pattern = scipy.sparse.csr_matrix((np.ones(len(indices)), indices, indptr), shape=(n, n))
    dominant = (pattern + scipy.sparse.diags(np.asarray(pattern.sum(axis=1)).ravel() + 1.0)).tocsc()
    factor = scipy.sparse.linalg.splu(dominant, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                                      options={"SymmetricMode": True})
    return np.argsort(factor.perm_c)


@njit(cache=True)
def _elimination_tree(n, start, rows):
    """The elimination tree of the upper-triangular pattern (column k: rows ≤ k) and each column's count
    below the diagonal in L."""
    parent = np.full(n, -1, dtype=np.int64)
    flag = np.empty(n, dtype=np.int64)
    counts = np.zeros(n, dtype=np.int64)
    for k in range(n):
        flag[k] = k
        for p in range(start[k], start[k + 1]):
            i = rows[p]
            while flag[i] != k:   # up the tree from i to the root of what row k of L reaches
                if parent[i] == -1:
                    parent[i] = k
                counts[i] += 1
                flag[i] = k
                i = parent[i]
    return parent, counts


@njit(cache=True)
def _negative_pivots(n, start, rows, values, parent, column_start):
    """A = L D Lᴴ row by row: row k of L solves L[:k, :k] y = A[:k, k] (y_i = D_i conj(L_ki)) along the
    elimination tree, D_k = A_kk - Σ |y_i|²/D_i. Returns the number of D_k < 0, or -1 at a zero pivot."""
    y = np.zeros(n, dtype=np.complex128)
    d = np.empty(n)
    stack = np.empty(n, dtype=np.int64)
    flag = np.empty(n, dtype=np.int64)
    filled = np.zeros(n, dtype=np.int64)
    l_rows = np.empty(column_start[n], dtype=np.int64)
    l_values = np.empty(column_start[n], dtype=np.complex128)
    negative = 0
    for k in range(n):
        top = n
        flag[k] = k
        for p in range(start[k], start[k + 1]):
            i = rows[p]
            y[i] += values[p]
            length = 0
            while flag[i] != k:   # the path up the tree, pushed in topological order
                stack[length] = i
                length += 1
                flag[i] = k
                i = parent[i]
            while length > 0:
                top -= 1
                length -= 1
                stack[top] = stack[length]
        pivot = y[k].real
        y[k] = 0.0
        for t in range(top, n):
            i = stack[t]
            yi = y[i]
            y[i] = 0.0
            for p in range(column_start[i], column_start[i] + filled[i]):
                y[l_rows[p]] -= l_values[p] * yi
            l_ki = np.conj(yi) / d[i]
            pivot -= (l_ki * yi).real
            p = column_start[i] + filled[i]
            l_rows[p] = k
            l_values[p] = l_ki
            filled[i] += 1
        if pivot == 0.0:
            return -1
        d[k] = pivot
        if pivot < 0.0:
            negative += 1
    return negative
