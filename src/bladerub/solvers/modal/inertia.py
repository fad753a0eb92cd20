"""The inertia of a sparse Hermitian matrix: the number of its negative eigenvalues, by LDLᴴ (the tracked
solver's count, tracking.py).

By Sylvester's law of inertia a congruence A = L D Lᴴ (L unit lower triangular, D real diagonal) keeps the
number of negative eigenvalues, so that it is the number of negative pivots in D. The factorisation is
without pivoting (diagonal pivots) in a fill-reducing order fixed by the pattern alone (SuperLU's own minimum
degree on A + Aᵀ, found once per pattern), compiled (ldl_kernels.py: up-looking along the elimination tree,
which is made once with the order). Where a pivot comes out exactly zero (ω an eigenfrequency, or a singular
leading block in that order) there is no count. Until the twelfth round this was SuperLU's LU with diagonal
pivots in symmetric mode, the same factorisation and the same counts (checked at every speed of the rig's and
the 48-element rotor's diagrams): 0.30–0.43 ms a count inside the rig's diagram, 0.11 compiled (0.11 and
0.04 ms called in a loop). What it costs instead: importing numba and loading the kernels, about 0.33 s of
CPU in a process's first tracked diagram (docs/performance.md); no other modal path imports numba.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse
import scipy.sparse.linalg


class HermitianInertia:
    """Negative eigenvalue counts of Hermitian matrices on one symmetric sparsity pattern (CSR ``indices``,
    ``indptr``, n × n): given each matrix as its entries on that pattern (row i, column j: A_ij)."""

    def __init__(self, indices: np.ndarray, indptr: np.ndarray, n: int):
        from .ldl_kernels import elimination_tree, negative_pivots   # numba: the tracked solver's alone (docstring)

        order = fill_reducing_order(indices, indptr, n)
        position = np.empty(n, dtype=np.int64)
        position[order] = np.arange(n)
        rows = position[np.repeat(np.arange(n), np.diff(indptr))]
        cols = position[indices]
        # the reordered matrix by columns
        self.select = np.lexsort((rows, cols))
        start = np.searchsorted(cols[self.select], np.arange(n + 1))
        # its CSC arrays, the entries overwritten by each count
        self.n = n
        self.data = np.zeros(len(indices), dtype=complex)
        self.rows, self.start = rows[self.select], start
        # the elimination tree and L's columns, once; the factor's entries and the workspace, rewritten by each count
        self.parent, counts, self._flag = (np.empty(n, dtype=np.int64) for _ in range(3))
        elimination_tree(n, self.start, self.rows, self.parent, counts, self._flag)
        self.column_start = np.concatenate([[0], np.cumsum(counts)])
        self._l_rows = np.empty(self.column_start[-1], dtype=np.int64)
        self._l_values = np.empty(self.column_start[-1], dtype=complex)
        self._filled, self._pattern = np.empty(n, dtype=np.int64), np.empty(n, dtype=np.int64)
        self._y, self._pivots = np.zeros(n, dtype=complex), np.empty(n)
        self._negative_pivots = negative_pivots

    def negative_count(self, entries: np.ndarray) -> int:
        """The number of negative eigenvalues of the Hermitian matrix with these entries on the pattern, or -1
        where a pivot came out exactly zero (the count would not be the inertia)."""
        self.data[:] = self.ordered(entries)
        return self.negative_count_as_written()

    def ordered(self, entries: np.ndarray) -> np.ndarray:
        """Entries on the pattern (the last axis) in the factorisation's order: as ``data`` holds them."""
        return entries[..., self.select]

    def negative_count_as_written(self) -> int:
        """negative_count of the matrix whose entries the caller wrote into ``data`` (in the order of ``ordered``)."""
        return int(self._negative_pivots(self.n, self.start, self.rows, self.data, self.parent, self.column_start,
                                   self._l_rows, self._l_values, self._filled, self._y, self._pattern, self._flag,
                                   self._pivots))


def fill_reducing_order(indices: np.ndarray, indptr: np.ndarray, n: int) -> np.ndarray:
    """A symmetric fill-reducing order of the pattern (new index t is old index order[t]): SuperLU's minimum
    degree on A + Aᵀ, taken from the factors of a diagonally dominant matrix on the pattern (measured on the
    test rig: 885 entries in L, against 1765 by reverse Cuthill-McKee, whose band the blades widen to 61)."""
    pattern = scipy.sparse.csr_matrix((np.ones(len(indices)), indices, indptr), shape=(n, n))
    dominant = (pattern + scipy.sparse.diags(np.asarray(pattern.sum(axis=1)).ravel() + 1.0)).tocsc()
    factor = scipy.sparse.linalg.splu(dominant, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                                      options={"SymmetricMode": True})
    return np.argsort(factor.perm_c)
