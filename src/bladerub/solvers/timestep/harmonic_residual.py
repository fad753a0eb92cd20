"""The right-hand side f − D v − K q of the compiled Newmark step, for harmonic series in the disk angle.

D, K and f are sums of terms c_p · (Fourier series in θ), c = (1, Ω, Ω², Ω̇); the product runs
over their nonzero structure as dense segments (see :class:`SparseHarmonicResidual`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...jit import NO_REFCOUNT, njit
from ..dense_kernels import FAST


def _runs(indices: np.ndarray, max_gap: int) -> list[tuple[int, int]]:
    """(first, last) of the runs of sorted indices, gaps of up to max_gap filled in."""
    if indices.size == 0:
        return []
    breaks = np.flatnonzero(np.diff(indices) > max_gap + 1)
    return list(zip(np.r_[indices[0], indices[breaks + 1]], np.r_[indices[breaks], indices[-1]]))


@dataclass(frozen=True)
class SparseHarmonicResidual:
    """f − D v − K q with D, K, f sums of terms c_p · (Fourier series in θ), as dense row and column segments.

    Each term p carries an index into the coefficient vector c = (1, Ω, Ω², Ω̇) that the step
    loop supplies. A column segment is a run of at least ``MIN_COLUMN_RUN`` rows of one column
    (gaps of up to ``MAX_COLUMN_GAP`` zeros filled in): the blades' rows of their hub's columns,
    applied as one long update each instead of as many short row products. What is left goes
    into row segments, runs of one row's columns (gaps of up to ``MAX_GAP`` filled in), their D
    and K values interleaved, to be applied to (v, q) interleaved likewise: one product twice as
    long as two. Both kinds run over contiguous memory, which the compiler vectorises; D and K
    share the pattern. The force series are kept as their nonzero entries.
    """

    term: np.ndarray      # int64 (n_segments,): index into the coefficient vector
    harmonic: np.ndarray  # int64 (n_segments,)
    row: np.ndarray       # int64
    col: np.ndarray       # int64: first column
    length: np.ndarray    # int64
    offset: np.ndarray    # int64: where the segment's values start (in pairs)
    values: np.ndarray    # float64 (2 Σ length,): D and K of each column, pair by pair
    column: tuple         # the column segments: (term, harmonic, column, first row, length, offset, D, K)
    force: tuple          # the force entries: (term, harmonic, index, value)
    interleaved: np.ndarray  # (2 n_z,): scratch for (v, q) interleaved
    order: np.ndarray     # int64 (n_z,): the DOFs whose rows and columns it holds, in its own order
    strip: tuple          # the runs of row segments shifted by one column a row: see _strips

    MIN_STRIP = 8

    MAX_GAP = 32
    MIN_COLUMN_RUN = 24
    MAX_COLUMN_GAP = 12

    @classmethod
    def from_terms(cls, terms, order: np.ndarray | None = None):
        """terms: (coefficient index, D (5, n, n) or None, K or None, f (5, n) or None) each.

        ``order`` (default all n DOFs in their order): the DOFs whose rows the product gives, out[i] being row
        order[i], and whose columns it reads; the rows outside it must be zero and its rows must read no
        column outside it (ValueError otherwise). The step loop's core rows are taken in the hub-leaf
        solver's core order, which is block by block: the shaft's lateral, axial and torsional DOFs
        each contiguous, so that a row's segment holds its own block's columns only (the 40-element
        shaft's 3,795 values in global order, 2,201 in the core's), and the solver reads them in place.
        """
        n = next(x.shape[-1] for _, *arrays in terms for x in arrays if x is not None)
        order = np.arange(n, dtype=np.int64) if order is None else np.asarray(order, dtype=np.int64)
        if order.size != n:
            outside = np.ones(n, dtype=bool)
            outside[order] = False
            for _, *arrays in terms:
                for x in arrays:
                    if x is not None and (np.any(x[:, outside] != 0.0)
                                          or (x.ndim == 3 and np.any(x[:, :, outside] != 0.0))):
                        raise ValueError("terms reach rows or columns outside the residual's order")
        terms = [(p, *(None if x is None else (x[:, order][:, :, order] if x.ndim == 3 else x[:, order])
                       for x in arrays)) for p, *arrays in terms]
        n = order.size
        segments, values = [], []
        columns, column_damping, column_stiffness = [], [], []
        forces = []
        offset = column_offset = 0
        for p, d_h, k_h, f_h in terms:
            d_h = np.zeros((5, n, n)) if d_h is None else d_h
            k_h = np.zeros((5, n, n)) if k_h is None else k_h
            for h in range(5):
                if f_h is not None:
                    forces += [(p, h, i, f_h[h, i]) for i in np.flatnonzero(f_h[h])]
                left = (d_h[h] != 0.0) | (k_h[h] != 0.0)
                for j in range(n):
                    for first, last in _runs(np.flatnonzero(left[:, j]), cls.MAX_COLUMN_GAP):
                        if last - first + 1 < cls.MIN_COLUMN_RUN:
                            continue
                        columns.append((p, h, j, first, last - first + 1, column_offset))
                        column_damping.append(d_h[h, first:last + 1, j])
                        column_stiffness.append(k_h[h, first:last + 1, j])
                        column_offset += last - first + 1
                        left[first:last + 1, j] = False
                for i in range(n):
                    for first, last in _runs(np.flatnonzero(left[i]), cls.MAX_GAP):
                        length = last - first + 1
                        keep = left[i, first:last + 1]
                        segments.append((p, h, i, first, length, offset))
                        pairs = np.zeros((length, 2))
                        pairs[:, 0] = np.where(keep, d_h[h, i, first:last + 1], 0.0)
                        pairs[:, 1] = np.where(keep, k_h[h, i, first:last + 1], 0.0)
                        values.append(pairs.ravel())
                        offset += length
        segments, values, strip = cls._strips(segments, values)
        seg = np.array(segments, dtype=np.int64).reshape(-1, 6)
        seg[:, 5] = np.concatenate([[0], np.cumsum(seg[:-1, 4])]) if len(segments) else 0
        col = np.array(columns, dtype=np.int64).reshape(-1, 6)
        entries = np.array([f[:3] for f in forces], dtype=np.int64).reshape(-1, 3)
        return cls(*(np.ascontiguousarray(seg[:, k]) for k in range(6)),
                   np.concatenate(values) if values else np.zeros(0),
                   (*(np.ascontiguousarray(col[:, k]) for k in range(6)),
                    np.concatenate(column_damping) if column_damping else np.zeros(0),
                    np.concatenate(column_stiffness) if column_stiffness else np.zeros(0)),
                   (*(np.ascontiguousarray(entries[:, k]) for k in range(3)), np.array([f[3] for f in forces], float)),
                   np.zeros(2 * n), order, strip)

    @classmethod
    def _strips(cls, segments: list, values: list) -> tuple[list, list, tuple]:
        """The row segments less the runs of at least MIN_STRIP rows that read the same columns shifted by one
        row by row (the same term, harmonic and length; a band's rows, as the shaft's axial and torsional
        ones of three values), and those runs as strips (term, harmonic, first row, first column, rows,
        length, offset, values: each strip's values column of the run by column, 2 · length × rows)."""
        kept, kept_values, strips, strip_values = [], [], [], []
        offset, k = 0, 0
        while k < len(segments):
            p, h, i, c, length, _ = segments[k]
            m = 1
            while (k + m < len(segments) and segments[k + m][:2] == (p, h) and segments[k + m][4] == length
                   and segments[k + m][2] == i + m and segments[k + m][3] == c + m):
                m += 1
            if m >= cls.MIN_STRIP:
                strips.append((p, h, i, c, m, length, offset))
                strip_values.append(np.stack(values[k:k + m], axis=1).ravel())
                offset += 2 * length * m
            else:
                kept += segments[k:k + m]
                kept_values += values[k:k + m]
            k += m
        table = np.array(strips, dtype=np.int64).reshape(-1, 7)
        strip = (*(np.ascontiguousarray(table[:, q]) for q in range(7)),
                 np.concatenate(strip_values) if strip_values else np.zeros(0))
        return kept, kept_values, strip

    def arrays(self) -> tuple:
        return (self.term, self.harmonic, self.row, self.col, self.length, self.offset, self.values, self.column,
                self.force, self.interleaved, self.order, self.strip)


@njit(cache=True, fastmath=FAST, inline="always", **NO_REFCOUNT)
def residual_into(basis, coeff, q, v, arrays, out):
    """out = Σ_p c_p Σ_h b_h (f_ph − D_ph v − K_ph q) on the residual's order (out[i]: row order[i])."""
    term, harmonic, row, col, length, offset, values, column, force, z, order, strip = arrays
    for i in range(order.size):
        z[2 * i] = v[order[i]]
        z[2 * i + 1] = q[order[i]]
    out[:] = 0.0
    f_term, f_harmonic, f_index, f_value = force
    for e in range(f_index.size):
        out[f_index[e]] += coeff[f_term[e]] * basis[f_harmonic[e]] * f_value[e]
    for s in range(harmonic.size):
        # slices, so that the loop index starts at 0: no wrap-around checks, and it vectorises
        o, c, m = 2 * offset[s], 2 * col[s], 2 * length[s]
        pairs, zs = values[o:o + m], z[c:c + m]
        acc = 0.0
        for j in range(m):
            acc += pairs[j] * zs[j]
        out[row[s]] -= coeff[term[s]] * basis[harmonic[s]] * acc
    # a strip's rows a column of the run at a time (z read with a stride of two): one loop over its rows instead of
    # one short product a row (the 40-element shaft's 81 axial and torsional rows of three values)
    s_term, s_harmonic, s_row, s_col, s_rows, s_length, s_offset, s_values = strip
    for s in range(s_harmonic.size):
        w = coeff[s_term[s]] * basis[s_harmonic[s]]
        r, c, m, o = s_row[s], 2 * s_col[s], s_rows[s], s_offset[s]
        target = out[r:r + m]
        for j in range(2 * s_length[s]):
            strip_column, zs = s_values[o + j * m:o + (j + 1) * m], z[c + j:c + j + 2 * m:2]
            for i in range(m):
                target[i] -= w * (strip_column[i] * zs[i])
    c_term, c_harmonic, c_col, c_row, c_length, c_offset, c_damping, c_stiffness = column
    for s in range(c_harmonic.size):
        o, j, m, r = c_offset[s], c_col[s], c_length[s], c_row[s]
        w = coeff[c_term[s]] * basis[c_harmonic[s]]
        wv, wq = w * z[2 * j], w * z[2 * j + 1]
        d, k, target = c_damping[o:o + m], c_stiffness[o:o + m], out[r:r + m]
        for i in range(m):
            target[i] -= d[i] * wv + k[i] * wq
