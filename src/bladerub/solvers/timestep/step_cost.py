"""Flops and bytes of the compiled Newmark step, counted from the structures its kernels run over.

The counts follow the loops of :mod:`bladerub.solvers.timestep.fast_newmark` and :mod:`bladerub.solvers.timestep.hub_solve`
(a multiply-add is two flops; a division, square root, sine or cosine one) over the arrays they
actually traverse, zeros filled into dense blocks included. Bytes are those of the matrix data
and index arrays read, 8 each (the vectors stay in registers or L1). A step's count mixes the
fixed work (predictor, residual, hub block, first solve) with the contact work, which depends on
how often and how long the blades touch: :func:`step_cost` takes those from the loop's counters
(the ``stats`` counters of :func:`~bladerub.solvers.timestep.fast_newmark.advance`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .decimation import pending_rows
from .fast_newmark import (CONTACT_SOLVES, CONTACT_STEPS, ITERATIONS, NEWTON_ITERATIONS, NEWTON_STEPS, RECORDED_STEPS,
                          RUB_CALLS, SETTLED_SOLVES, SOLVES, STEPS, TOUCHING_BLADES)


@dataclass(frozen=True)
class Cost:
    """Flops and bytes of some kernels, with the length of the inner loops each flop runs in."""

    flops: float
    bytes: float
    lengths: tuple = ()   # (flops, inner loop length) pairs: what a ceiling at each length's speed needs

    @classmethod
    def of(cls, flops: float, bytes_: float, length: float) -> "Cost":
        return cls(flops, bytes_, ((flops, length),))

    def __add__(self, other: "Cost") -> "Cost":
        return Cost(self.flops + other.flops, self.bytes + other.bytes, self.lengths + other.lengths)

    def __mul__(self, k: float) -> "Cost":
        return Cost(self.flops * k, self.bytes * k, tuple((f * k, m) for f, m in self.lengths))

    __rmul__ = __mul__


def _weighted_mean(lengths: np.ndarray) -> float:
    """The mean loop length a flop runs in, for loops of these lengths."""
    return float(np.sum(lengths**2) / np.sum(lengths)) if lengths.size else 1.0


def residual_cost(residual) -> Cost:
    """f − D v − K q: two multiply-adds per value of the row and column segments, three flops per segment
    (four per column segment), three per force entry; a strip's three flops a value (the weight taken each time)
    in loops over its rows."""
    rows, widths = residual.strip[4].astype(float), 2.0 * residual.strip[5].astype(float)
    strip_values = float(np.sum(rows * widths))
    strips = Cost.of(3.0 * strip_values + 2.0 * rows.size, 8.0 * strip_values + 56.0 * rows.size,
                     _weighted_mean(rows))
    lengths = residual.length.astype(float)
    values = float(lengths.sum())
    column_lengths = residual.column[4].astype(float)
    column_values = float(column_lengths.sum())
    forces = residual.force[2].size
    return (Cost.of(4.0 * values + 3.0 * lengths.size, 16.0 * values + 48.0 * lengths.size, _weighted_mean(lengths))
            + Cost.of(4.0 * column_values + 4.0 * column_lengths.size, 16.0 * column_values + 48.0 * column_lengths.size,
                      _weighted_mean(column_lengths))
            + Cost.of(3.0 * forces, 32.0 * forces, 1.0) + strips)


def leaf_residual_cost(leaf_residual) -> Cost:
    """The leaves' rows through A_LL⁻¹ (:mod:`bladerub.solvers.timestep.leaf_residual`): each block's m rows of 2m values
    (padded ones included; a batch of alike leaves reads its shared block once), each hub column's two values a leaf
    row, each force's one; the (v, q) gather."""
    n_blocks, m = leaf_residual.block_term.size, leaf_residual.blocks.shape[1]
    sizes = np.diff(leaf_residual.leaf_start)[leaf_residual.block_leaf].astype(float)
    block_values = float(np.sum(2.0 * sizes * sizes))
    read_values = float(np.sum((2.0 * sizes * sizes)[leaf_residual.block_batch > 0]))
    spans = np.diff(leaf_residual.column_span, axis=1).ravel().astype(float)
    n_l = float(leaf_residual.leaf.size)
    forces = float(leaf_residual.forces.shape[0]) * n_l
    hub_spans = 2.0 * np.diff(leaf_residual.hub_span, axis=1).ravel().astype(float)
    return (Cost.of(2.0 * block_values + 3.0 * float(sizes.sum()), 8.0 * read_values, 2.0 * m if n_blocks else 1.0)
            + Cost.of(4.0 * float(spans.sum()), 16.0 * float(spans.sum()), _weighted_mean(spans))
            + Cost.of(2.0 * forces, 8.0 * forces, max(n_l, 1.0)) + Cost.of(0.0, 8.0 * n_l, max(n_l, 1.0))
            + Cost.of(2.0 * float(hub_spans.sum()) + 3.0 * hub_spans.size, 8.0 * float(hub_spans.sum()),
                      _weighted_mean(hub_spans)))


def core_residual_cost(core_residual) -> Cost:
    """The core's rows through base⁻¹ (:mod:`bladerub.solvers.timestep.core_residual`): each block of P_p's values, each
    force's n_c, six flops a θ-dependent hub entry; the (v, q) gather."""
    rows = np.diff(core_residual.block_rows, axis=1).ravel().astype(float)
    columns = np.diff(core_residual.block_columns, axis=1).ravel().astype(float)
    values = float(np.sum(rows * columns))
    n_c = core_residual.interleaved.size / 2.0
    forces = float(core_residual.forces.shape[0]) * n_c
    entries = float(core_residual.hub_keys.shape[0])
    return (Cost.of(2.0 * values + 2.0 * float(rows.sum()), 8.0 * values,
                    float(np.sum(rows * columns**2) / values) if values else 1.0)
            + Cost.of(2.0 * forces, 8.0 * forces, max(n_c, 1.0)) + Cost.of(6.0 * entries, 48.0 * entries, 1.0))


def _hub_sizes(solver):
    return np.diff(solver.hub_groups), np.diff(solver.leaf_groups)


def factor_cost(solver) -> Cost:
    """The hub-leaf couplings at the angle; Δ(θ) and I + Δ Eᵀbase⁻¹E as sums of their trigonometric terms
    (n_h² values each), and the LU (6S × 6S)."""
    groups, leaves = _hub_sizes(solver)
    n_h = solver.hub.size
    # the coupled hub rows of each group, for each harmonic that is not zero there
    rows_of = np.repeat(np.arange(groups.size), groups)
    coupling = float(np.sum(solver.active * leaves[rows_of][None, :])) if groups.size else 0.0
    terms = float(solver.series_harmonics.size)
    return (Cost.of(4.0 * coupling, 16.0 * coupling, float(np.mean(leaves)) if leaves.size else 1.0)
            + Cost.of(4.0 * terms * n_h * n_h + 10.0, 16.0 * terms * n_h * n_h, max(n_h * n_h, 1))
            + Cost.of(2.0 / 3.0 * n_h**3, 0.0, n_h))


def solve_cost(solver, loaded: float | None = None) -> Cost:
    """One x = A(θ)⁻¹ r: leaf blocks (``loaded`` of them on average, all by default: a leaf that r does not load
    is skipped), then :func:`condensed_solve_cost`."""
    return _leaf_solves_cost(solver, loaded) + condensed_solve_cost(solver)


def _leaf_solves_cost(solver, loaded: float | None) -> Cost:
    leaf_sizes = np.diff(solver.leaf_start).astype(float)
    leaf_values = float(np.sum(leaf_sizes**2)) * _loaded_share(loaded, leaf_sizes.size)
    return Cost.of(2.0 * leaf_values, 8.0 * leaf_values, float(np.mean(leaf_sizes)) if leaf_sizes.size else 1.0)


def settled_solve_cost(solver, contact, loaded: float | None = None) -> Cost:
    """The settled force's solve (:func:`bladerub.solvers.timestep.contact_solve.solve_settled`): the loaded leaf blocks, the
    leaves' coupling to the hub and back, base⁻¹ on the hubs from the n_h + k contact columns, Woodbury's weights,
    and those columns over their blocks of the core."""
    groups, leaves = _hub_sizes(solver)
    n_h, k = solver.hub.size, contact.core_dofs.size
    rows_of = np.repeat(np.arange(groups.size), groups)
    coupling = float(np.sum(solver.coupled * leaves[rows_of])) if groups.size else 0.0
    square = float(np.sum(groups * groups))
    spans = np.diff(contact.column_span, axis=1).ravel().astype(float)
    return (_leaf_solves_cost(solver, loaded)
            + Cost.of(4.0 * coupling, 16.0 * coupling, float(np.mean(leaves)) if leaves.size else 1.0)
            + Cost.of(2.0 * n_h * k, 8.0 * n_h * k, max(k, 1))
            + Cost.of(2.0 * (square + n_h * n_h), 8.0 * (square + n_h * n_h), max(n_h, 1))
            + Cost.of(2.0 * float(spans.sum()), 8.0 * float(spans.sum()), _weighted_mean(spans)))


def condensed_solve_cost(solver, core_fused: bool = False) -> Cost:
    """A solve from A_LL⁻¹ r_L (:func:`bladerub.solvers.timestep.hub_solve.solve_from_leaves`): the leaves' coupling to the
    hub, the core's blocks (inverted or banded), Woodbury's correction, the leaves back; where ``core_fused``
    (:func:`bladerub.solvers.timestep.core_residual.solve_from_residual`), the core's inverse was applied with the residual and
    base⁻¹E u joins the correction, which Eᵀbase⁻¹E u on the hub costs."""
    groups, leaves = _hub_sizes(solver)
    n_h = solver.hub.size
    rows_of = np.repeat(np.arange(groups.size), groups)
    coupling = float(np.sum(solver.coupled * leaves[rows_of])) if groups.size else 0.0
    square = float(np.sum(groups * groups))
    cost = Cost.of(4.0 * coupling, 16.0 * coupling, float(np.mean(leaves)) if leaves.size else 1.0)
    widths, blocks = solver.base_band[5], solver.base_band[6]
    sizes = np.diff(blocks).astype(float)
    inverted = sizes[widths[:, 0] == -1]
    if core_fused:
        cost += Cost.of(2.0 * n_h * n_h, 8.0 * n_h * n_h, max(n_h, 1))
    else:
        cost += Cost.of(2.0 * float(np.sum(inverted**2)), 8.0 * float(np.sum(inverted**2)), _weighted_mean(inverted))
    for size, (kl, ku) in zip(sizes, widths):
        if kl == -2:    # block tridiagonal in blocks of 8: G_i r_i and F_i y_{i-1} forward, H_i x_{i+1} back
            blocks_of_8 = np.ceil(size / 8.0)
            cost += Cost.of(2.0 * 8.0 * (size + 8.0 * (blocks_of_8 - 1) + size - 8.0),
                            8.0 * 8.0 * (size + 16.0 * (blocks_of_8 - 1)), 8)
        if kl == -3:    # tridiagonal, row by row: three flops a row forward, two back, each waiting for the last
            cost += Cost.of(5.0 * size, 24.0 * size, 1)
        if kl >= 0:     # a band: the forward and the back substitution
            cost += Cost.of(2.0 * size * kl, 8.0 * size * kl, max(kl, 1)) + Cost.of(2.0 * size * ku + size,
                                                                                    8.0 * size * (ku + 1), max(ku, 1))
    cost += Cost.of(2.0 * (square + n_h * n_h), 8.0 * (square + n_h * n_h), max(n_h, 1))
    spans = np.diff(solver.hub_span, axis=1).ravel().astype(float)
    cost += Cost.of(2.0 * float(spans.sum()), 8.0 * float(spans.sum()), _weighted_mean(spans))
    return cost


def _loaded_share(loaded: float | None, leaves: int) -> float:
    return 1.0 if loaded is None or leaves == 0 else min(loaded / leaves, 1.0)


def contact_solve_cost(solver, contact, loaded: float | None = None) -> Cost:
    """One solve restricted to the contact DOFs: A_LL⁻¹ and B_h A_LL⁻¹ on each leaf's (``loaded`` of the leaves on
    average, all by default), base⁻¹ and Woodbury on the hubs and casings, W(θ) back on the leaves' contact DOFs."""
    n_h, k = solver.hub.size, contact.core_dofs.size
    counts = contact.leaf_counts.astype(float)
    lo, hi = solver.hub_groups[contact.leaf_hub_group], solver.hub_groups[contact.leaf_hub_group + 1]
    active = np.array([solver.active[:, a:b].sum() for a, b in zip(lo, hi)], dtype=float)
    coupled = np.array([solver.coupled[a:b].sum() for a, b in zip(lo, hi)], dtype=float)
    square = float(np.sum(np.diff(solver.hub_groups) ** 2))
    r = float(np.mean(counts)) if counts.size else 1.0
    share = _loaded_share(loaded, counts.size)
    cost = Cost.of(2.0 * share * float(np.sum(counts**2)), 8.0 * share * float(np.sum(counts**2)), r)
    cost += Cost.of(2.0 * share * float(np.sum(active * counts)), 8.0 * share * float(np.sum(active * counts)), r)
    cost += Cost.of(2.0 * float(np.sum(coupled * counts)), 8.0 * float(np.sum(coupled * counts)), r)
    cost += Cost.of(2.0 * k * k, 8.0 * k * k, k)
    cost += Cost.of(2.0 * (square + n_h * n_h + k * n_h), 8.0 * (square + n_h * n_h + k * n_h), max(n_h, 1))
    return cost


def rub_cost(geometry: tuple, n_blades_touching: float) -> Cost:
    """One rub force evaluation: every blade's penetration, and the force of the ``n_blades_touching``."""
    blade_modes = geometry[2]
    n = float(np.mean(blade_modes)) if blade_modes.size else 1.0
    penetration = blade_modes.size * (2.0 * n + 12.0)
    # Eq. (20) with γ₁ (about 40 flops), the forces on disk, casing and tip, the softening matrix
    force = n_blades_touching * (40.0 + 12.0 + 4.0 * n + 2.0 * n * n)
    values = blade_modes.size * n + n_blades_touching * (n * n + 2 * n)
    return Cost.of(penetration + force, 8.0 * values, n)


def clear_bound_cost(geometry: tuple) -> Cost:
    """:func:`bladerub.contact.law.stays_clear`: each blade's bound on the change of its penetration."""
    blade_modes = geometry[2]
    n = float(np.mean(blade_modes)) if blade_modes.size else 1.0
    return Cost.of(blade_modes.size * (3.0 * n + 16.0), 8.0 * blade_modes.size * n, n)


def newton_cost(stepper, setups: float, iterations: float) -> Cost:
    """Newton's step on the penetrations (its solves are counted with the others): the directions and C = c_q Wᵀ Z
    at each switch, e, the slopes, (I − C D) s = e + C o and the update at each iteration, over the m rubbing blades
    and the k contact DOFs."""
    m = float(stepper.newton[12].size)
    k = float(stepper.contact.dofs.size)
    modes = stepper.geometry[2]
    n = float(np.mean(modes)) if modes.size else 1.0
    setup = (Cost.of(m * (2.0 * n * n + 12.0 * n + 30.0), 8.0 * m * n * n, n)
             + Cost.of(2.0 * m * m * k, 16.0 * m * m * k, k))
    iteration = (Cost.of(4.0 * m * k, 16.0 * m * k, k) + Cost.of(m * 40.0, 0.0, 1.0)
                 + Cost.of(2.0 / 3.0 * m**3 + 4.0 * m * m, 0.0, max(m, 1.0)))
    return setups * setup + iterations * iteration


def recording_cost(stepper, recording, touching: float) -> Cost:
    """A recorded step: the exact rub diagnostics, the channels' sparse rows, and its unfiltered row added with
    its tap to each row in the making (their extremes and own-step values, a few loads and compares, left out)."""
    nonzeros = float(sum(weights.size for _, _, weights in recording.sparse_rows()))
    channels = max(recording.on_q.shape[0], 1)
    width = recording.on_q.shape[0] + 3 * stepper.n_blades
    rows = pending_rows(recording.taps.size, recording.every)
    return (rub_cost(stepper.geometry, touching) + Cost.of(2.0 * nonzeros, 16.0 * nonzeros, nonzeros / channels)
            + Cost.of(2.0 * width * recording.taps.size / recording.every, 8.0 * rows, width))


def step_cost(stepper, stats: np.ndarray, recording=None) -> dict:
    """Flops and bytes per step, by part, over the steps that ``stats`` counted (with the ``recording`` the loop
    ran, its share); ``lengths``: (flops, inner loop length) pairs of the whole step."""
    steps = max(int(stats[STEPS]), 1)
    n = stepper.mass_h.shape[1]
    solver, residual = stepper.solver, stepper.residual
    rub_calls = stats[RUB_CALLS] / steps
    touching = stats[TOUCHING_BLADES] / max(int(stats[RUB_CALLS]), 1)
    iterations = stats[ITERATIONS] / steps
    fused = stepper.core_residual.fused
    # the leaves a contact solve loads: the touching blades' (each touching evaluation is followed by one solve,
    # restricted or, once settled, full), one for each of Newton's Z (a blade's direction); all where the speed
    # varies (those solves add the speed's correction)
    directions = stats[NEWTON_STEPS] * stepper.newton[12].size
    loaded = (None if stepper.profile[1] != 0.0 else (stats[TOUCHING_BLADES] + directions)
              / max(int(stats[CONTACT_SOLVES] + stats[SOLVES] - stats[STEPS]), 1))
    parts = {
        # the leaves' rows through A_LL⁻¹ and the core's (through base⁻¹ where fused), which the step's first solve
        # starts from
        "residual": leaf_residual_cost(stepper.leaf_residual) + (core_residual_cost(stepper.core_residual) if fused
                                                                 else residual_cost(residual)),
        "hub_block": factor_cost(solver),
        "solves": (condensed_solve_cost(solver, fused)
                   + ((stats[SOLVES] - stats[SETTLED_SOLVES]) / steps - 1.0) * solve_cost(solver, loaded)
                   + (stats[SETTLED_SOLVES] / steps) * settled_solve_cost(solver, stepper.contact, loaded)),
        "contact_solves": (stats[CONTACT_SOLVES] / steps) * contact_solve_cost(solver, stepper.contact, loaded),
        # with the bound that lets a step out of contact skip its second evaluation (counted on every step)
        "rub": rub_calls * rub_cost(stepper.geometry, touching) + clear_bound_cost(stepper.geometry),
        "newton": newton_cost(stepper, stats[NEWTON_STEPS] / steps, stats[NEWTON_ITERATIONS] / steps),
        # predictor, the update and convergence test of each iteration (on the contact DOFs), the final update
        "updates": Cost.of(7.0 * n + 6.0 * n, 0.0, n) + Cost.of(iterations * 6.0 * stepper.contact.dofs.size, 0.0,
                                                                max(stepper.contact.dofs.size, 1)),
    }
    if recording is not None:
        parts["recording"] = (stats[RECORDED_STEPS] / steps) * recording_cost(stepper, recording, touching)
    total = sum(parts.values(), Cost(0.0, 0.0))
    return {
        "flops_per_step": total.flops,
        "bytes_per_step": total.bytes,
        "flops_by_part": {k: c.flops for k, c in parts.items()},
        "bytes_by_part": {k: c.bytes for k, c in parts.items()},
        "contact_step_fraction": stats[CONTACT_STEPS] / steps,
        "iterations_per_contact_step": (stats[ITERATIONS] - steps) / max(int(stats[CONTACT_STEPS]), 1) + 1.0,
        "solves_per_step": stats[SOLVES] / steps,
        "contact_solves_per_step": stats[CONTACT_SOLVES] / steps,
        "newton_step_fraction": stats[NEWTON_STEPS] / steps,
        "solve_flops": solve_cost(solver).flops,
        "lengths": total.lengths,
    }
