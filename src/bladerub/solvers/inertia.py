"""The inertia of a sparse Hermitian matrix: the number of its negative eigenvalues, by LDLᴴ (the tracked
solver's count, tracking.py).

By Sylvester's law of inertia a congruence A = L D Lᴴ (L unit lower triangular, D real diagonal) keeps the
number of negative eigenvalues, so that it is the number of negative pivots in D. The factorisation is
SuperLU's without pivoting (diagonal pivots, symmetric mode) in a fill-reducing order fixed by the pattern
alone: SuperLU's own minimum degree on A + Aᵀ, found once per pattern, the matrices then handed over in that
order with SuperLU told to keep it (it would otherwise order every matrix again: measured on the test rig,
0.42 against 0.56 ms a count on a loaded machine). SuperLU is called as splu calls it, but handing back its
factors as plain CSC arrays: splu builds L and U as sparse matrices (checked) when either is read, which in
a Campbell diagram took 0.125 ms of a 0.33 ms count on the rig, to read U's diagonal. Where SuperLU had to leave the diagonal (a pivot exactly
zero: ω an eigenfrequency, or a singular leading block in that order) there is no count. A compiled LDLᴴ
(numba) took 0.05 ms, but importing numba and loading the kernel cost the first diagram of a process
about 0.5 s, more than it saved on a diagram (10–20 ms on the rig's 50 speeds).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse
import scipy.sparse.linalg
# what splu calls (module docstring): the same factorisation, with the factors handed back as arrays. It is
# SciPy's private module, so a SciPy that moves or changes it gets the public splu instead (a slower count,
# the same factorisation and the same numbers)
try:
    from scipy.sparse.linalg._dsolve import _superlu
except ImportError:   # pragma: no cover - depends on the installed SciPy
    _superlu = None

# SuperLU without pivoting: a diagonal pivot is taken unless it is zero, the column order as given (splu's
# options for permc_spec="NATURAL", diag_pivot_thresh=0.0, SymmetricMode)
LDL_OPTIONS = {"DiagPivotThresh": 0.0, "ColPerm": "NATURAL", "PanelSize": None, "Relax": None, "SymmetricMode": True}


def _csc_arrays(arrays, shape=None):
    """SuperLU's factors as their (data, indices, indptr), over-allocated: entries up to indptr[-1]."""
    return arrays


class HermitianInertia:
    """Negative eigenvalue counts of Hermitian matrices on one symmetric sparsity pattern (CSR ``indices``,
    ``indptr``, n × n): given each matrix as its entries on that pattern (row i, column j: A_ij)."""

    def __init__(self, indices: np.ndarray, indptr: np.ndarray, n: int):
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
        self.rows, self.start = rows[self.select].astype(np.intc), start.astype(np.intc)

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
        diagonal = _private_u_diagonal(self) if _superlu is not None else None
        if diagonal is None:
            diagonal = _public_u_diagonal(self)
        if len(diagonal) != self.n:
            return -1
        return int(np.sum(diagonal.real < 0.0))


def _private_u_diagonal(matrix: HermitianInertia):
    """U's diagonal by SuperLU's own entry point, or None where it left the diagonal or the entry point is not
    the one this was written for (then the caller takes :func:`_public_u_diagonal`)."""
    global _superlu
    try:
        factor = _superlu.gstrf(matrix.n, len(matrix.data), matrix.data, matrix.rows, matrix.start,
                                csc_construct_func=_csc_arrays, ilu=False, options=LDL_OPTIONS)
        data, rows, start = factor.U
    except RuntimeError:   # exactly singular
        return np.zeros(0)
    except (TypeError, ValueError, AttributeError):   # another SciPy's private signature: use splu from now on
        _superlu = None
        return None
    if not np.array_equal(factor.perm_r, factor.perm_c):
        return np.zeros(0)
    data, rows = data[:start[-1]], rows[:start[-1]]
    return data[rows == np.repeat(np.arange(matrix.n), np.diff(start))]


def _public_u_diagonal(matrix: HermitianInertia):
    """U's diagonal by splu with the same options (its factors as checked sparse matrices), or an empty array
    where SuperLU left the diagonal."""
    a = scipy.sparse.csc_matrix((matrix.data, matrix.rows, matrix.start), shape=(matrix.n, matrix.n))
    try:
        factor = scipy.sparse.linalg.splu(a, permc_spec="NATURAL", diag_pivot_thresh=0.0,
                                          options={"SymmetricMode": True})
    except RuntimeError:   # exactly singular
        return np.zeros(0)
    if not np.array_equal(factor.perm_r, factor.perm_c):
        return np.zeros(0)
    return factor.U.diagonal()


def fill_reducing_order(indices: np.ndarray, indptr: np.ndarray, n: int) -> np.ndarray:
    """A symmetric fill-reducing order of the pattern (new index t is old index order[t]): SuperLU's minimum
    degree on A + Aᵀ, taken from the factors of a diagonally dominant matrix on the pattern (measured on the
    test rig: 885 entries in L, against 1765 by reverse Cuthill-McKee, whose band the blades widen to 61)."""
    pattern = scipy.sparse.csr_matrix((np.ones(len(indices)), indices, indptr), shape=(n, n))
    dominant = (pattern + scipy.sparse.diags(np.asarray(pattern.sum(axis=1)).ravel() + 1.0)).tocsc()
    factor = scipy.sparse.linalg.splu(dominant, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                                      options={"SymmetricMode": True})
    return np.argsort(factor.perm_c)
