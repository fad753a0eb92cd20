"""Solves of A(θ) x = g restricted to the few DOFs the rub force reads and loads.

The contact force of the rub loads a handful of DOFs (each rubbing blade's disk, its casing, its
tip coordinates) and depends on the same ones. While the step iterates the contact force, only
those entries of A(θ)⁻¹ g matter, for a g that is zero elsewhere. With the hub-leaf structure of
:mod:`bladerub.solvers.timestep.hub_solve` they cost little: the blocks of the leaves that hold contact DOFs,
their coupling to their hub, and the core's values on the hubs and the contact DOFs, which are
the constant base⁻¹ on those few DOFs (precomputed) plus Woodbury's correction through the hubs.
The iteration's converged force then takes one solve on every DOF (:func:`solve_settled`), which
needs the same few columns of base⁻¹ over the whole core rather than a solve with the core.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...jit import NO_REFCOUNT, njit
from ..dense_kernels import FAST, core_solve, dense_matvec
from .hub_solve import HubLeafSolver, hub_coupling_into, leaf_solves, leaves_back, woodbury_weights


@dataclass(frozen=True)
class ContactSet:
    dofs: np.ndarray          # int64: the global DOFs the restricted solve reads g on and gives x on
    leaves: np.ndarray        # int64: the leaf blocks that hold some of them
    leaf_hub_group: np.ndarray  # int64: each such leaf's hub group
    leaf_dofs: np.ndarray     # int64 (n_leaves, r): each one's contact DOFs (global; padded with -1)
    leaf_local: np.ndarray    # int64 (n_leaves, r): their positions in the leaf vector
    leaf_counts: np.ndarray   # int64 (n_leaves,)
    leaf_inverse: np.ndarray  # (n_leaves, r, r): A_LL⁻¹ on the contact DOFs
    hub_gain: np.ndarray      # (n_leaves, n_harm, 6S, r): B_h A_LL⁻¹ on the contact DOFs' columns
    core_dofs: np.ndarray     # int64 (n_h + k,): global DOFs of every hub DOF, then of the contact DOFs in the core
    core_inverse: np.ndarray  # (n_h + k, n_h + k): base⁻¹ on them
    core_hub_columns: np.ndarray  # (n_h + k, n_h): the rows of base⁻¹E on them
    core_columns: np.ndarray  # (n_h + k, n_c): base⁻¹'s columns of them over the whole core, each zero off its block
    column_span: np.ndarray   # int64 (n_h + k, 2): the block of the core each column lies in
    dof_runs: np.ndarray      # int64 (n_runs, 2): dofs as runs of consecutive DOFs [first, last)

    def arrays(self) -> tuple:
        return (self.dofs, self.leaves, self.leaf_hub_group, self.leaf_dofs, self.leaf_local, self.leaf_counts,
                self.leaf_inverse, self.hub_gain, self.core_dofs, self.core_inverse, self.core_hub_columns,
                self.core_columns, self.column_span, self.dof_runs)


def contact_set(solver: HubLeafSolver, dofs: np.ndarray) -> ContactSet:
    """What a solve restricted to ``dofs`` (global indices: where g may be nonzero, where x is wanted) needs."""
    dofs = np.unique(np.asarray(dofs, dtype=np.int64))
    n_l, n_h, n_harm = solver.leaf.size, solver.hub.size, solver.harmonics.size
    leaf_of = np.full(solver.core.size + n_l, -1)
    place = np.full(solver.core.size + n_l, -1)
    for b in range(solver.leaf_start.size - 1):
        leaf_of[solver.leaf[solver.leaf_start[b]:solver.leaf_start[b + 1]]] = b
    place[solver.leaf] = np.arange(n_l)
    leaves = np.unique(leaf_of[dofs][leaf_of[dofs] >= 0]).astype(np.int64)
    groups = np.searchsorted(solver.leaf_groups, solver.leaf_start[leaves], side="right") - 1
    members = [dofs[leaf_of[dofs] == b] for b in leaves]
    r = max((m.size for m in members), default=1)
    leaf_dofs = np.full((leaves.size, r), -1, dtype=np.int64)
    leaf_local = np.zeros((leaves.size, r), dtype=np.int64)
    inverse = np.zeros((leaves.size, r, r))
    gain = np.zeros((leaves.size, n_harm, n_h, r))
    for a, (b, m) in enumerate(zip(leaves, members)):
        first, last = solver.leaf_start[b], solver.leaf_start[b + 1]
        local = place[m] - first
        block = solver.leaf_inverse[b, :last - first, :last - first]
        leaf_dofs[a, :m.size], leaf_local[a, :m.size] = m, place[m]
        inverse[a, :m.size, :m.size] = block[np.ix_(local, local)]
        gain[a, :, :, :m.size] = solver.coupling_hl[:, :, first:last] @ block[:, local]
    in_core = np.isin(solver.core, dofs) & ~np.isin(np.arange(solver.core.size), solver.hub)
    positions = np.concatenate([solver.hub, np.flatnonzero(in_core)]).astype(np.int64)
    columns, unit = np.zeros((solver.core.size, positions.size)), np.zeros(solver.core.size)
    for k, p in enumerate(positions):
        unit[:] = 0.0
        unit[p] = 1.0
        core_solve(solver.base_band, unit, columns[:, k])
    blocks = solver.base_band[6]
    block_of = np.searchsorted(blocks, positions, side="right") - 1
    breaks = np.flatnonzero(np.diff(dofs) != 1) + 1
    runs = np.stack([dofs[np.r_[0, breaks]], dofs[np.r_[breaks - 1, dofs.size - 1]] + 1], axis=1) if dofs.size else \
        np.zeros((0, 2))
    return ContactSet(dofs=dofs, leaves=leaves, leaf_hub_group=groups.astype(np.int64), leaf_dofs=leaf_dofs,
                      leaf_local=leaf_local, leaf_counts=np.array([m.size for m in members], dtype=np.int64),
                      leaf_inverse=inverse, hub_gain=gain, core_dofs=solver.core[positions],
                      core_inverse=np.ascontiguousarray(columns[positions]),
                      core_hub_columns=np.ascontiguousarray(solver.hub_columns[:, positions].T),
                      core_columns=np.ascontiguousarray(columns.T),
                      column_span=np.stack([blocks[block_of], blocks[block_of + 1]], axis=1).astype(np.int64),
                      dof_runs=runs.astype(np.int64))


def contact_workspace(contact: ContactSet) -> tuple:
    k, r = contact.core_dofs.size, contact.leaf_dofs.shape[1]
    return np.zeros(k), np.zeros(k), np.zeros(r), np.zeros((contact.leaves.size, r))


@njit(cache=True, fastmath=FAST, inline="always", **NO_REFCOUNT)
def solve_on_contact(rhs: np.ndarray, x: np.ndarray, arrays: tuple, work: tuple, contact: tuple,
                     contact_work: tuple) -> None:
    """x = A(θ)⁻¹ rhs on the contact DOFs for an rhs zero off them (x elsewhere is left as it was)."""
    (core, leaf, hub, hub_groups, leaf_groups, leaf_start, leaf_inverse, harmonics, coupling_hl, leaf_coupling,
     delta_series, active, coupled, series_harmonics, base_band, hub_columns, woodbury_series, hub_span) = arrays
    w_theta, delta, lu, pivot = work[1], work[2], work[3], work[4]
    s, x_hub = work[8], work[10]
    (_, leaves, leaf_hub_group, leaf_dofs, leaf_local, leaf_counts, inverse, hub_gain, core_dofs, core_inverse,
     core_hub_columns, _, _, _) = contact
    r_c, x_c, g_r, y = contact_work
    n_h, k = hub.size, core_dofs.size
    basis = work[11]      # factor_at's trigonometric functions: the first five are the harmonic basis
    for i in range(k):
        r_c[i] = rhs[core_dofs[i]]
    # each contact leaf on its contact DOFs: y = A_LL⁻¹ g, and the hub's share −B(θ) A_LL⁻¹ g; none from a leaf
    # that g does not load (a blade that does not touch: most of them, at most steps in contact)
    for a in range(leaves.size):
        g, m = leaf_hub_group[a], leaf_counts[a]
        loaded = False
        for c in range(m):
            g_r[c] = rhs[leaf_dofs[a, c]]
            loaded = loaded or g_r[c] != 0.0
        block, y_a, g_m = inverse[a], y[a], g_r[:m]
        if not loaded:
            for row in range(m):
                y_a[row] = 0.0
            continue
        for row in range(m):
            values = block[row, :m]
            acc = 0.0
            for c in range(m):
                acc += values[c] * g_m[c]
            y_a[row] = acc
        for h in range(harmonics.size):
            bh = basis[harmonics[h]]
            for i in range(hub_groups[g], hub_groups[g + 1]):
                if active[h, i] == 0:
                    continue
                values = hub_gain[a, h, i, :m]
                acc = 0.0
                for c in range(m):
                    acc += values[c] * g_m[c]
                r_c[i] -= bh * acc
    dense_matvec(core_inverse, r_c, x_c, k, k)
    for j in range(n_h):
        x_hub[j] = x_c[j]
    woodbury_weights(delta, lu, pivot, hub_groups, x_hub, s)
    for i in range(k):
        row = core_hub_columns[i]
        acc = 0.0
        for j in range(n_h):
            acc += row[j] * s[j]
        x_c[i] -= acc
        x[core_dofs[i]] = x_c[i]
    # the leaves' contact DOFs: y − W(θ) x_H
    for a in range(leaves.size):
        g, m = leaf_hub_group[a], leaf_counts[a]
        y_a = y[a]
        for j in range(hub_groups[g], hub_groups[g + 1]):
            if coupled[j] == 0:
                continue
            xj, w_row = x_c[j], w_theta[j]
            for c in range(m):
                y_a[c] -= w_row[leaf_local[a, c]] * xj
        for c in range(m):
            x[leaf_dofs[a, c]] = y_a[c]


@njit(cache=True, fastmath=FAST, **NO_REFCOUNT)
def solve_settled(rhs: np.ndarray, x: np.ndarray, arrays: tuple, work: tuple, contact: tuple,
                  contact_work: tuple) -> None:
    """x = A(θ)⁻¹ rhs on every DOF for an rhs zero off the contact DOFs (the settled contact force), as
    :func:`bladerub.solvers.timestep.hub_solve.solve` gives it, with the core's part taken from base⁻¹'s columns of the
    hubs and the contact DOFs in the core instead of a solve with the whole core (which a long shaft's banded
    block makes a chain of substitutions)."""
    hub, hub_groups = arrays[2], arrays[3]
    delta, lu, pivot, x_core, s, x_hub = work[2], work[3], work[4], work[7], work[8], work[10]
    core_dofs, core_inverse, core_columns, column_span = contact[8], contact[9], contact[11], contact[12]
    r_c = contact_work[0]
    n_h, k = hub.size, core_dofs.size
    leaf_solves(rhs, arrays, work)
    hub_coupling_into(arrays, work, x_hub)
    # the condensed core's right-hand side on its few nonzeros: rhs there, less B(θ) A_LL⁻¹ r_L on the hubs
    for j in range(k):
        r_c[j] = rhs[core_dofs[j]]
    for j in range(n_h):
        r_c[j] -= x_hub[j]
    # base⁻¹ r on the hubs, Woodbury's weights, then base⁻¹ (r − E s) over the core, column by column
    for i in range(n_h):
        row = core_inverse[i]
        acc = 0.0
        for j in range(k):
            acc += row[j] * r_c[j]
        x_hub[i] = acc
    woodbury_weights(delta, lu, pivot, hub_groups, x_hub, s)
    for j in range(n_h):
        r_c[j] -= s[j]
    x_core[:] = 0.0
    for j in range(k):
        lo, hi, weight = column_span[j, 0], column_span[j, 1], r_c[j]
        column, part = core_columns[j, lo:hi], x_core[lo:hi]
        for i in range(hi - lo):
            part[i] += column[i] * weight
    leaves_back(x, arrays, work)
