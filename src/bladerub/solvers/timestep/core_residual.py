"""The core's rows of the Newmark step's right-hand side, taken through the core's inverse in the same pass.

Where every block of the constant condensed core is kept as its inverse (the rig's shaft: see
:func:`bladerub.solvers.dense_kernels.band_lu`), the step's first solve, x = A(θ)⁻¹ (f − D v − K q),
needs base⁻¹ of the core's rows. Those rows are constant in θ but for the hubs' (the structure
:mod:`bladerub.solvers.timestep.hub_solve` checks on the effective matrix; checked here on D and K), so

    base⁻¹ r_C = Σ_p c_p (Σ_h b_h base⁻¹ f_ph − P_p (v_C, q_C)) + base⁻¹E u,   P_p = base⁻¹ [D K]_p0,CC,

u being what the hubs' rows hold besides: their θ-dependent terms, their leaves' columns, and
−B(θ) A_LL⁻¹ r_L from the leaves (:mod:`bladerub.solvers.timestep.leaf_residual`). P_p is dense over each
block of the core (one product of its rows by the block's (v, q), interleaved), so that the core's
short row segments and its inverse's products become one product per block; base⁻¹E u then joins
Woodbury's correction in one pass over the hub's columns. Where some core block is solved as a
band, the core's rows go through :mod:`bladerub.solvers.timestep.harmonic_residual` as before (``fused`` is
False: the arrays are empty).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...jit import NO_REFCOUNT, njit
from ..dense_kernels import FAST, dense_matvec
from .hub_solve import HubLeafSolver, hub_coupling_into, leaves_back, woodbury_weights


@dataclass(frozen=True)
class CoreResidual:
    block_term: np.ndarray     # int64 (n_blocks,): index into the coefficients (1, Ω, Ω², Ω̇)
    block_rows: np.ndarray     # int64 (n_blocks, 2): the core block's rows (core order)
    block_columns: np.ndarray  # int64 (n_blocks, 2): the columns of (v_C, q_C) interleaved it reads
    blocks: np.ndarray         # (n_blocks, rows, columns): P_p there, zero-padded
    force_term: np.ndarray     # int64 (n_forces,)
    force_harmonic: np.ndarray  # int64 (n_forces,)
    forces: np.ndarray         # (n_forces, n_c): base⁻¹ f_ph on the core
    # the hubs' rows' θ-dependent terms in the core's columns (their constant ones are in P, their leaves' columns in
    # the LeafResidual's hub_load): (term, harmonic, hub DOF in the hub vector, global column) and D, K each
    hub_keys: np.ndarray       # int64 (n_entries, 4)
    hub_entries: np.ndarray    # (n_entries, 2)
    interleaved: np.ndarray    # (2 n_c,): scratch for the core's (v, q) interleaved
    product: np.ndarray        # (rows,): scratch for one block's product
    hub_load: np.ndarray       # (n_h,): scratch for u

    @classmethod
    def from_terms(cls, terms, solver: HubLeafSolver) -> "CoreResidual":
        """terms as for :class:`bladerub.solvers.timestep.harmonic_residual.SparseHarmonicResidual`; not ``fused`` where some
        core block is not inverted or the core's rows other than the hubs' depend on θ or reach the leaves (or the
        core's rows hold no D or K)."""
        n = next(x.shape[-1] for _, *arrays in terms for x in arrays if x is not None)
        core, leaf = solver.core, solver.leaf
        hub_dofs = core[solver.hub]
        inverse_rows, widths, starts = solver.base_band[4], solver.base_band[5], solver.base_band[6]
        others = np.setdiff1d(core, hub_dofs)
        shaped = [(p, *(np.zeros((5, n, n)) if x is None else x for x in (d, k))) for p, d, k, _ in terms]
        reaches = any(np.any(x[1:, others] != 0.0) or np.any(x[0][np.ix_(others, leaf)] != 0.0)
                      for _, *pair in shaped for x in pair)
        if reaches or np.any(widths[:, 0] != -1) or core.size == 0:
            return cls.empty(n, solver)

        def through_inverse(x: np.ndarray) -> np.ndarray:
            """base⁻¹ x, x on the core (rows in core order), block by block."""
            out = np.zeros(x.shape)
            for lo, hi in zip(starts[:-1], starts[1:]):
                out[lo:hi] = inverse_rows[lo:hi, :hi - lo] @ x[lo:hi]
            return out

        blocks, keys, forces, force_keys, hub_keys, hub_entries = [], [], [], [], [], []
        for (p, d, k), (_, _, _, f) in zip(shaped, terms):
            pairs = np.zeros((core.size, 2 * core.size))
            pairs[:, 0::2], pairs[:, 1::2] = d[0][np.ix_(core, core)], k[0][np.ix_(core, core)]
            product = through_inverse(pairs)
            for lo, hi in zip(starts[:-1], starts[1:]):
                columns = np.flatnonzero(np.any(product[lo:hi] != 0.0, axis=0))
                if columns.size:
                    first, last = columns[0], columns[-1] + 1
                    blocks.append(product[lo:hi, first:last])
                    keys.append((p, lo, hi, first, last))
            for h in range(5):
                if f is not None and np.any(f[h][core] != 0.0):
                    forces.append(through_inverse(f[h][core]))
                    force_keys.append((p, h))
            for h in range(1, 5):
                for i, j in enumerate(hub_dofs):
                    for c in np.flatnonzero((d[h][j, core] != 0.0) | (k[h][j, core] != 0.0)):
                        hub_keys.append((p, h, i, core[c]))
                        hub_entries.append((d[h][j, core[c]], k[h][j, core[c]]))
        rows = max((b.shape[0] for b in blocks), default=1)
        width = max((b.shape[1] for b in blocks), default=1)
        padded = np.zeros((len(blocks), rows, width))
        for i, b in enumerate(blocks):
            padded[i, :b.shape[0], :b.shape[1]] = b
        keys = np.array(keys, dtype=np.int64).reshape(-1, 5)
        force_keys = np.array(force_keys, dtype=np.int64).reshape(-1, 2)
        if not blocks:
            return cls.empty(n, solver)
        return cls(block_term=keys[:, 0].copy(), block_rows=keys[:, 1:3].copy(),
                   block_columns=keys[:, 3:5].copy(), blocks=padded, force_term=force_keys[:, 0].copy(),
                   force_harmonic=force_keys[:, 1].copy(),
                   forces=np.array(forces, dtype=float).reshape(len(forces), core.size),
                   hub_keys=np.array(hub_keys, dtype=np.int64).reshape(-1, 4),
                   hub_entries=np.array(hub_entries, dtype=float).reshape(-1, 2), interleaved=np.zeros(2 * core.size), product=np.zeros(rows),
                   hub_load=np.zeros(hub_dofs.size))

    @classmethod
    def empty(cls, n: int, solver: HubLeafSolver) -> "CoreResidual":
        none = np.zeros(0, dtype=np.int64)
        return cls(block_term=none, block_rows=none.reshape(0, 2), block_columns=none.reshape(0, 2),
                   blocks=np.zeros((0, 1, 1)), force_term=none, force_harmonic=none, forces=np.zeros((0, 1)),
                   hub_keys=none.reshape(0, 4), hub_entries=np.zeros((0, 2)), interleaved=np.zeros(0), product=np.zeros(1), hub_load=np.zeros(0))

    @property
    def fused(self) -> bool:
        return self.block_term.size > 0

    def arrays(self) -> tuple:
        return (self.block_term, self.block_rows, self.block_columns, self.blocks, self.force_term,
                self.force_harmonic, self.forces, self.hub_keys, self.hub_entries, self.interleaved,
                self.product, self.hub_load)


@njit(cache=True, fastmath=FAST, inline="always", **NO_REFCOUNT)
def solve_from_residual(basis, coeff, q, v, arrays, hub_load, x, solver, work):
    """x = A(θ)⁻¹ (f − D v − K q) for a ``fused`` CoreResidual, the leaves' A_LL⁻¹ r_L being in ``work[6]`` and the
    hubs' rows' terms in their leaves' columns in ``hub_load`` (:func:`bladerub.solvers.timestep.leaf_residual.leaf_residual_into`),
    the angle that of the last factor_at."""
    (block_term, block_rows, block_columns, blocks, force_term, force_harmonic, forces, hub_keys, hub_entries, z,
     product, u) = arrays
    core, hub, hub_groups, hub_columns, hub_span = solver[0], solver[2], solver[3], solver[15], solver[17]
    delta, lu, pivot, x_core, s, x_hub = work[2], work[3], work[4], work[7], work[8], work[10]
    n_c, n_h = core.size, hub.size
    for i in range(n_c):
        z[2 * i] = v[core[i]]
        z[2 * i + 1] = q[core[i]]
    x_core[:] = 0.0
    for e in range(force_term.size):
        w, values = coeff[force_term[e]] * basis[force_harmonic[e]], forces[e]
        for i in range(n_c):
            x_core[i] += w * values[i]
    for b in range(block_term.size):
        lo, hi, first, last = block_rows[b, 0], block_rows[b, 1], block_columns[b, 0], block_columns[b, 1]
        dense_matvec(blocks[b], z[first:last], product, hi - lo, last - first)
        w, part = coeff[block_term[b]], x_core[lo:hi]
        for i in range(hi - lo):
            part[i] -= w * product[i]
    # u: the hubs' rows besides, less B(θ) A_LL⁻¹ r_L
    hub_coupling_into(solver, work, s)
    for i in range(n_h):
        u[i] = hub_load[i] - s[i]
    for e in range(hub_keys.shape[0]):
        c = hub_keys[e, 3]
        w = coeff[hub_keys[e, 0]] * basis[hub_keys[e, 1]]
        u[hub_keys[e, 2]] -= w * (hub_entries[e, 0] * v[c] + hub_entries[e, 1] * q[c])
    # base⁻¹ r on the hub, x_core + base⁻¹E u there; Woodbury's weights s; then x_core + base⁻¹E (u − s) in one pass
    for i in range(n_h):
        acc = x_core[hub[i]]
        for j in range(n_h):
            acc += hub_columns[j, hub[i]] * u[j]
        x_hub[i] = acc
    woodbury_weights(delta, lu, pivot, hub_groups, x_hub, s)
    for j in range(n_h):
        lo, hi, weight = hub_span[j, 0], hub_span[j, 1], u[j] - s[j]
        column, part = hub_columns[j, lo:hi], x_core[lo:hi]
        for i in range(hi - lo):
            part[i] += column[i] * weight
    leaves_back(x, solver, work)
