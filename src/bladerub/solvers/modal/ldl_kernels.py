"""A compiled sparse LDLᴴ of Hermitian matrices without pivoting, for their inertia (inertia.HermitianInertia).

Up-looking, along the elimination tree (the method of T. A. Davis's LDL, ACM TOMS 31, 2005, written afresh
here for complex Hermitian entries): row k of L solves L[:k, :k] y = A[:k, k] over the rows that the tree
reaches from A's column k, l_ki = conj(y_i) / d_i, and d_k = A_kk − Σ |y_i|² / d_i. The symbolic part (the
tree and each column's count) is made once per pattern, the numeric one at every count, into workspace the
caller holds.
"""

from __future__ import annotations

import numpy as np

from ...jit import njit


@njit(cache=True)
def elimination_tree(n, start, rows, parent, counts, flag):
    """The elimination tree (``parent``, -1 at a root) and the entries of each column of L below its diagonal
    (``counts``) of the n × n matrix whose upper triangle is the CSC pattern (start, rows); ``flag``: workspace
    of n."""
    for k in range(n):
        parent[k] = -1
        flag[k] = k
        counts[k] = 0
        for p in range(start[k], start[k + 1]):
            i = rows[p]
            while i < k and flag[i] != k:   # up the tree from A's row i, to where row k has been
                if parent[i] == -1:
                    parent[i] = k
                counts[i] += 1
                flag[i] = k
                i = parent[i]


@njit(cache=True)
def negative_pivots(n, start, rows, data, parent, column_start, l_rows, l_values, filled, y, pattern, flag, d):
    """The number of negative pivots d_k of the LDLᴴ of the Hermitian matrix whose upper triangle is the CSC
    (start, rows, data) (column_start: where each column of L starts, from elimination_tree's counts; the rest:
    workspace), or -1 where a pivot is exactly zero."""
    negative = 0
    for k in range(n):
        y[k] = 0.0
        top = n
        flag[k] = k
        filled[k] = 0
        for p in range(start[k], start[k + 1]):
            i = rows[p]
            if i > k:
                continue
            y[i] += data[p]
            length = 0
            while flag[i] != k:   # the rows of L's row k: A's column k's rows and their tree ancestors
                pattern[length] = i
                length += 1
                flag[i] = k
                i = parent[i]
            while length > 0:
                top -= 1
                length -= 1
                pattern[top] = pattern[length]
        pivot = y[k].real
        y[k] = 0.0
        for t in range(top, n):
            i = pattern[t]
            yi = y[i]
            y[i] = 0.0
            end = column_start[i] + filled[i]
            for p in range(column_start[i], end):
                y[l_rows[p]] -= l_values[p] * yi
            l_ki = np.conj(yi) / d[i]
            pivot -= (l_ki * yi).real
            l_rows[end] = k
            l_values[end] = l_ki
            filled[i] += 1
        if pivot == 0.0:
            return -1
        d[k] = pivot
        if pivot < 0.0:
            negative += 1
    return negative
