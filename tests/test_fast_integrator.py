"""The compiled integrator against the dense reference, and its parts against dense algebra."""

from dataclasses import replace

import numpy as np
import pytest

from bladerub.model.system import load_system, refined_shaft
from bladerub.solvers.timestep.contact_solve import contact_set, contact_workspace, solve_on_contact, solve_settled
from bladerub.solvers.timestep.harmonic_residual import SparseHarmonicResidual, residual_into
from bladerub.solvers.timestep.hub_solve import (StructureError, factor_at, harmonic_basis_into, hub_leaf_solver, solve,
                                      solve_from_leaves, workspace)
from bladerub.solvers.timestep.leaf_residual import LeafResidual, core_terms, leaf_residual_into
from bladerub.solvers.timestep.core_residual import CoreResidual, solve_from_residual
from bladerub.model.kinematics import harmonic_basis
from bladerub.model.case import BUILTIN_CASES, RunOptions
from bladerub.contact.rubbing_rotor import RubbingRotor
from bladerub.studies.simulate import compiled_stepper, simulate

SIGNALS = ("rotor_x", "rotor_y", "rotor_theta_z", "casing_x", "casing_y", "casing_x_acc", "blade_bending",
           "blade_elongation", "penetration", "normal_force", "tangential_force",
           # the step-rate extremes and the unfiltered samples at θ = 0 beside the band-limited signals
           "normal_force_max", "penetration_max", "blade_bending_max", "blade_bending_min", "contact_share",
           "poincare_rotor_x", "poincare_blade_bending")


pytestmark = pytest.mark.slow   # whole cases or studies: left out of `make test-fast`


def short_run(name: str, integrator: str):
    # 0.04 s recorded after 0.02 s: the blades rub several times in cases 2 and 4
    return simulate(BUILTIN_CASES[name], RunOptions(duration=0.04, transient=0.02, dt=2e-5, output_every=2,
                                                    integrator=integrator))


@pytest.mark.parametrize("name", ["case1", "case2", "case4"])
def test_compiled_integrator_equals_the_dense_reference(name):
    fast, reference = short_run(name, "compiled"), short_run(name, "reference")
    for signal in SIGNALS:
        ref = reference[signal].values
        scale = np.abs(ref).max()
        assert np.abs(fast[signal].values - ref).max() <= 1e-9 * scale, signal
    if name != "case1":
        assert reference.normal_force.values.max() > 0     # the comparison covers contact


def test_compiled_integrator_equals_the_dense_reference_on_a_long_shaft():
    # the rig's shaft in 40 elements: the banded core factors over 245 DOFs, with pivoting
    system = refined_shaft(load_system("test-rig"), 4)
    case = replace(BUILTIN_CASES["case4"], system=system, output_node=33)
    run = {"duration": 0.015, "transient": 0.01, "dt": 2e-5, "output_every": 2}
    fast, reference = (simulate(case, RunOptions(**run, integrator=kind)) for kind in ("compiled", "reference"))
    assert reference.normal_force.values.max() > 0
    for signal in SIGNALS:
        ref = reference[signal].values
        assert np.abs(fast[signal].values - ref).max() <= 1e-9 * np.abs(ref).max(), signal


def random_hub_leaf_matrix(rng):
    """One hub with two leaves (see random_multi_hub_matrix)."""
    a, hubs, leaves = random_multi_hub_matrix(rng, n_core=9, hubs=((2, 3, 4),), leaf_sizes=((4, 5),))
    return a, hubs[0], leaves[0]


@pytest.mark.parametrize("seed", range(5))
def test_hub_leaf_solve_equals_a_dense_solve(seed):
    rng = np.random.default_rng(seed)
    a, hub, leaves = random_hub_leaf_matrix(rng)
    solver = hub_leaf_solver(a, [hub], [leaves])
    work, basis, x = workspace(solver), np.zeros(5), np.zeros(a.shape[1])
    for theta in rng.uniform(0, 2 * np.pi, 4):
        harmonic_basis_into(theta, basis)
        np.testing.assert_allclose(basis, harmonic_basis(theta), atol=1e-15)
        factor_at(basis, solver.arrays(), work)
        rhs = rng.standard_normal(a.shape[1])
        solve(rhs, x, solver.arrays(), work)
        np.testing.assert_allclose(x, np.linalg.solve(np.tensordot(basis, a, 1), rhs), rtol=1e-11, atol=1e-13)


def random_multi_hub_matrix(rng, n_core=14, hubs=((1, 2, 3), (6, 7, 8, 9), (11, 12)), leaf_sizes=((4, 5), (3,), ()),
                            band=None):
    """A harmonic matrix series with the hub-leaf structure, diagonally dominant so it is regular: several
    hubs, each with its own leaves (or none), coupled to one another only through the constant core
    (dense, or with ``band`` entries each side of its diagonal)."""
    n = n_core + sum(sum(sizes) for sizes in leaf_sizes)
    a = np.zeros((5, n, n))
    a[0, :n_core, :n_core] = rng.standard_normal((n_core, n_core))
    if band is not None:
        offsets = np.subtract.outer(np.arange(n_core), np.arange(n_core))
        a[0, :n_core, :n_core][np.abs(offsets) > band] = 0.0
    all_leaves, start = [], n_core
    for hub, sizes in zip(hubs, leaf_sizes):
        hub = list(hub)
        group = []
        for m in sizes:
            leaf = np.arange(start, start + m)
            group.append(leaf)
            a[0][np.ix_(leaf, leaf)] = rng.standard_normal((m, m))
            for h in range(5):
                a[h][np.ix_(hub, leaf)] = 0.3 * rng.standard_normal((len(hub), m))
                a[h][np.ix_(leaf, hub)] = 0.3 * rng.standard_normal((m, len(hub)))
            start += m
        all_leaves.append(group)
        for h in range(1, 5):
            a[h][np.ix_(hub, hub)] = 0.3 * rng.standard_normal((len(hub), len(hub)))
    a[0] += 3 * n * np.eye(n)
    return a, [np.array(h) for h in hubs], all_leaves


def assert_solves_like_dense(solver, a, rng, n_angles, rtol, atol):
    """The hub-leaf solve at random angles and right-hand sides equals numpy's dense solve of A(θ)."""
    work, basis, x = workspace(solver), np.zeros(5), np.zeros(a.shape[1])
    for theta in rng.uniform(0, 2 * np.pi, n_angles):
        harmonic_basis_into(theta, basis)
        factor_at(basis, solver.arrays(), work)
        rhs = rng.standard_normal(a.shape[1])
        solve(rhs, x, solver.arrays(), work)
        np.testing.assert_allclose(x, np.linalg.solve(np.tensordot(basis, a, 1), rhs), rtol=rtol, atol=atol)


@pytest.mark.parametrize("seed", range(3))
def test_several_hubs_solve_equals_a_dense_solve(seed):
    rng = np.random.default_rng(100 + seed)
    a, hubs, leaves = random_multi_hub_matrix(rng)
    solver = hub_leaf_solver(a, hubs, leaves)
    assert solver.hub.size == 9 and list(solver.hub_groups) == [0, 3, 7, 9]
    assert_solves_like_dense(solver, a, rng, n_angles=4, rtol=1e-11, atol=1e-13)


@pytest.mark.parametrize("seed", range(3))
def test_banded_core_solve_equals_a_dense_solve(seed):
    # a long shaft's core: 160 DOFs in a band of 10 each side (wider than a block tridiagonal solve
    # takes), hubs inside it, pivots forced by a weak diagonal where the diagonal dominance is taken away
    rng = np.random.default_rng(200 + seed)
    a, hubs, leaves = random_multi_hub_matrix(rng, n_core=160, hubs=((10, 11, 12), (80, 81)),
                                              leaf_sizes=((4, 5), (3,)), band=10)
    weak = rng.choice(160, 16, replace=False)
    a[0, weak, weak] = 0.1
    solver = hub_leaf_solver(a, hubs, leaves)
    lower, upper, widths = solver.base_band[0], solver.base_band[1], solver.base_band[5]
    assert lower.shape[1] == 10 and 10 <= upper.shape[1] <= 20   # the band, widened only by pivoting
    assert solver.base_band[4].size == 0 and np.all(widths >= 0)   # and solved as a band
    assert_solves_like_dense(solver, a, rng, n_angles=3, rtol=1e-10, atol=1e-12)


def shaft_like_matrix(rng, hubs, nodes=32):
    """A harmonic series whose core is a shaft's: ``nodes`` nodes of six DOFs, the lateral four coupled to the
    neighbouring nodes' (a band of 7 in their own order), axial and torsional each to the neighbours' (tridiagonal),
    the last torsional DOF on its own."""
    n = 6 * nodes
    a, hubs, leaves = random_multi_hub_matrix(rng, n_core=n, hubs=hubs, leaf_sizes=((4, 5), (3,)))
    node, kind = np.arange(n) // 6, np.arange(n) % 6
    part = np.select([kind < 4, kind == 4], [0, 1], 2)      # 4 nodes lateral, nodes axial, nodes torsional DOFs
    core = np.arange(n)
    a[0][np.ix_(core, core)] *= (part[:, None] == part[None, :]) & (np.abs(np.subtract.outer(node, node)) <= 1)
    a[0, n - 1, :n - 1] = a[0, :n - 1, n - 1] = 0.0
    return a, hubs, leaves


def test_long_tridiagonal_core_blocks_are_eliminated_row_by_row_like_a_dense_solve():
    # 40 nodes: the axial and torsional blocks (40 and 39 DOFs, band 1) are past DENSE_UP_TO, and eliminated row
    # by row; the lateral one block tridiagonal
    rng = np.random.default_rng(520)
    a, hubs, leaves = shaft_like_matrix(rng, hubs=((6, 7, 8), (36, 37)), nodes=40)
    solver = hub_leaf_solver(a, hubs, leaves)
    widths, sizes = solver.base_band[5], np.diff(solver.base_band[6])
    assert list(sizes) == [160, 40, 39, 1]
    assert [list(w) for w in widths] == [[-2, -2], [-3, -3], [-3, -3], [-1, -1]]
    assert_solves_like_dense(solver, a, rng, n_angles=3, rtol=1e-10, atol=1e-12)


def test_row_by_row_elimination_gives_way_where_a_pivot_vanishes():
    # the axial block's first diagonal entry zero: eliminating without pivoting cannot start; the block is solved
    # another way (block tridiagonal, whose first 8 x 8 block is regular, or as a band) and still like a dense solve
    rng = np.random.default_rng(530)
    a, hubs, leaves = shaft_like_matrix(rng, hubs=((6, 7, 8), (36, 37)), nodes=40)
    a[0, 4, 4] = 0.0
    solver = hub_leaf_solver(a, hubs, leaves)
    widths = solver.base_band[5]
    assert widths[1, 0] != -3
    assert_solves_like_dense(solver, a, rng, n_angles=3, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("seed", range(3))
def test_long_core_block_of_a_narrow_band_is_solved_block_tridiagonal_like_a_dense_solve(seed):
    rng = np.random.default_rng(500 + seed)
    a, hubs, leaves = shaft_like_matrix(rng, hubs=((6, 7, 8), (36, 37)))        # hubs on lateral DOFs
    solver = hub_leaf_solver(a, hubs, leaves)
    widths, sizes = solver.base_band[5], np.diff(solver.base_band[6])
    assert list(sizes) == [128, 32, 31, 1]
    assert list(widths[0]) == [-2, -2] and np.all(widths[1:] == -1)   # block tridiagonal; the short ones inverted
    assert solver.base_band[7].shape == (16, 8, 8)
    assert_solves_like_dense(solver, a, rng, n_angles=3, rtol=1e-10, atol=1e-12)


def test_block_tridiagonal_solve_gives_way_to_the_band_where_a_diagonal_block_is_singular():
    # the first 8 lateral DOFs' own block singular (two of its rows alike; the matrix is not, their couplings
    # to the next nodes differ): eliminating block by block without pivoting cannot start
    rng = np.random.default_rng(600)
    a, hubs, leaves = shaft_like_matrix(rng, hubs=((60, 61), (96, 97)))
    first = np.array([0, 1, 2, 3, 6, 7, 8, 9])
    a[0][9, first] = a[0][8, first]
    solver = hub_leaf_solver(a, hubs, leaves)
    widths = solver.base_band[5]
    assert widths[0, 0] >= 7                                     # the lateral block as a band, with pivoting
    assert_solves_like_dense(solver, a, rng, n_angles=3, rtol=1e-9, atol=1e-12)


def test_settled_solve_on_a_core_of_uncoupled_parts_equals_a_dense_solve():
    # the settled force's solve sums base⁻¹'s columns over their own blocks: a right-hand side on a hub DOF, a
    # core DOF of the block that holds no hub (2) and one of the other's (5), and a leaf's DOFs
    rng = np.random.default_rng(410)
    a, hubs, leaves = random_multi_hub_matrix(rng, n_core=15, hubs=((0, 3), (1, 4)), leaf_sizes=((4, 5), (3,)))
    part = np.arange(a.shape[1]) % 3
    core = np.arange(15)
    a[0][np.ix_(core, core)] *= part[:15, None] == part[None, :15]
    solver = hub_leaf_solver(a, hubs, leaves)
    assert list(np.diff(solver.base_band[6])) == [5, 5, 5]
    assert_contact_solves_like_dense(solver, a, np.array([2, 3, 5, leaves[0][1][0], leaves[0][1][3]]), rng)


@pytest.mark.parametrize("seed", range(3))
def test_core_of_uncoupled_parts_is_solved_block_by_block_like_a_dense_solve(seed):
    # a core whose DOFs fall into three uncoupled sets, interleaved (as a shaft's lateral, axial and
    # torsional DOFs are node by node), one hub in each of two of them: reordered into three blocks
    rng = np.random.default_rng(400 + seed)
    a, hubs, leaves = random_multi_hub_matrix(rng, n_core=15, hubs=((0, 3), (1, 4)), leaf_sizes=((4, 5), (3,)))
    part = np.arange(a.shape[1]) % 3
    part[15:] = -1                                   # the leaves keep their couplings to their hubs
    core = np.arange(15)
    a[0][np.ix_(core, core)] *= part[:15, None] == part[None, :15]
    solver = hub_leaf_solver(a, hubs, leaves)
    blocks = solver.base_band[6]
    assert list(np.diff(blocks)) == [5, 5, 5]
    assert set(part[solver.core[blocks[1]:blocks[2]]]) == {1}       # each block one set of DOFs
    assert_solves_like_dense(solver, a, rng, n_angles=4, rtol=1e-11, atol=1e-13)


@pytest.mark.parametrize("seed", range(3))
def test_solve_restricted_to_contact_dofs_equals_a_dense_solve_there(seed):
    # a right-hand side on a few DOFs (two of hub 1's, one core DOF off the hubs, parts of two
    # leaves of different hubs): the restricted solve gives the dense solution on them
    rng = np.random.default_rng(300 + seed)
    a, hubs, leaves = random_multi_hub_matrix(rng)
    solver = hub_leaf_solver(a, hubs, leaves)
    dofs = np.array([1, 3, 5, leaves[0][1][0], leaves[0][1][2], leaves[1][0][1]])
    contact = assert_contact_solves_like_dense(solver, a, dofs, rng)
    assert list(contact.leaves) == [1, 2] and list(contact.leaf_hub_group) == [0, 1] and list(contact.leaf_counts) == [2, 1]


def assert_contact_solves_like_dense(solver, a, dofs, rng):
    """Right-hand sides on ``dofs`` at three angles: the restricted solve equals numpy's dense solve there, the settled
    force's solve (from base⁻¹'s columns) on every DOF; returns the contact set."""
    contact = contact_set(solver, dofs)
    # the iteration's loops over the contact DOFs go by their runs of consecutive DOFs: together, the DOFs once each
    covered = np.concatenate([np.arange(first, last) for first, last in contact.dof_runs])
    assert np.array_equal(covered, np.unique(dofs)) and np.all(contact.dof_runs[1:, 0] > contact.dof_runs[:-1, 1])
    work, contact_work, basis = workspace(solver), contact_workspace(contact), np.zeros(5)
    for theta in rng.uniform(0, 2 * np.pi, 3):
        harmonic_basis_into(theta, basis)
        factor_at(basis, solver.arrays(), work)
        rhs = np.zeros(a.shape[1])
        rhs[dofs] = rng.standard_normal(dofs.size)
        dense = np.linalg.solve(np.tensordot(basis, a, 1), rhs)
        x, everywhere = np.full(a.shape[1], np.nan), np.full(a.shape[1], np.nan)
        solve_on_contact(rhs, x, solver.arrays(), work, contact.arrays(), contact_work)
        np.testing.assert_allclose(x[dofs], dense[dofs], rtol=1e-11, atol=1e-13 * np.abs(dense).max())
        solve_settled(rhs, everywhere, solver.arrays(), work, contact.arrays(), contact_work)
        np.testing.assert_allclose(everywhere, dense, rtol=1e-11, atol=1e-13 * np.abs(dense).max())
    return contact


def test_a_leaf_on_another_hub_or_terms_between_hubs_break_the_structure():
    rng = np.random.default_rng(9)
    a, hubs, leaves = random_multi_hub_matrix(rng)
    other_hub = a.copy()
    other_hub[0, leaves[0][0][0], hubs[1][0]] = 1.0     # a leaf of hub 1 touching hub 2
    with pytest.raises(StructureError, match="leaf"):
        hub_leaf_solver(other_hub, hubs, leaves)
    between = a.copy()
    between[2, hubs[0][0], hubs[1][0]] = 1.0            # a θ-dependent term between two hubs
    with pytest.raises(StructureError, match="θ-dependent"):
        hub_leaf_solver(between, hubs, leaves)
    between[2, hubs[0][0], hubs[1][0]] = 0.0
    between[0, hubs[0][0], hubs[1][0]] = 1.0            # a constant one is the core's: fine
    hub_leaf_solver(between, hubs, leaves)


def test_hub_leaf_solver_refuses_matrices_without_the_structure():
    rng = np.random.default_rng(7)
    a, hub, leaves = random_hub_leaf_matrix(rng)
    varying_off_hub = a.copy()
    varying_off_hub[1, 0, 1] = 1.0                      # θ-dependent term between two non-hub core DOFs
    with pytest.raises(StructureError, match="θ-dependent"):
        hub_leaf_solver(varying_off_hub, [hub], [leaves])
    leaf_to_core = a.copy()
    leaf_to_core[0, leaves[0][0], 0] = 1.0              # a leaf touching the core away from the hub
    with pytest.raises(StructureError, match="leaf"):
        hub_leaf_solver(leaf_to_core, [hub], [leaves])
    leaf_to_leaf = a.copy()
    leaf_to_leaf[0, leaves[0][0], leaves[1][0]] = 1.0
    with pytest.raises(StructureError, match="leaf"):
        hub_leaf_solver(leaf_to_leaf, [hub], [leaves])


def test_sparse_residual_in_an_order_of_its_own_equals_dense_products_on_those_rows():
    rotor = RubbingRotor(load_system("test-rig"), BUILTIN_CASES["case4"])
    n = rotor.n_dof
    order = np.random.default_rng(3).permutation(n)[: n - 20]
    kept = np.zeros(n, dtype=bool)
    kept[order] = True
    damping, stiffness, force = (x.copy() for x in (rotor.damping_h, rotor.stiffness_h, rotor.force_h))
    for x in (damping, stiffness):
        x[:, ~kept] = 0.0
        x[:, :, ~kept] = 0.0
    force[:, ~kept] = 0.0
    residual = SparseHarmonicResidual.from_terms([(0, damping, stiffness, force)], order)
    rng = np.random.default_rng(4)
    q, v, out = rng.standard_normal(n), rng.standard_normal(n), np.zeros(order.size)
    b = harmonic_basis(0.7)
    residual_into(b, np.array([1.0, 0.0, 0.0, 0.0]), q, v, residual.arrays(), out)
    dense = b @ force - np.tensordot(b, damping, 1) @ v - np.tensordot(b, stiffness, 1) @ q
    np.testing.assert_allclose(out, dense[order], rtol=1e-12, atol=1e-12 * np.abs(dense).max())
    with pytest.raises(ValueError, match="outside"):       # a row left out that is not zero
        SparseHarmonicResidual.from_terms([(0, rotor.damping_h, rotor.stiffness_h, rotor.force_h)], order)


def test_sparse_residual_of_a_long_shafts_core_with_its_band_rows_as_strips_equals_dense_products():
    system = refined_shaft(load_system("test-rig"), 2)
    rotor = RubbingRotor(system, replace(BUILTIN_CASES["case4"], system=system))
    stepper = compiled_stepper(rotor, RunOptions(dt=1e-5))
    residual, core = stepper.residual, stepper.solver.core
    assert not stepper.core_residual.fused and residual.strip[0].size > 0   # the axial and torsional rows
    rng = np.random.default_rng(5)
    q, v, out = rng.standard_normal(rotor.n_dof), rng.standard_normal(rotor.n_dof), np.zeros(core.size)
    coeff = np.array([1.0, 310.0, 310.0**2, 20.0])
    for theta in (0.0, 2.3):
        b = harmonic_basis(theta)
        residual_into(b, coeff, q, v, residual.arrays(), out)
        dense = sum(coeff[p] * ((b @ f if f is not None else 0.0) - (np.tensordot(b, d, 1) @ v if d is not None else 0.0)
                                - (np.tensordot(b, k, 1) @ q if k is not None else 0.0))
                    for p, d, k, f in stepper.core_rows)
        np.testing.assert_allclose(out, dense[core], rtol=1e-12, atol=1e-12 * np.abs(dense).max())


def test_sparse_residual_equals_dense_products():
    rotor = RubbingRotor(load_system("test-rig"), BUILTIN_CASES["case4"])
    residual = SparseHarmonicResidual.from_terms([(0, rotor.damping_h, rotor.stiffness_h, rotor.force_h)])
    rng = np.random.default_rng(1)
    q, v, out = rng.standard_normal(rotor.n_dof), rng.standard_normal(rotor.n_dof), np.zeros(rotor.n_dof)
    for theta in (0.0, 1.1, 4.0):
        b = harmonic_basis(theta)
        residual_into(b, np.array([1.0, 0.0, 0.0, 0.0]), q, v, residual.arrays(), out)
        dense = (b @ rotor.force_h - np.tensordot(b, rotor.damping_h, 1) @ v
                 - np.tensordot(b, rotor.stiffness_h, 1) @ q)
        np.testing.assert_allclose(out, dense, rtol=1e-12, atol=1e-12 * np.abs(dense).max())


@pytest.mark.parametrize("seed", range(3))
def test_leaf_rows_through_their_inverses_then_the_condensed_solve_equal_a_dense_solve_of_the_residual(seed):
    # the step's first solve: the core's rows by the sparse residual, the leaves' through A_LL⁻¹ in the same pass
    rng = np.random.default_rng(200 + seed)
    a, hubs, leaves = random_multi_hub_matrix(rng)
    d, k = (random_multi_hub_matrix(rng)[0] for _ in range(2))     # the same hubs and leaves
    n = a.shape[1]
    f = rng.standard_normal((5, n))
    terms = [(0, d, k, f), (2, 0.5 * d, None, None), (3, None, k, 2.0 * f)]
    coeff = np.array([1.0, 0.7, 1.3, -0.4])
    solver = hub_leaf_solver(a, hubs, leaves)
    core_rows = SparseHarmonicResidual.from_terms(core_terms(terms, hubs, leaves), solver.core)
    leaf_rows = LeafResidual.from_terms(terms, solver)
    fused = CoreResidual.from_terms(terms, solver)
    assert fused.fused and fused.hub_keys.shape[0] > 0      # the hubs' θ-dependent terms among their own DOFs
    work, basis, x = workspace(solver), np.zeros(5), np.zeros(n)
    for theta in rng.uniform(0, 2 * np.pi, 3):
        q, v = rng.standard_normal(n), rng.standard_normal(n)
        harmonic_basis_into(theta, basis)
        factor_at(basis, solver.arrays(), work)
        residual_into(basis, coeff, q, v, core_rows.arrays(), work[5])
        dense = sum(coeff[p] * ((basis @ f_p if f_p is not None else 0.0)
                                - (np.tensordot(basis, d_p, 1) @ v if d_p is not None else 0.0)
                                - (np.tensordot(basis, k_p, 1) @ q if k_p is not None else 0.0))
                    for p, d_p, k_p, f_p in terms)
        # the core's rows in the solver's core order, without the hubs' rows of their leaves' columns
        hub_rows = np.searchsorted(solver.core, np.concatenate(hubs))
        others = np.setdiff1d(np.arange(solver.core.size), hub_rows)
        np.testing.assert_allclose(work[5][others], dense[solver.core[others]], rtol=1e-12,
                                   atol=1e-12 * np.abs(dense).max())
        leaf_residual_into(basis, coeff, q, v, leaf_rows.arrays(), work[6])
        solve_from_leaves(leaf_rows.hub_load, x, solver.arrays(), work)
        expected = np.linalg.solve(np.tensordot(basis, a, 1), dense)
        np.testing.assert_allclose(x, expected, rtol=1e-11, atol=1e-12)
        # the core's rows through base⁻¹ as well (its one block is inverted); the solve took y = work[6] in place
        x[:] = 0.0
        leaf_residual_into(basis, coeff, q, v, leaf_rows.arrays(), work[6])
        solve_from_residual(basis, coeff, q, v, fused.arrays(), leaf_rows.hub_load, x, solver.arrays(), work)
        np.testing.assert_allclose(x, expected, rtol=1e-11, atol=1e-12)


def test_alike_leaves_rows_taken_four_at_a_time_equal_the_one_by_one_products_bit_for_bit_and_a_dense_solve():
    # five alike leaves and one other on a hub: the first four alike ones' products are taken together, the fifth
    # and the sixth one by one; the batch must give what the leaf-by-leaf products give, to the bit
    rng = np.random.default_rng(31)
    shape = dict(n_core=9, hubs=((2, 3, 4),), leaf_sizes=((5, 5, 5, 5, 5, 3),))
    a, hubs, leaves = random_multi_hub_matrix(rng, **shape)
    d, k = (random_multi_hub_matrix(rng, **shape)[0] for _ in range(2))
    for x in (a, d, k):
        own = x[0][np.ix_(leaves[0][0], leaves[0][0])].copy()
        for leaf in leaves[0][1:5]:
            x[0][np.ix_(leaf, leaf)] = own
    n = a.shape[1]
    terms = [(0, d, k, None), (2, 0.5 * d, None, None)]
    coeff = np.array([1.0, 0.7, 1.3, -0.4])
    solver = hub_leaf_solver(a, hubs, leaves)
    rows = LeafResidual.from_terms(terms, solver)
    assert list(rows.block_batch) == [4, 0, 0, 0, 1, 1] * 2
    one_by_one = replace(rows, block_batch=np.ones_like(rows.block_batch))
    basis, batched, single = np.zeros(5), np.zeros(solver.leaf.size), np.zeros(solver.leaf.size)
    for theta in rng.uniform(0, 2 * np.pi, 3):
        q, v = rng.standard_normal(n), rng.standard_normal(n)
        harmonic_basis_into(theta, basis)
        leaf_residual_into(basis, coeff, q, v, rows.arrays(), batched)
        leaf_residual_into(basis, coeff, q, v, one_by_one.arrays(), single)
        assert np.array_equal(batched, single)
        dense = -sum(coeff[p] * ((np.tensordot(basis, d_p, 1) @ v if d_p is not None else 0.0)
                                 + (np.tensordot(basis, k_p, 1) @ q if k_p is not None else 0.0))
                     for p, d_p, k_p, _ in terms)
        expected = np.concatenate([np.linalg.solve(a[0][np.ix_(leaf, leaf)], dense[leaf]) for leaf in leaves[0]])
        np.testing.assert_allclose(batched, expected, rtol=1e-12, atol=1e-12 * np.abs(expected).max())


def test_core_rows_are_not_fused_where_a_core_block_is_banded_or_a_row_besides_the_hubs_depends_on_the_angle():
    rng = np.random.default_rng(8)
    a, hubs, leaves = random_multi_hub_matrix(rng, n_core=60, band=2)      # a long narrow block: not inverted
    assert not CoreResidual.from_terms([(0, a, a, None)], hub_leaf_solver(a, hubs, leaves)).fused
    a, hubs, leaves = random_multi_hub_matrix(rng)
    solver = hub_leaf_solver(a, hubs, leaves)
    assert CoreResidual.from_terms([(0, a, a, None)], solver).fused
    turning = a.copy()
    turning[1, 0, 0] = 1.0                                                 # DOF 0 is not a hub's
    assert not CoreResidual.from_terms([(0, turning, a, None)], solver).fused


def test_leaf_rows_that_reach_another_leaf_break_the_structure():
    rng = np.random.default_rng(7)
    a, hubs, leaves = random_multi_hub_matrix(rng)
    solver = hub_leaf_solver(a, hubs, leaves)
    damping = a.copy()
    damping[0, leaves[0][0][0], leaves[0][1][0]] = 1.0
    with pytest.raises(StructureError, match="leaf"):
        LeafResidual.from_terms([(0, damping, None, None)], solver)


def test_rotor_matrices_have_the_hub_leaf_structure():
    rotor = RubbingRotor(load_system("test-rig"), BUILTIN_CASES["case4"])
    hubs, leaves = rotor.hub_structure()
    solver = hub_leaf_solver(rotor.mass_h + 1e-6 * rotor.damping_h + 1e-11 * rotor.stiffness_h, hubs, leaves)
    # one hub, the bladed disk's node (the coupling hub at node 11 is balanced: constant in θ)
    assert len(hubs) == 1 and solver.hub.size == 6 and len(leaves[0]) == 4
    assert solver.leaf.size == sum(leaf.size for leaf in leaves[0])
    # the four blades are alike: their rows through their inverses share one block
    terms, _ = rotor.speed_terms()
    rows = LeafResidual.from_terms(terms, solver)
    assert rows.blocks.shape[0] == 1 and list(rows.block_index) == [0, 0, 0, 0]


def test_every_compiled_module_is_in_the_kernel_cache_key():
    # numba does not notice a change in a callee defined in another file; the cache folder is
    # named after a hash of these files, so each compiled module must be among them
    from pathlib import Path

    import bladerub.jit as jit

    package = Path(jit.__file__).parent
    compiled = {p.relative_to(package).as_posix() for p in package.rglob("*.py") if "@njit" in p.read_text(encoding="utf-8")}
    assert compiled <= set(jit.KERNEL_MODULES)
    assert not [p.name for p in package.rglob("*.py") if "from numba import njit" in p.read_text(encoding="utf-8")
                and p.name != "jit.py"]


def test_a_kernel_keeps_its_own_arithmetic_whoever_compiles_it_first():
    # numba compiles a kernel that leaves fastmath unset with its first caller's flags, and every later
    # caller (the reference integrator's too) then gets that code; bladerub.jit.njit always sets them.
    # (a + b) - a with a = 1e16, b = 1: 0 in IEEE arithmetic (1e16 + 1 rounds to 1e16), b reassociated.
    import numba

    from bladerub.jit import njit
    from bladerub.solvers.dense_kernels import FAST

    @njit
    def cancelled(a, b):
        return (a + b) - a

    @numba.njit(fastmath=FAST)
    def fast_caller(a, b):
        return cancelled(a, b)

    assert fast_caller(1e16, 1.0) == 0.0 and cancelled(1e16, 1.0) == 0.0


def test_every_kernel_sets_its_arithmetic_flags():
    import importlib

    import bladerub.jit as jit
    from numba.core.registry import CPUDispatcher

    kernels = [obj for name in jit.KERNEL_MODULES if name != "jit.py"
               for obj in vars(importlib.import_module("bladerub." + name[:-3].replace("/", "."))).values()
               if isinstance(obj, CPUDispatcher)]
    assert len(kernels) > 20
    assert all({"fastmath", "error_model"} <= k.targetoptions.keys() for k in kernels)
