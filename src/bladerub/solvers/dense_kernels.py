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
# 67-DOF core, 0.47 against 0.9 µs): a diagonal block of size n_b is kept as its inverse where
# n_b <= DENSE_BELOW_BAND (k_b + u_b + 1), its own band's widths k_b, u_b, or where n_b <= DENSE_UP_TO.
# Longer blocks whose band is at most TRIDIAGONAL wide each side are solved as block tridiagonal (blocks of
# that size, see tridiagonal_solve): measured on a 164-DOF block of bands 7 and 11 (the 40-element
# shaft's lateral DOFs), 0.8 µs against the band's 2.8; on 44 DOFs, 0.20 against the inverse's 0.20; on the
# 40-element shaft's axial and torsional blocks (41 and 40 DOFs, bands 1), 0.42 and 0.40 against 0.54 and 0.51.
# A longer block of band 1 (a shaft's axial or torsional DOFs) is eliminated row by row without pivoting
# (scalar_tridiagonal_solve): those two blocks together 0.21 µs.
DENSE_BELOW_BAND = 4
DENSE_UP_TO = 32
TRIDIAGONAL = 8      # tridiagonal_solve keeps a block's rows in eight sums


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
    """The constant core's factors, block by block: (lower, upper, inverse diagonal, pivots, inverse rows, widths,
    blocks, G, F, H, first block).

    ``blocks`` (starts, with the end; default one block) says where the matrix is block diagonal. Each
    block is inverted (``inverse_rows[i, :n_b]``: row i of its block's inverse), solved as block
    tridiagonal (G, F, H from ``first_block[b]`` on: see :func:`block_tridiagonal`) or factorised as a band
    with partial pivoting (LAPACK's dgbtrf), whichever applies fastest (DENSE_BELOW_BAND, DENSE_UP_TO,
    TRIDIAGONAL): ``lower[j, :k_b]`` holds column j's multipliers below the diagonal (rows j+1 …),
    ``upper[j, -u_b:]`` column j's entries of U above it (rows j−u_b …, u_b the band of U, which pivoting may
    widen from the matrix's own; it is cut to what the factors fill), each row contiguous for
    :func:`core_solve`; ``widths[b]`` = (k_b, u_b), (−1, −1) for an inverted block, (−2, −2) for a block
    tridiagonal one, (−3, −3) for a tridiagonal one eliminated row by row (see :func:`scalar_tridiagonal`:
    ``lower[i, 0]``, ``upper[i, −1]`` and ``inverse diagonal[i]`` hold its factors); pivots are global indices.
    """
    n = matrix.shape[0]
    blocks = np.array([0, n], dtype=np.int64) if blocks is None else np.asarray(blocks, dtype=np.int64)
    spans = list(zip(blocks[:-1], blocks[1:]))
    factors, widths, tridiagonal, scalar = [], np.zeros((len(spans), 2), dtype=np.int64), [], []
    for b, (lo, hi) in enumerate(spans):
        block = matrix[lo:hi, lo:hi]
        factors.append(_band_factors(block))
        kl, u = factors[-1][0].shape[1], factors[-1][1].shape[1]
        tridiagonal.append(None)
        scalar.append(None)
        if hi - lo <= max(DENSE_UP_TO, DENSE_BELOW_BAND * (kl + u + 1)):
            widths[b] = (-1, -1)
            continue
        widths[b] = (kl, u)
        rows, cols = np.nonzero(block)
        if np.abs(rows - cols).max(initial=0) <= 1:
            scalar[-1] = scalar_tridiagonal(block, factors[-1])
            if scalar[-1] is not None:
                widths[b] = (-3, -3)
                continue
        if np.abs(rows - cols).max(initial=0) <= TRIDIAGONAL:
            tridiagonal[-1] = block_tridiagonal(block, factors[-1])
            if tridiagonal[-1] is not None:
                widths[b] = (-2, -2)
    kl = max([w[0] for w in widths] + [1 if any(t is not None for t in scalar) else 0])
    u = max([w[1] for w in widths] + [1 if any(t is not None for t in scalar) else 0])
    dense = max([hi - lo for (lo, hi), w in zip(spans, widths) if w[0] == -1] + [0])
    lower, upper, inverse_rows = np.zeros((n, kl)), np.zeros((n, u)), np.zeros((n, dense))
    inverse_diagonal, pivots = np.ones(n), np.arange(n, dtype=np.int64)
    first_block = np.zeros(len(spans), dtype=np.int64)
    for b, ((lo, hi), w, (low, up, diagonal, piv)) in enumerate(zip(spans, widths, factors)):
        first_block[b] = sum(t[0].shape[0] for t in tridiagonal[:b] if t is not None)
        if w[0] == -3:
            lower[lo:hi, 0], upper[lo:hi, u - 1], inverse_diagonal[lo:hi] = scalar[b]
        elif w[0] == -1:
            inverse_rows[lo:hi, :hi - lo] = np.linalg.inv(matrix[lo:hi, lo:hi])
        elif w[0] >= 0:
            lower[lo:hi, :w[0]], upper[lo:hi, u - w[1]:] = low, up
            inverse_diagonal[lo:hi], pivots[lo:hi] = diagonal, piv + lo
    kept = [t for t in tridiagonal if t is not None]
    g, f, h = (np.concatenate([t[k] for t in kept]) if kept else np.zeros((0, TRIDIAGONAL, TRIDIAGONAL))
               for k in range(3))
    return lower, upper, inverse_diagonal, pivots, inverse_rows, widths, blocks, g, f, h, first_block


def block_tridiagonal(matrix: np.ndarray, band_factors: tuple) -> tuple | None:
    """The block LU of a matrix whose band is at most TRIDIAGONAL = t wide, in blocks of t (the last may be shorter):
    (G, F, H), each (m, t, t) and transposed (G[i, q] is column q of G_i), G_i = S_i⁻¹, F_i = S_i⁻¹ A_{i,i−1},
    H_i = S_i⁻¹ A_{i,i+1}, S_i = A_ii − A_{i,i−1} H_{i−1}; zero-padded. None where eliminating without pivoting
    between the blocks loses accuracy: its solutions of random right-hand sides differ from the band LU's
    (``band_factors``, with partial pivoting) by more than 1e-11 of their size.
    """
    t, n = TRIDIAGONAL, matrix.shape[0]
    starts = list(range(0, n, t)) + [n]
    m = len(starts) - 1
    g, f, h = np.zeros((m, t, t)), np.zeros((m, t, t)), np.zeros((m, t, t))
    before = None
    try:
        for i in range(m):
            s, e = starts[i], starts[i + 1]
            schur = matrix[s:e, s:e] - (matrix[s:e, starts[i - 1]:s] @ before if i > 0 else 0.0)
            inverse = np.linalg.inv(schur)
            g[i, :e - s, :e - s] = inverse.T
            if i > 0:
                f[i, :s - starts[i - 1], :e - s] = (inverse @ matrix[s:e, starts[i - 1]:s]).T
            if i < m - 1:
                before = inverse @ matrix[s:e, e:starts[i + 2]]
                h[i, :starts[i + 2] - e, :e - s] = before.T
    except np.linalg.LinAlgError:
        return None
    lower, upper, diagonal, pivots = band_factors
    candidate = (lower, upper, diagonal, pivots, np.zeros((n, 0)), np.array([[-2, -2]]), np.array([0, n]), g, f, h,
                 np.zeros(1, dtype=np.int64))
    return (g, f, h) if _solves_like_band(candidate, band_factors) else None


def scalar_tridiagonal(matrix: np.ndarray, band_factors: tuple) -> tuple | None:
    """A tridiagonal matrix eliminated row by row without pivoting: (A[i, i−1], A[i, i+1] / m_i, 1 / m_i) for each
    row i, m_i = A[i, i] − A[i, i−1] A[i−1, i] / m_{i−1}. None where that loses accuracy against the band LU
    (``band_factors``, with partial pivoting), as for :func:`block_tridiagonal`."""
    n = matrix.shape[0]
    below, above, inverse = np.zeros(n), np.zeros(n), np.zeros(n)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for i in range(n):
            below[i] = matrix[i, i - 1] if i > 0 else 0.0
            inverse[i] = 1.0 / (matrix[i, i] - below[i] * (above[i - 1] if i > 0 else 0.0))
            above[i] = matrix[i, i + 1] * inverse[i] if i < n - 1 else 0.0
    if not (np.all(np.isfinite(inverse)) and np.all(np.isfinite(above))):
        return None
    empty = np.zeros((0, TRIDIAGONAL, TRIDIAGONAL))
    candidate = (below[:, None], above[:, None], inverse, np.arange(n, dtype=np.int64), np.zeros((n, 0)),
                 np.array([[-3, -3]]), np.array([0, n]), empty, empty, empty, np.zeros(1, dtype=np.int64))
    return (below, above, inverse) if _solves_like_band(candidate, band_factors) else None


def _solves_like_band(candidate: tuple, band_factors: tuple) -> bool:
    """Whether a one-block :func:`band_lu` tuple solves two random right-hand sides as the band LU with partial
    pivoting does (``band_factors``), to 1e-11 of their size."""
    lower, upper, diagonal, pivots = band_factors
    n = diagonal.size
    empty = np.zeros((0, TRIDIAGONAL, TRIDIAGONAL))
    band = (lower, upper, diagonal, pivots, np.zeros((n, 0)), np.array([[lower.shape[1], upper.shape[1]]]),
            np.array([0, n]), empty, empty, empty, np.zeros(1, dtype=np.int64))
    for r in np.random.default_rng(0).standard_normal((2, n)):
        x_band, x_other = np.zeros(n), np.zeros(n)
        core_solve(band, r, x_band)
        core_solve(candidate, r, x_other)
        if not np.abs(x_other - x_band).max() <= 1e-11 * np.abs(x_band).max():
            return False
    return True


def _band_factors(matrix: np.ndarray) -> tuple:
    """dgbtrf's factors of one block: (lower (n, k), upper (n, u), inverse diagonal, pivots), as band_lu stores them."""
    n = matrix.shape[0]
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
    return lower, upper, 1.0 / lu[kv], pivots.astype(np.int64)


@njit(cache=True, fastmath=FAST, inline="always")
def core_solve(band: tuple, r: np.ndarray, x: np.ndarray) -> None:
    """x = A⁻¹ r for the factors of :func:`band_lu`, block by block: an inverse's product, the block tridiagonal
    substitutions, or LAPACK's dgbtrs on one right-hand side (within the block, over its own band)."""
    lower, upper, inverse_diagonal, pivots, inverse_rows, widths, blocks, g, f, h, first_block = band
    u_all = upper.shape[1]
    for b in range(blocks.size - 1):
        lo, hi = blocks[b], blocks[b + 1]
        kl, u = widths[b, 0], widths[b, 1]
        if kl == -1:
            dense_matvec(inverse_rows[lo:hi], r[lo:hi], x[lo:hi], hi - lo, hi - lo)
            continue
        if kl == -2:
            tridiagonal_solve(g, f, h, first_block[b], lo, hi, r, x)
            continue
        if kl == -3:
            scalar_tridiagonal_solve(lower, upper, inverse_diagonal, lo, hi, r, x)
            continue
        for i in range(lo, hi):
            x[i] = r[i]
        for j in range(lo, hi):
            p = pivots[j]
            if p != j:
                x[j], x[p] = x[p], x[j]
            m = min(kl, hi - 1 - j)
            xj, column, below = x[j], lower[j, :m], x[j + 1:j + 1 + m]
            for k in range(m):
                below[k] -= column[k] * xj
        for j in range(hi - 1, lo - 1, -1):
            x[j] *= inverse_diagonal[j]
            m = min(u, j - lo)
            xj, column, above = x[j], upper[j, u_all - m:], x[j - m:j]
            for k in range(m):
                above[k] -= column[k] * xj


@njit(cache=True, fastmath=FAST, inline="always")
def scalar_tridiagonal_solve(lower, upper, inverse_diagonal, lo, hi, r, x):
    """x[lo:hi] = A⁻¹ r[lo:hi] for the factors of :func:`scalar_tridiagonal` (in column 0 of ``lower``, the last of
    ``upper``): y_i = (r_i − A[i, i−1] y_{i−1}) / m_i forward, x_i = y_i − (A[i, i+1] / m_i) x_{i+1} back."""
    last = upper.shape[1] - 1
    y = r[lo] * inverse_diagonal[lo]
    x[lo] = y
    for i in range(lo + 1, hi):
        y = (r[i] - lower[i, 0] * y) * inverse_diagonal[i]
        x[i] = y
    for i in range(hi - 2, lo - 1, -1):
        y = x[i] - upper[i, last] * y
        x[i] = y


@njit(cache=True, fastmath=FAST, inline="always")
def tridiagonal_solve(g, f, h, first, lo, hi, r, x):
    """x[lo:hi] = A⁻¹ r[lo:hi] for the block LU of :func:`block_tridiagonal` (blocks of TRIDIAGONAL = 8, from
    g[first] on): y_i = G_i r_i − F_i y_{i−1}, then x_i = y_i − H_i x_{i+1}.

    Each block's eight rows are kept in eight sums updated a column at a time, which the compiler turns
    into two vector operations a column: the substitutions wait on one short product a block, not on
    one a row as the band's do."""
    m = (hi - lo + 7) // 8
    for i in range(m):
        s = lo + 8 * i
        w = min(8, hi - s)
        sums = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        gi, fi = g[first + i], f[first + i]
        for q in range(w):
            sums = _add_column(sums, gi[q], r[s + q])
        if i > 0:
            for q in range(8):
                sums = _take_column(sums, fi[q], x[s - 8 + q])
        if w == 8:
            x[s], x[s + 1], x[s + 2], x[s + 3], x[s + 4], x[s + 5], x[s + 6], x[s + 7] = sums
        else:
            for p in range(w):
                x[s + p] = sums[p]
    for i in range(m - 2, -1, -1):
        s = lo + 8 * i
        e = s + 8
        sums = (x[s], x[s + 1], x[s + 2], x[s + 3], x[s + 4], x[s + 5], x[s + 6], x[s + 7])
        hb = h[first + i]
        for q in range(min(8, hi - e)):
            sums = _take_column(sums, hb[q], x[e + q])
        x[s], x[s + 1], x[s + 2], x[s + 3], x[s + 4], x[s + 5], x[s + 6], x[s + 7] = sums


@njit(cache=True, fastmath=FAST, inline="always")
def _add_column(sums, column, value):
    """The eight sums + column[:8] × value (eight scalars, so that they stay in registers)."""
    a0, a1, a2, a3, a4, a5, a6, a7 = sums
    return (a0 + column[0] * value, a1 + column[1] * value, a2 + column[2] * value, a3 + column[3] * value,
            a4 + column[4] * value, a5 + column[5] * value, a6 + column[6] * value, a7 + column[7] * value)


@njit(cache=True, fastmath=FAST, inline="always")
def _take_column(sums, column, value):
    """The eight sums − column[:8] × value."""
    a0, a1, a2, a3, a4, a5, a6, a7 = sums
    return (a0 - column[0] * value, a1 - column[1] * value, a2 - column[2] * value, a3 - column[3] * value,
            a4 - column[4] * value, a5 - column[5] * value, a6 - column[6] * value, a7 - column[7] * value)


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
