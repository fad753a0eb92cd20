"""Fast solution of A(θ) x = r for angle-periodic matrices whose variation meets at a few DOFs.

A(θ) = Σ_h b_h(θ) A_h on the basis b = (1, cos θ, sin θ, cos 2θ, sin 2θ). The solver needs this
structure, and checks it:

- a few small sets of *hub* DOFs (each bladed disk's node, six DOFs each) where the θ-dependent
  terms of the core meet, each hub's terms among its own DOFs;
- *leaves* (blades), each with a constant block of its own, coupled to the rest only through
  its own hub, and to that hub by θ-dependent blocks;
- a constant *core* (shaft, casings, and the hubs themselves up to their θ-dependent parts).

Eliminating the leaves gives a core matrix that differs from a constant one only in its hub
blocks: S(θ) = base + E Δ(θ) Eᵀ, with E the columns of all the hub DOFs and Δ a block-diagonal
harmonic polynomial, one 6 × 6 block per hub. So everything large is factorised once, and each
angle costs one factorisation of the 6S × 6S matrix I + Δ Eᵀbase⁻¹E of S hubs (Woodbury's
identity; the shaft couples the hubs, so that matrix is full; Δ and that matrix are trigonometric
polynomials in θ whose terms are precomputed). The base (shaft and casings) falls into uncoupled
banded blocks (the shaft's lateral, axial and torsional DOFs, each casing's): a long block is
solved block tridiagonal or as a band (LAPACK's dgbtrf, partial pivoting), so that a solve with it
costs in proportion to the shaft's length, not to its square; a short one is inverted, where the
dense product runs faster than the substitutions (see :func:`band_lu`). The leaf condensation
B(θ) A_LL⁻¹ C(θ) is a product of two harmonic series; its terms B_h A_LL⁻¹ C_k are precomputed,
and the products that form and apply it run over each hub's own leaves only.

The numbers a solve works with are plain arrays in a tuple (:meth:`HubLeafSolver.arrays`) so that
compiled step loops can call :func:`factor_at` and :func:`solve` directly. Like the step loop's other
kernels, these two allocate nothing and are compiled without numba's reference counting
(``jit.NO_REFCOUNT``; see :func:`bladerub.solvers.timestep.fast_newmark.advance`).

Why one module: the structure check, the factorisation made once and the per-angle Woodbury solve
share the same block layout (hub offsets, leaf ranges, the band); the compiled solve reads the
arrays the factorisation writes, so the two are kept side by side.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...jit import NO_REFCOUNT, njit
from ..dense_kernels import FAST, band_lu, core_solve, coupled_blocks, dense_matvec, lu_factor_in_place, lu_solve_in_place




class StructureError(ValueError):
    """The matrices do not have the hub-and-leaves structure this solver needs."""


@dataclass(frozen=True)
class HubLeafSolver:
    core: np.ndarray        # int64 (n_c,): global indices of the core DOFs
    leaf: np.ndarray        # int64 (n_l,): global indices of all leaf DOFs, leaf by leaf
    hub: np.ndarray         # int64 (n_h,): positions of the hub DOFs inside the core vector, hub by hub
    hub_groups: np.ndarray  # int64 (n_hubs + 1,): where each hub starts inside the hub vector
    leaf_groups: np.ndarray  # int64 (n_hubs + 1,): where each hub's leaves start inside the leaf vector
    leaf_start: np.ndarray  # int64 (n_leaves + 1,): where each leaf starts inside the leaf vector
    leaf_inverse: np.ndarray  # (n_leaves, m, m): each leaf block's inverse, zero-padded to the largest
    harmonics: np.ndarray   # int64: the harmonics h whose coupling blocks B_h, C_h are not zero
    coupling_hl: np.ndarray  # (n_harm, n_h, n_l): B_h = A_h[hub, leaf]
    leaf_coupling: np.ndarray  # (n_harm, n_h, n_l): W_hᵀ, W_h = A_LL⁻¹ C_h, C_h = A_h[leaf, hub]
    # Δ(θ) = Σ_m e_m(θ) delta_series[m], a trigonometric polynomial: the hub block's own series b_h (with
    # P_00 added to h = 0, as the base holds the constant hub) less P_hk = B_h A_LL⁻¹ C_k times b_h b_k,
    # the products expanded on e = (1, cos θ, sin θ, …, cos 4θ, sin 4θ); only the terms that are not zero
    delta_series: np.ndarray  # (n_terms, n_h²): each term's matrix, row by row
    # which of harmonic a's coupling rows of hub DOF i (B_h or W_h) are not zero
    active: np.ndarray      # int64 (n_harm, n_h)
    coupled: np.ndarray     # int64 (n_h,): hub DOFs with some coupling to the leaves
    series_harmonics: np.ndarray  # int64 (n_terms,): each term's function e_m
    base_band: tuple          # the constant condensed core matrix's band LU or inverse (see band_lu)
    hub_columns: np.ndarray   # (n_h, n_c): base⁻¹ E, column by column
    woodbury_series: np.ndarray  # (n_terms, n_h²): delta_series[m] Eᵀ base⁻¹ E, so that I + Δ Eᵀbase⁻¹E is a sum
    hub_span: np.ndarray      # int64 (n_h, 2): the block of the core each hub DOF's column of base⁻¹E lies in

    def arrays(self) -> tuple:
        return (self.core, self.leaf, self.hub, self.hub_groups, self.leaf_groups, self.leaf_start,
                self.leaf_inverse, self.harmonics, self.coupling_hl, self.leaf_coupling, self.delta_series,
                self.active, self.coupled, self.series_harmonics, self.base_band, self.hub_columns,
                self.woodbury_series, self.hub_span)


def hub_leaf_solver(matrix_h: np.ndarray, hubs: list[np.ndarray], leaves: list[list[np.ndarray]]) -> HubLeafSolver:
    """Precompute the solver for A(θ) = Σ b_h(θ) matrix_h[h]; raises StructureError if it does not apply.

    ``hubs``: each hub's DOFs; ``leaves[k]``: the DOFs of each leaf on hub k.
    """
    n = matrix_h.shape[1]
    hubs = [np.asarray(h, dtype=np.int64) for h in hubs]
    if len(leaves) != len(hubs):
        raise StructureError(f"{len(leaves)} lists of leaves for {len(hubs)} hubs")
    per_hub = [[np.asarray(leaf, dtype=np.int64) for leaf in group] for group in leaves]
    leaves = [leaf for group in per_hub for leaf in group]
    hub = np.concatenate(hubs) if hubs else np.zeros(0, dtype=np.int64)
    leaf = np.concatenate(leaves) if leaves else np.zeros(0, dtype=np.int64)
    in_leaf = np.zeros(n, dtype=bool)
    in_leaf[leaf] = True
    if (in_leaf[hub].any() or len(set(leaf.tolist())) != leaf.size or len(set(hub.tolist())) != hub.size):
        raise StructureError("the hubs and the leaves must be disjoint and must not overlap")
    core = np.flatnonzero(~in_leaf)

    # which hub each DOF belongs to, or carries leaves of (-1: neither)
    group_of = np.full(n, -1)
    allowed = np.zeros((n, n), dtype=bool)
    for k, (h, group) in enumerate(zip(hubs, per_hub)):
        group_of[h] = k
        mine = np.concatenate([h, *group])
        allowed[np.ix_(h, mine)] = True
        allowed[np.ix_(mine, h)] = True
        for l in group:
            group_of[l] = k
    if np.any(matrix_h[1:][:, ~allowed] != 0.0):
        raise StructureError("θ-dependent terms outside the hubs and their couplings to their own leaves")
    constant = matrix_h[0]
    owner = np.full(n, -1)
    for i, l in enumerate(leaves):
        owner[l] = i
    is_hub = np.zeros(n, dtype=bool)
    is_hub[hub] = True
    rows, cols = np.nonzero(constant)
    leaf_rows, leaf_cols = owner[rows] >= 0, owner[cols] >= 0
    # a leaf touches only itself and its own hub
    own_hub_col = is_hub[cols] & (group_of[cols] == group_of[rows])
    own_hub_row = is_hub[rows] & (group_of[rows] == group_of[cols])
    bad = leaf_rows & (owner[cols] != owner[rows]) & ~own_hub_col
    bad |= ~leaf_rows & leaf_cols & ~own_hub_row
    if bad.any():
        raise StructureError("a leaf is coupled to something other than itself and its hub")

    hub_groups = np.concatenate([[0], np.cumsum([h.size for h in hubs])]).astype(np.int64)
    leaf_groups = np.concatenate([[0], np.cumsum([sum(l.size for l in g) for g in per_hub])]).astype(np.int64)
    leaf_start = np.concatenate([[0], np.cumsum([l.size for l in leaves])]).astype(np.int64)
    inverses = [np.linalg.inv(constant[np.ix_(l, l)]) for l in leaves]
    m = max((x.shape[0] for x in inverses), default=0)
    leaf_inverse = np.zeros((len(inverses), m, m))
    for i, x in enumerate(inverses):
        leaf_inverse[i, :x.shape[0], :x.shape[0]] = x

    def apply_leaf_inverse(x):
        out = np.empty_like(x)
        for i, inv in enumerate(inverses):
            out[leaf_start[i]:leaf_start[i + 1]] = inv @ x[leaf_start[i]:leaf_start[i + 1]]
        return out

    b_all = matrix_h[:, hub][:, :, leaf]
    c_all = matrix_h[:, leaf][:, :, hub]
    harmonics = np.array([h for h in range(matrix_h.shape[0])
                          if h == 0 or np.any(b_all[h] != 0.0) or np.any(c_all[h] != 0.0)], dtype=np.int64)
    coupling_hl = np.ascontiguousarray(b_all[harmonics])
    leaf_coupling = np.ascontiguousarray(np.stack([apply_leaf_inverse(c_all[h]) for h in harmonics]))
    condensed = np.einsum("hil,klj->hkij", coupling_hl, leaf_coupling)

    hub_core = np.searchsorted(core, hub)
    base = constant[np.ix_(core, core)].copy()
    base[np.ix_(hub_core, hub_core)] -= condensed[0, 0]
    # the core reordered block by block, so that its solve skips the zero blocks of its inverse
    order, blocks = coupled_blocks(base)
    core, base = core[order], base[np.ix_(order, order)]
    hub_core = np.argsort(order)[hub_core]
    block_of = np.searchsorted(blocks, hub_core, side="right") - 1
    hub_span = np.stack([blocks[block_of], blocks[block_of + 1]], axis=1).astype(np.int64)
    hub_terms = matrix_h[:, hub][:, :, hub].copy()
    hub_terms[0] = condensed[0, 0]       # the constant hub part already sits in the base
    series = np.zeros((SERIES, hub.size, hub.size))
    series[:5] = hub_terms
    for a, h in enumerate(harmonics):
        for c, k in enumerate(harmonics):
            series -= _product_series(h, k)[:, None, None] * condensed[a, c]
    kept = np.flatnonzero(np.any(series != 0.0, axis=(1, 2)))
    hub_columns = np.ascontiguousarray(np.linalg.solve(base, np.eye(core.size)[:, hub_core]).T)
    hub_block = hub_columns[:, hub_core].T        # Eᵀ base⁻¹ E
    active = (np.any(coupling_hl != 0.0, axis=2) | np.any(leaf_coupling != 0.0, axis=1)).astype(np.int64)
    return HubLeafSolver(core=core, leaf=leaf, hub=hub_core.astype(np.int64), hub_groups=hub_groups,
                         leaf_groups=leaf_groups, leaf_start=leaf_start,
                         leaf_inverse=leaf_inverse, harmonics=harmonics, coupling_hl=coupling_hl,
                         leaf_coupling=np.ascontiguousarray(leaf_coupling.transpose(0, 2, 1)),
                         delta_series=np.ascontiguousarray(series[kept].reshape(kept.size, -1)), active=active,
                         coupled=active.any(axis=0).astype(np.int64), series_harmonics=kept.astype(np.int64),
                         base_band=band_lu(base, blocks), hub_columns=hub_columns,
                         woodbury_series=np.ascontiguousarray((series[kept] @ hub_block).reshape(kept.size, -1)),
                         hub_span=hub_span)


# e = (1, cos θ, sin θ, cos 2θ, sin 2θ, cos 3θ, sin 3θ, cos 4θ, sin 4θ): the products of two harmonics of the
# basis b (its first five) expand on these
SERIES = 9


def _product_series(i: int, j: int) -> np.ndarray:
    """b_i b_j on e: cos a cos b = (cos(a−b) + cos(a+b))/2, sin a sin b = (cos(a−b) − cos(a+b))/2,
    sin a cos b = (sin(a+b) + sin(a−b))/2 (the constant as cos 0)."""
    out = np.zeros(SERIES)

    def add(kind: str, k: int, weight: float) -> None:
        if kind == "sin" and k < 0:
            k, weight = -k, -weight
        k = abs(k)
        if k == 0:
            if kind == "cos":
                out[0] += weight
            return
        out[2 * k - 1 if kind == "cos" else 2 * k] += weight

    (ki, fi), (kj, fj) = _harmonic(i), _harmonic(j)
    if ki == kj == "cos":
        add("cos", fi - fj, 0.5), add("cos", fi + fj, 0.5)
    elif ki == kj == "sin":
        add("cos", fi - fj, 0.5), add("cos", fi + fj, -0.5)
    elif ki == "sin":
        add("sin", fi + fj, 0.5), add("sin", fi - fj, 0.5)
    else:
        add("sin", fi + fj, 0.5), add("sin", fj - fi, 0.5)
    return out


def _harmonic(i: int) -> tuple[str, int]:
    """(cos or sin, k) of basis function b_i = 1, cos θ, sin θ, cos 2θ, sin 2θ."""
    return ("cos", 0) if i == 0 else ("cos" if i % 2 else "sin", (i + 1) // 2)


@njit(cache=True)
def harmonic_basis_into(theta: float, out: np.ndarray) -> None:
    out[0] = 1.0
    out[1], out[2] = np.cos(theta), np.sin(theta)
    out[3], out[4] = np.cos(2.0 * theta), np.sin(2.0 * theta)


def workspace(solver: HubLeafSolver) -> tuple:
    """Scratch arrays for factor_at and solve."""
    n_h, n_l, n_c = solver.hub.size, solver.leaf.size, solver.core.size
    return (np.zeros((n_h, n_l)), np.zeros((n_h, n_l)), np.zeros((n_h, n_h)), np.zeros((n_h, n_h)),
            np.zeros(n_h, dtype=np.int64), np.zeros(n_c), np.zeros(n_l), np.zeros(n_c), np.zeros(n_h), np.zeros(n_l),
            np.zeros(n_h), np.zeros(SERIES))


@njit(cache=True, fastmath=FAST, inline="always", **NO_REFCOUNT)
def factor_at(basis: np.ndarray, arrays: tuple, work: tuple) -> None:
    """Form the angle's hub-leaf couplings and factorise the Woodbury matrix I + Δ Eᵀbase⁻¹E (6S × 6S)."""
    (core, leaf, hub, hub_groups, leaf_groups, leaf_start, leaf_inverse, harmonics, coupling_hl, leaf_coupling,
     delta_series, active, coupled, series_harmonics, base_band, hub_columns, woodbury_series, hub_span) = arrays
    b_theta, w_theta, delta, lu, pivot = work[0], work[1], work[2], work[3], work[4]
    n_h = b_theta.shape[0]
    n_harm = harmonics.size
    # Each hub's rows of B(θ), W(θ)ᵀ and Δ(θ) hold its own leaves and DOFs only; the entries
    # outside these blocks, and the rows of hub DOFs the leaves do not couple to, are zero from
    # the workspace on. (Inner loops run over contiguous rows, which the compiler vectorises: B's and W's rows
    # apart, each row's first harmonic written and the others added, took 0.14 -> 0.11 µs on case 4; the same sums.)
    for g in range(hub_groups.size - 1):
        first, last = leaf_groups[g], leaf_groups[g + 1]
        for i in range(hub_groups[g], hub_groups[g + 1]):
            if coupled[i] == 0:
                continue
            for rows, couplings in ((b_theta, coupling_hl), (w_theta, leaf_coupling)):
                row, started = rows[i, first:last], False
                for a in range(n_harm):
                    if active[a, i] == 0:
                        continue
                    bh, terms = basis[harmonics[a]], couplings[a, i, first:last]
                    if started:
                        for l in range(last - first):
                            row[l] += bh * terms[l]
                    else:
                        for l in range(last - first):
                            row[l] = bh * terms[l]
                        started = True
    # Δ(θ) and I + Δ Eᵀbase⁻¹E as sums of their precomputed trigonometric terms
    series = work[11]
    for h in range(5):
        series[h] = basis[h]
    c1, s1, c2, s2 = basis[1], basis[2], basis[3], basis[4]
    series[5], series[6] = c2 * c1 - s2 * s1, s2 * c1 + c2 * s1
    series[7], series[8] = c2 * c2 - s2 * s2, 2.0 * s2 * c2
    flat_delta, flat_lu = delta.reshape(n_h * n_h), lu.reshape(n_h * n_h)
    flat_delta[:] = 0.0
    flat_lu[:] = 0.0
    for m in range(series_harmonics.size):
        e = series[series_harmonics[m]]
        d_term, w_term = delta_series[m], woodbury_series[m]
        for p in range(n_h * n_h):
            flat_delta[p] += e * d_term[p]
            flat_lu[p] += e * w_term[p]
    for i in range(n_h):
        lu[i, i] += 1.0
    lu_factor_in_place(lu, pivot, n_h)


@njit(cache=True, fastmath=FAST, inline="always")
def woodbury_weights(delta, lu, pivot, hub_groups, x_hub, s):
    """s = (I + Δ Eᵀbase⁻¹E)⁻¹ Δ x_hub, the weights of the hub columns that Woodbury's identity takes off."""
    n_h = s.size
    for g in range(hub_groups.size - 1):
        lo, hi = hub_groups[g], hub_groups[g + 1]
        for i in range(lo, hi):
            acc = 0.0
            for j in range(lo, hi):
                acc += delta[i, j] * x_hub[j]
            s[i] = acc
    lu_solve_in_place(lu, pivot, s, n_h)


@njit(cache=True, fastmath=FAST, **NO_REFCOUNT)
def solve(rhs: np.ndarray, x: np.ndarray, arrays: tuple, work: tuple) -> None:
    """x = A(θ)⁻¹ rhs for the angle of the last factor_at."""
    leaf_solves(rhs, arrays, work)
    _solve_condensed(rhs, work[10], False, x, arrays, work)


@njit(cache=True, fastmath=FAST, inline="always")
def leaf_solves(rhs, arrays, work):
    """y = A_LL⁻¹ r_L into work[6], r_L gathered from the global ``rhs``."""
    leaf, leaf_start, leaf_inverse = arrays[1], arrays[5], arrays[6]
    y, r_leaf = work[6], work[9]
    # (loops index from 0 over slices: no wrap-around checks, so the compiler vectorises them)
    for l in range(leaf.size):
        r_leaf[l] = rhs[leaf[l]]
    # leaves alone: y = A_LL⁻¹ r_L, block by block (zero for a leaf that r does not load: the contact force's
    # solves load the touching blades only)
    for b in range(leaf_start.size - 1):
        first, m = leaf_start[b], leaf_start[b + 1] - leaf_start[b]
        r_b, y_b = r_leaf[first:first + m], y[first:first + m]
        loaded = False
        for l in range(m):
            loaded = loaded or r_b[l] != 0.0
        if loaded:
            dense_matvec(leaf_inverse[b], r_b, y_b, m, m)
        else:
            y_b[:] = 0.0


@njit(cache=True, fastmath=FAST, inline="always", **NO_REFCOUNT)
def solve_from_leaves(hub_load: np.ndarray, x: np.ndarray, arrays: tuple, work: tuple) -> None:
    """x = A(θ)⁻¹ r as :func:`solve`, given r on the core DOFs in the core's order in ``work[5]`` (plus ``hub_load`` on
    the hub DOFs: a SparseHarmonicResidual whose order is the solver's ``core`` writes it there) and A_LL⁻¹ r_L in
    ``work[6]`` (the leaf vector's order: :func:`bladerub.solvers.timestep.leaf_residual.leaf_residual_into`)."""
    _solve_condensed(work[5], hub_load, True, x, arrays, work)


@njit(cache=True, fastmath=FAST, inline="always")
def _solve_condensed(rhs, hub_load, loaded, x, arrays, work):
    """x = A(θ)⁻¹ r from r's core DOFs and y = A_LL⁻¹ r_L (work[6]): the hub and core, then the leaves. Where
    ``loaded``, r's core rows are already in the core's order in work[5] (``rhs``), plus hub_load on the hub DOFs;
    else they are gathered from the global ``rhs``."""
    (core, leaf, hub, hub_groups, leaf_groups, leaf_start, leaf_inverse, harmonics, coupling_hl, leaf_coupling,
     delta_series, active, coupled, series_harmonics, base_band, hub_columns, woodbury_series, hub_span) = arrays
    b_theta, w_theta, delta, lu, pivot, r_core, y, x_core, s = work[:9]
    # A helper called as a function cost case 4 about a quarter of its steps per second (90k against
    # 118k steps/s), so the products are written out or go through dense_matvec, which numba inlines
    # (measured: the same steps per second as written out).
    n_h = hub.size
    x_hub = work[10]
    if not loaded:
        for i in range(core.size):
            r_core[i] = rhs[core[i]]
    hub_coupling_into(arrays, work, x_hub)
    for i in range(n_h):
        r_core[hub[i]] -= x_hub[i]
        if loaded:
            r_core[hub[i]] += hub_load[i]
    # the condensed core: base⁻¹, then Woodbury's correction on the hub
    core_solve(base_band, r_core, x_core)
    for j in range(n_h):
        x_hub[j] = x_core[hub[j]]
    woodbury_weights(delta, lu, pivot, hub_groups, x_hub, s)
    for j in range(n_h):
        lo, hi, sj = hub_span[j, 0], hub_span[j, 1], s[j]
        column, part = hub_columns[j, lo:hi], x_core[lo:hi]
        for i in range(hi - lo):
            part[i] -= column[i] * sj
    leaves_back(x, arrays, work)


@njit(cache=True, fastmath=FAST, inline="always")
def hub_coupling_into(arrays, work, out):
    """out = B(θ) y on the hub DOFs (zero on those the leaves do not couple to), y = work[6]."""
    hub_groups, leaf_groups, coupled = arrays[3], arrays[4], arrays[12]
    b_theta, y = work[0], work[6]
    for g in range(hub_groups.size - 1):
        first, last = leaf_groups[g], leaf_groups[g + 1]
        y_g = y[first:last]
        for i in range(hub_groups[g], hub_groups[g + 1]):
            acc = 0.0
            if coupled[i] != 0:
                row = b_theta[i, first:last]
                for l in range(last - first):
                    acc += row[l] * y_g[l]
            out[i] = acc


@njit(cache=True, fastmath=FAST, inline="always")
def leaves_back(x, arrays, work):
    """x from the core's solution x_core = work[7] and y = work[6]: the core's DOFs, then x_L = y − W(θ) x_H."""
    core, leaf, hub, hub_groups, leaf_groups, coupled = arrays[0], arrays[1], arrays[2], arrays[3], arrays[4], arrays[12]
    w_theta, y, x_core, x_hub = work[1], work[6], work[7], work[10]
    for i in range(core.size):
        x[core[i]] = x_core[i]
    for j in range(hub.size):
        x_hub[j] = x_core[hub[j]]
    # W(θ)ᵀ stored row by row
    for g in range(hub_groups.size - 1):
        first, last = leaf_groups[g], leaf_groups[g + 1]
        y_g = y[first:last]
        for j in range(hub_groups[g], hub_groups[g + 1]):
            if coupled[j] == 0:
                continue
            row, xj = w_theta[j, first:last], x_hub[j]
            for l in range(last - first):
                y_g[l] -= row[l] * xj
    for l in range(leaf.size):
        x[leaf[l]] = y[l]
