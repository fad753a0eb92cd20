"""The leaves' rows of the Newmark step's right-hand side, taken through the leaves' inverses in the same pass.

A step's first solve needs y = A_LL⁻¹ r_L of the leaves' rows r_L of f − D v − K q (then the hub
and core, :func:`bladerub.solvers.timestep.hub_solve.solve_from_leaves`). A leaf's rows of D and K read only
the leaf's own DOFs and its hub's (the structure :mod:`bladerub.solvers.timestep.hub_solve` checks on the
effective matrix; checked here on D and K), and A_LL is constant, so

    y_b = Σ_p c_p Σ_h b_h (A_b⁻¹ f_ph,b − A_b⁻¹ [D K]_ph,bb (v_b, q_b) − Σ_j A_b⁻¹ [D K]_ph,bj (v_j, q_j)),

j over the hub's DOFs: each term a dense block (a leaf's own columns, (v, q) interleaved: one
product of 2m columns) or a dense column (the hub's, over its leaves), all precomputed. The
leaves' rows of the residual and their block solves (short row segments, then a product with
each inverse) become one dense product per leaf and term. The hubs' rows of their leaves' columns,
which read the same (v, q), are taken here too (``hub_load``); the rest of the core's rows go
through :mod:`bladerub.solvers.timestep.harmonic_residual` or :mod:`bladerub.solvers.timestep.core_residual`
(:func:`core_terms`: the terms without what is taken here).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...jit import NO_REFCOUNT, njit
from ..dense_kernels import FAST, dense_matvec
from .hub_solve import HubLeafSolver, StructureError


@dataclass(frozen=True)
class LeafResidual:
    leaf: np.ndarray           # int64 (n_l,): the leaves' global DOFs, leaf by leaf (the solver's order)
    leaf_start: np.ndarray     # int64 (n_leaves + 1,)
    block_term: np.ndarray     # int64 (n_blocks,): index into the coefficients (1, Ω, Ω², Ω̇)
    block_harmonic: np.ndarray  # int64 (n_blocks,)
    block_leaf: np.ndarray     # int64 (n_blocks,)
    block_index: np.ndarray    # int64 (n_blocks,): which of ``blocks`` each applies (identical blades share one)
    # BATCH at the first of BATCH consecutive blocks that apply one matrix with one weight to as many leaves of one
    # size (alike blades: their products taken together, :func:`_batched_block`), 0 at the others, 1 at a lone block
    block_batch: np.ndarray    # int64 (n_blocks,)
    blocks: np.ndarray         # (n_unique, m, 2m): A_b⁻¹ [D K] on the leaf's own DOFs, (v, q) interleaved
    column_term: np.ndarray    # int64 (n_columns,)
    column_harmonic: np.ndarray  # int64 (n_columns,)
    column_dof: np.ndarray     # int64 (n_columns,): the hub DOF j (global)
    column_span: np.ndarray    # int64 (n_columns, 2): the hub's leaves in the leaf vector
    columns: np.ndarray        # (n_columns, 2, n_l): A_LL⁻¹ D[:, j] and A_LL⁻¹ K[:, j] on the hub's leaves
    force_term: np.ndarray     # int64 (n_forces,)
    force_harmonic: np.ndarray  # int64 (n_forces,)
    forces: np.ndarray         # (n_forces, n_l): A_LL⁻¹ f_ph on the leaves
    interleaved: np.ndarray    # (2 n_l,): scratch for the leaves' (v, q) interleaved
    product: np.ndarray        # (m,): scratch for one block's product
    hub_term: np.ndarray       # int64 (n_hub_rows,): the hubs' rows of their leaves' columns, each's term
    hub_harmonic: np.ndarray   # int64 (n_hub_rows,)
    hub_row: np.ndarray        # int64 (n_hub_rows,): which hub DOF (in the solver's hub vector)
    hub_span: np.ndarray       # int64 (n_hub_rows, 2): the hub's leaves
    hub_values: np.ndarray     # (n_hub_rows, 2 n_l): D and K there, interleaved as (v, q)
    hub_load: np.ndarray       # (n_h,): out: −Σ c_p b_h [D K]_ph,HL (v_L, q_L) on the hub DOFs

    @classmethod
    def from_terms(cls, terms, solver: HubLeafSolver) -> "LeafResidual":
        """terms: (coefficient index, D (5, n, n) or None, K or None, f (5, n) or None) each, as for
        :class:`bladerub.solvers.timestep.harmonic_residual.SparseHarmonicResidual`; the leaves and A_LL⁻¹ from ``solver``."""
        leaf, leaf_start, leaf_groups = solver.leaf, solver.leaf_start, solver.leaf_groups
        hub_dofs = solver.core[solver.hub]
        n_l, m = leaf.size, solver.leaf_inverse.shape[1]
        group_of_row = np.repeat(np.searchsorted(leaf_groups, leaf_start[:-1], side="right") - 1, np.diff(leaf_start))
        blocks, block_keys, columns, column_keys, spans, forces, force_keys = [], [], [], [], [], [], []
        hub_rows, hub_keys = [], []
        for p, d_h, k_h, f_h in terms:
            for h in range(5):
                d = d_h[h][leaf] if d_h is not None else None
                k = k_h[h][leaf] if k_h is not None else None
                if f_h is not None and np.any(f_h[h][leaf] != 0.0):
                    force_keys.append((p, h))
                    forces.append(_apply_leaf_inverses(solver, f_h[h][leaf]))
                if d is None and k is None:
                    continue
                d = np.zeros((n_l, d_h.shape[-1] if d_h is not None else k_h.shape[-1])) if d is None else d
                k = np.zeros_like(d) if k is None else k
                reached = np.zeros(d.shape, dtype=bool)
                for b in range(leaf_start.size - 1):
                    rows = slice(leaf_start[b], leaf_start[b + 1])
                    own = leaf[rows]
                    reached[rows, own] = True
                    if not (np.any(d[rows][:, own] != 0.0) or np.any(k[rows][:, own] != 0.0)):
                        continue
                    inverse = solver.leaf_inverse[b, :own.size, :own.size]
                    block = np.zeros((m, 2 * m))
                    block[:own.size, 0:2 * own.size:2] = inverse @ d[rows][:, own]
                    block[:own.size, 1:2 * own.size:2] = inverse @ k[rows][:, own]
                    blocks.append(block)
                    block_keys.append((p, h, b))
                for g in range(leaf_groups.size - 1):
                    rows = slice(leaf_groups[g], leaf_groups[g + 1])
                    for j in hub_dofs[solver.hub_groups[g]:solver.hub_groups[g + 1]]:
                        reached[rows, j] = True
                        if not (np.any(d[rows, j] != 0.0) or np.any(k[rows, j] != 0.0)):
                            continue
                        pair = np.zeros((2, n_l))
                        pair[0] = _apply_leaf_inverses(solver, np.where(group_of_row == g, d[:, j], 0.0))
                        pair[1] = _apply_leaf_inverses(solver, np.where(group_of_row == g, k[:, j], 0.0))
                        columns.append(pair)
                        column_keys.append((p, h, j))
                        spans.append((leaf_groups[g], leaf_groups[g + 1]))
                if np.any((d != 0.0) & ~reached) or np.any((k != 0.0) & ~reached):
                    raise StructureError("a leaf's rows of D or K reach past its own DOFs and its hub's")
                # the hubs' rows of their leaves' columns, which read the same (v, q)
                for g in range(leaf_groups.size - 1):
                    lo, hi = leaf_groups[g], leaf_groups[g + 1]
                    for i in range(solver.hub_groups[g], solver.hub_groups[g + 1]):
                        j = hub_dofs[i]
                        row_d = d_h[h][j, leaf[lo:hi]] if d_h is not None else np.zeros(hi - lo)
                        row_k = k_h[h][j, leaf[lo:hi]] if k_h is not None else np.zeros(hi - lo)
                        if np.any(row_d != 0.0) or np.any(row_k != 0.0):
                            row = np.zeros(2 * n_l)
                            row[2 * lo:2 * hi:2], row[2 * lo + 1:2 * hi:2] = row_d, row_k
                            hub_rows.append(row)
                            hub_keys.append((p, h, i, lo, hi))
        # a bladed disk's blades are alike: one copy of each distinct block keeps the products' matrices in the
        # first-level cache (case 4's four blocks: 20.7 kB; the loop's matrices together overflow its 48 kB)
        unique, block_index = [], []
        for block in blocks:
            same = [u for u, kept in enumerate(unique) if np.array_equal(kept, block)]
            block_index.append(same[0] if same else len(unique))
            if not same:
                unique.append(block)
        block_keys = np.array(block_keys, dtype=np.int64).reshape(-1, 3)
        sizes = np.diff(leaf_start)[block_keys[:, 2]] if block_keys.size else np.zeros(0, dtype=np.int64)
        block_batch = np.ones(len(block_keys), dtype=np.int64)
        s = 0
        while s + BATCH <= len(block_keys):
            span = slice(s, s + BATCH)
            alike = (np.all(np.array(block_index[span]) == block_index[s]) and np.all(sizes[span] == sizes[s])
                     and np.all(block_keys[span, :2] == block_keys[s, :2]))
            if alike:
                block_batch[span] = 0
                block_batch[s] = BATCH
            s += BATCH if alike else 1
        column_keys = np.array(column_keys, dtype=np.int64).reshape(-1, 3)
        force_keys = np.array(force_keys, dtype=np.int64).reshape(-1, 2)
        hub_keys = np.array(hub_keys, dtype=np.int64).reshape(-1, 5)
        return cls(leaf=leaf, leaf_start=leaf_start,
                   block_term=block_keys[:, 0].copy(), block_harmonic=block_keys[:, 1].copy(),
                   block_leaf=block_keys[:, 2].copy(), block_index=np.array(block_index, dtype=np.int64),
                   block_batch=block_batch,
                   blocks=np.array(unique, dtype=float).reshape(len(unique), m, 2 * m),
                   column_term=column_keys[:, 0].copy(), column_harmonic=column_keys[:, 1].copy(),
                   column_dof=column_keys[:, 2].copy(), column_span=np.array(spans, dtype=np.int64).reshape(-1, 2),
                   columns=np.array(columns, dtype=float).reshape(len(columns), 2, n_l),
                   force_term=force_keys[:, 0].copy(), force_harmonic=force_keys[:, 1].copy(),
                   forces=np.array(forces, dtype=float).reshape(len(forces), n_l), interleaved=np.zeros(2 * n_l),
                   product=np.zeros(m), hub_term=hub_keys[:, 0].copy(), hub_harmonic=hub_keys[:, 1].copy(),
                   hub_row=hub_keys[:, 2].copy(), hub_span=hub_keys[:, 3:5].copy(),
                   hub_values=np.array(hub_rows, dtype=float).reshape(len(hub_rows), 2 * n_l),
                   hub_load=np.zeros(hub_dofs.size))

    def arrays(self) -> tuple:
        return (self.leaf, self.leaf_start, self.block_term, self.block_harmonic, self.block_leaf, self.block_index,
                self.block_batch, self.blocks, self.column_term, self.column_harmonic, self.column_dof, self.column_span, self.columns,
                self.force_term, self.force_harmonic, self.forces, self.interleaved, self.product,
                self.hub_term, self.hub_harmonic, self.hub_row, self.hub_span, self.hub_values, self.hub_load)


def core_terms(terms, hubs, leaves) -> list:
    """The terms without the leaves' rows and the hubs' rows of their leaves' columns (what LeafResidual takes)."""
    out = []
    for p, d_h, k_h, f_h in terms:
        copies = [None if x is None else x.copy() for x in (d_h, k_h, f_h)]
        for hub, group in zip(hubs, leaves):
            hub = np.asarray(hub, dtype=np.int64)
            for leaf in group:
                leaf = np.asarray(leaf, dtype=np.int64)
                for x in copies[:2]:
                    if x is not None:
                        x[:, leaf] = 0.0
                        x[:, hub[:, None], leaf[None, :]] = 0.0
                if copies[2] is not None:
                    copies[2][:, leaf] = 0.0
        out.append((p, *copies))
    return out


def _apply_leaf_inverses(solver: HubLeafSolver, x: np.ndarray) -> np.ndarray:
    """A_LL⁻¹ x, x on the leaf vector."""
    out = np.zeros(x.shape)
    for b in range(solver.leaf_start.size - 1):
        rows = slice(solver.leaf_start[b], solver.leaf_start[b + 1])
        size = rows.stop - rows.start
        out[rows] = solver.leaf_inverse[b, :size, :size] @ x[rows]
    return out


# alike blades' products taken BATCH at a time: each row of their shared block read once for the four
BATCH = 4


@njit(cache=True, fastmath=FAST, inline="always", **NO_REFCOUNT)
def _batched_block(matrix, w, size, f0, f1, f2, f3, z, y):
    """y_l −= w · matrix[:size, :2 size] (v_l, q_l) for the four leaves starting at f0 … f3 (the (v, q) of each
    interleaved in z), each row of the matrix read once for the four: case 4's four 18 × 36 products 0.43 → 0.19 µs.

    The same sums in the same order as :func:`bladerub.solvers.dense_kernels.dense_matvec` takes them leaf by leaf
    (four sums sharing one operand over the columns; its last size mod 4 rows one sum a row), so the same bits."""
    cols = 2 * size
    z0, z1, z2, z3 = z[2 * f0:2 * f0 + cols], z[2 * f1:2 * f1 + cols], z[2 * f2:2 * f2 + cols], z[2 * f3:2 * f3 + cols]
    y0, y1, y2, y3 = y[f0:f0 + size], y[f1:f1 + size], y[f2:f2 + size], y[f3:f3 + size]
    whole = size - size % 4
    for i in range(whole):
        row = matrix[i]
        a0 = a1 = a2 = a3 = 0.0
        for j in range(cols):
            m = row[j]
            a0 += m * z0[j]
            a1 += m * z1[j]
            a2 += m * z2[j]
            a3 += m * z3[j]
        y0[i] -= w * a0
        y1[i] -= w * a1
        y2[i] -= w * a2
        y3[i] -= w * a3
    for i in range(whole, size):
        row = matrix[i]
        y0[i] -= w * _row_dot(row, z0, cols)
        y1[i] -= w * _row_dot(row, z1, cols)
        y2[i] -= w * _row_dot(row, z2, cols)
        y3[i] -= w * _row_dot(row, z3, cols)


@njit(cache=True, fastmath=FAST, inline="always", **NO_REFCOUNT)
def _row_dot(row, x, cols):
    """row[:cols] · x[:cols], one sum (dense_matvec's order for its last rows)."""
    total = 0.0
    for j in range(cols):
        total += row[j] * x[j]
    return total


@njit(cache=True, fastmath=FAST, inline="always", **NO_REFCOUNT)
def leaf_residual_into(basis, coeff, q, v, arrays, y):
    """y = A_LL⁻¹ (f − D v − K q) on the leaves, in the leaf vector's order; the hubs' rows' terms in their leaves'
    columns into the arrays' ``hub_load``."""
    (leaf, leaf_start, block_term, block_harmonic, block_leaf, block_index, block_batch, blocks, column_term,
     column_harmonic, column_dof, column_span, columns, force_term, force_harmonic, forces, z, product, hub_term, hub_harmonic, hub_row,
     hub_span, hub_values, hub_load) = arrays
    n_l = leaf.size
    for l in range(n_l):
        z[2 * l] = v[leaf[l]]
        z[2 * l + 1] = q[leaf[l]]
    y[:] = 0.0
    for e in range(force_term.size):
        w = coeff[force_term[e]] * basis[force_harmonic[e]]
        values = forces[e]
        for l in range(n_l):
            y[l] += w * values[l]
    for s in range(column_term.size):
        w = coeff[column_term[s]] * basis[column_harmonic[s]]
        j, lo, hi = column_dof[s], column_span[s, 0], column_span[s, 1]
        wv, wq = w * v[j], w * q[j]
        d, k, target = columns[s, 0, lo:hi], columns[s, 1, lo:hi], y[lo:hi]
        for i in range(hi - lo):
            target[i] -= d[i] * wv + k[i] * wq
    for s in range(block_term.size):
        if block_batch[s] == 0:
            continue
        b = block_leaf[s]
        first, size = leaf_start[b], leaf_start[b + 1] - leaf_start[b]
        w = coeff[block_term[s]] * basis[block_harmonic[s]]
        if block_batch[s] == BATCH:
            _batched_block(blocks[block_index[s]], w, size, leaf_start[block_leaf[s]], leaf_start[block_leaf[s + 1]],
                           leaf_start[block_leaf[s + 2]], leaf_start[block_leaf[s + 3]], z, y)
            continue
        dense_matvec(blocks[block_index[s]], z[2 * first:2 * first + 2 * size], product, size, 2 * size)
        target = y[first:first + size]
        for i in range(size):
            target[i] -= w * product[i]
    hub_load[:] = 0.0
    for r in range(hub_term.size):
        lo, hi = 2 * hub_span[r, 0], 2 * hub_span[r, 1]
        values, zs = hub_values[r, lo:hi], z[lo:hi]
        acc = 0.0
        for i in range(hi - lo):
            acc += values[i] * zs[i]
        hub_load[hub_row[r]] -= coeff[hub_term[r]] * basis[hub_harmonic[r]] * acc
