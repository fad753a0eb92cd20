"""The rubbing rotor's steady state by harmonic balance: the rub Jacobian, and agreement with simulate."""

import warnings

import numpy as np
import pytest

from bladerub.contact.law import normal_force_derivative_scalar, normal_force_scalar, rub_force_jacobian, rub_forces
from bladerub.contact.rubbing_rotor import RubbingRotor
from bladerub.model.case import BUILTIN_CASES, RunOptions
from bladerub.model.system import load_system
from bladerub.post.features import fault_features
from bladerub.studies.simulate import simulate
from bladerub.studies.steady import SteadyProblem, steady_state


pytestmark = pytest.mark.slow   # whole steady states of the cases: left out of `make test-fast`


def test_normal_force_derivative_matches_finite_differences():
    args = (0.1, 0.05, 2.0, 1.5, 3e6, 0.3, 100.0)
    for delta in (1e-9, 1e-6, 5e-5, 3e-4):
        h = 1e-6 * delta
        fd = (normal_force_scalar(delta + h, *args) - normal_force_scalar(delta - h, *args)) / (2 * h)
        assert normal_force_derivative_scalar(delta, *args) == pytest.approx(fd, rel=1e-6)
    assert normal_force_derivative_scalar(1e-12, *args) == pytest.approx(3e6, rel=1e-5)   # k_c as δ → 0⁺


def test_rub_force_jacobian_matches_finite_differences_on_case4():
    """∂(rub force)/∂q from the contact geometry against central differences of rub_forces, with every blade in contact."""
    case = BUILTIN_CASES["case4"]
    rotor = RubbingRotor(load_system(case.system), case)
    geo = rotor.geometry.arrays()
    rng = np.random.default_rng(3)
    q = rotor.static_state()[0] + 1e-6 * rng.normal(size=rotor.n_dof)
    d = rotor.geometry.blade_dofs[0]
    q[d[0]] += 3e-5      # the disk pushed toward +X so that the blades near θ = 0 touch
    q[d[2]] += 1e-3
    for theta in (0.05, 1.52):
        diag = np.zeros((3, len(rotor.blade_slices)))
        rub_forces(theta, rotor.speed, q, geo, np.zeros(rotor.n_dof), diag)
        assert np.any(diag[1] > 0)
        position = np.arange(rotor.n_dof)
        jac = np.zeros((rotor.n_dof, rotor.n_dof))
        rub_force_jacobian(theta, rotor.speed, q, geo, position, jac)
        fd = np.zeros_like(jac)
        for j in range(rotor.n_dof):
            h = 1e-9 if j != d[2] else 1e-7
            fp, fm = np.zeros(rotor.n_dof), np.zeros(rotor.n_dof)
            qp, qm = q.copy(), q.copy()
            qp[j] += h
            qm[j] -= h
            rub_forces(theta, rotor.speed, qp, geo, fp, diag)
            rub_forces(theta, rotor.speed, qm, geo, fm, diag)
            fd[:, j] = (fp - fm) / (2 * h)
        assert np.abs(fd).max() > 1e5
        assert np.abs(jac - fd).max() < 1e-5 * np.abs(fd).max()


def test_rub_coordinates_carry_the_whole_rub_force():
    """g(q) = Cᵀ φ(C q): the force of a state equals that of its projection C⁺C q, and lies in range(Cᵀ)."""
    problem = SteadyProblem(BUILTIN_CASES["case4"], n_harmonics=2)
    rotor = problem.rotor
    q = rotor.static_state()[0] + 2e-5 * np.random.default_rng(4).normal(size=rotor.n_dof)
    q[rotor.geometry.blade_dofs[0, 0]] += 3e-5
    f_full, f_proj = np.zeros(rotor.n_dof), np.zeros(rotor.n_dof)
    diag = np.zeros((3, len(rotor.blade_slices)))
    rub_forces(0.1, rotor.speed, q, rotor.geometry.arrays(), f_full, diag)
    rub_forces(0.1, rotor.speed, problem.pseudo_inverse @ (problem.coupling @ q), rotor.geometry.arrays(), f_proj, diag)
    assert np.abs(f_full).max() > 1.0
    assert np.allclose(f_full, f_proj, rtol=1e-12, atol=1e-12 * np.abs(f_full).max())
    c = problem.coupling
    assert np.allclose(c.T @ (problem.pseudo_inverse.T @ f_full), f_full, atol=1e-12 * np.abs(f_full).max())


def test_case2_steady_state_agrees_with_simulate():
    """Case 2 at H = 30 against simulate's default transient: rotor X 1×, 8×, casing acceleration 8×, blade 1's
    22× and its peak normal force within 1 %. H = 30 stops below the casing's Y resonance (595 Hz = 36 f_r), so
    the solver must warn that its top harmonics hold a share of the energy that is not small."""
    case = BUILTIN_CASES["case2"]
    run = RunOptions(duration=0.5)
    with pytest.warns(UserWarning, match="top three harmonics"):
        steady = fault_features(steady_state(case, n_harmonics=30, run=run))
    timed = fault_features(simulate(case, run))
    for name, order in (("rotor_x", 1), ("rotor_x", 8), ("casing_x_acc", 8), ("blade1_bending", 22)):
        a, b = steady["signals"][name]["harmonics"][order - 1], timed["signals"][name]["harmonics"][order - 1]
        assert a == pytest.approx(b, rel=0.01), (name, order)
    assert steady["blades"][0]["peak_normal_force_n"] == pytest.approx(timed["blades"][0]["peak_normal_force_n"],
                                                                       rel=0.01)


def test_a_steady_record_of_many_revolutions_equals_its_synthesis_at_every_time():
    """The record repeats its first revolution's rows (record_rows): against the channels and the rub
    diagnostics synthesised afresh at each of its times, with the four blades rubbing (case 4)."""
    case = BUILTIN_CASES["case4"]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")    # few harmonics: the top-energy warning is not what this checks
        ds = steady_state(case, n_harmonics=8, run=RunOptions(duration=0.4))
    problem = SteadyProblem(case, n_harmonics=8)
    z, _, hb = problem.solve()
    times = ds["time"].values
    assert ds.sizes["revolution"] >= 6
    _, labels, rows, _ = problem.signals_at(hb, z, hb.full_response(z), times)
    for name in ("rotor_x", "casing_x_acc", "blade1_bending"):
        column = rows[:, labels.index(name)]
        recorded = ds["rotor_x"].values if name == "rotor_x" else (
            ds["casing_x_acc"].values if name == "casing_x_acc" else ds["blade_bending"].values[0])
        assert np.abs(column).max() > 0.0
        assert np.abs(recorded - column).max() <= 1e-9 * np.abs(column).max(), name
    n_blades = ds.sizes["blade"]
    force = rows[:, len(labels) + n_blades:len(labels) + 2 * n_blades].T
    assert force.max() > 0.0
    assert np.abs(ds["normal_force"].values - force).max() <= 1e-9 * force.max()


def test_floquet_multipliers_of_the_rubless_rotor_match_its_modes_under_newmark():
    """Case 1 (no rub): the one-period map's largest multipliers against an independent eigen-solution, the
    frozen-angle modes of studies.modes, each carried over one period by the average-acceleration rule
    (the trapezoidal rule on a linear system: z = (1 + hλ/2)/(1 − hλ/2) per step), which is what keeps
    stiff, damped modes near |z| = 1 at a coarse step."""
    from bladerub.studies.branch import floquet_at
    from bladerub.solvers.modal.eigen import state_matrix
    from bladerub.units import RPM

    case = BUILTIN_CASES["case1"]
    problem = SteadyProblem(case, n_harmonics=4)
    z, _, hb = problem.solve()
    dt = 2e-4
    mu = floquet_at(problem, case.speed_rpm, case.delta0_um, z, RunOptions(dt=dt))
    model = problem.rotor.model
    speed = case.speed_rpm * RPM
    lam = np.linalg.eigvals(state_matrix(model.mass(0.0), model.damping(0.0) + model.gyroscopic(0.0, speed),
                                         model.stiffness(speed)))
    period = 60.0 / case.speed_rpm
    n_steps = int(np.ceil(period / dt))
    h = period / n_steps
    expected = np.sort(np.abs((1 + h * lam / 2) / (1 - h * lam / 2)) ** n_steps)[::-1]
    got = np.sort(np.abs(mu))[::-1]
    assert got[0] < 1
    assert got[:8] == pytest.approx(expected[:8], rel=0.01)


def test_case2_rubbing_solution_called_stable_keeps_a_perturbed_time_integration_on_it():
    """Case 2's steady state (H = 30) is judged by the Floquet multipliers of the integrator's one-period
    map; the integration started on it, nudged by 1e-7 m (and m/s per rad/s), must then come back: the
    nudge shrinks over eight periods at least as fast as |μ|max⁸ allows (times 100 for the transient
    growth of a non-normal map), and the unperturbed start stays on the orbit (the disk's X within 1 % of its 1× amplitude after eight periods)."""
    from bladerub.studies.branch import floquet_at, period_map

    case = BUILTIN_CASES["case2"]
    problem = SteadyProblem(case, n_harmonics=30)
    z, _, hb = problem.solve()
    mu = np.abs(floquet_at(problem, case.speed_rpm, case.delta0_um, z, case.run))
    assert mu.max() < 1        # called stable
    q0, v0 = problem.state_at(hb, z, 0.0)
    n = q0.size
    nudge = np.r_[np.full(n, 1e-7), np.full(n, 1e-7 * hb.speed)] * np.random.default_rng(6).choice([-1, 1], 2 * n)
    advance = period_map(problem, case.speed_rpm, case.delta0_um, case.run, n_periods=8)
    on, beside = advance(np.r_[q0, v0]), advance(np.r_[q0, v0] + nudge)
    assert np.linalg.norm((beside - on)[:n]) < 100 * mu.max() ** 8 * np.linalg.norm(nudge[:n])
    x = problem.rotor.geometry.blade_dofs[0, 0]      # the disk's X
    one_x = np.hypot(*hb.full_response(z)[1:3, x])
    assert abs(on[x] - q0[x]) < 0.01 * one_x


def test_case4_rubbing_solution_called_unstable_is_left_by_time_integration():
    """Case 4 at 3000 rev/min rubbed hard (δ0 = 3.53 mm, through the API: the CLI takes up to 2 mm): the
    rub force (4.4 kN peak) passes the blade's Euler load, and the steady state (H = 10, reached by
    Newton from δ0 = 0.5 mm in steps) has a Floquet multiplier near −1.2 (period doubling, found by
    continuing δ0 at 3.49 mm). Started on it, nudged by 1e-7, the time integration leaves it: the
    disk's X, Y end up more than 20 % of the disk's 1× amplitude away from it within 20 periods
    (a stable point on this branch, δ0 = 3.29 mm, stays 3 % away: H = 10's truncation)."""
    from dataclasses import replace

    from bladerub.studies.branch import floquet_at, period_map

    case = replace(BUILTIN_CASES["case4"], speed_rpm=3000.0)
    problem = SteadyProblem(case, n_harmonics=10)
    z = None
    for delta0_um in (500.0, 1500.0, 2500.0, 3000.0, 3300.0, 3450.0, 3530.0):
        z, _, hb = problem.solve(delta0_um=delta0_um, start=z)
    mu = floquet_at(problem, 3000.0, 3530.0, z, case.run)
    assert abs(mu[0]) > 1.1 and mu[0].real < 0 and abs(mu[0].imag) < 1e-6   # called unstable, through −1
    q0, v0 = problem.state_at(hb, z, 0.0)
    n = q0.size
    nudge = np.r_[np.full(n, 1e-7), np.full(n, 1e-7 * hb.speed)] * np.random.default_rng(7).choice([-1, 1], 2 * n)
    x = period_map(problem, 3000.0, 3530.0, case.run, n_periods=20)(np.r_[q0, v0] + nudge)
    disk = problem.rotor.geometry.blade_dofs[0, :2]
    one_x = np.hypot(*hb.full_response(z)[1:3, disk[0]])
    assert not np.all(np.isfinite(x)) or np.abs(x[disk] - q0[disk]).max() > 0.2 * one_x


@pytest.mark.filterwarnings("ignore:harmonic balance with H")   # H = 10 is short of the casing's resonance here
def test_a_branch_past_the_small_deformation_range_says_so_where_simulate_stops():
    """Case 4 at 3000 rev/min with δ0 continued from 0.5 to 2.5 mm: beyond about 2.2 mm a blade's
    assumed-mode coordinate exceeds ``divergence_limit`` (1 m or rad) on the periodic solution. The branch
    says so (a warning naming the coordinate, ``largest_coordinate`` per point), and a time integration
    of the same equations at the last point stops there as diverged: the same limit, reached by another
    method, which names the same coordinate. At 0.5 mm both are inside it."""
    from dataclasses import replace

    from bladerub.errors import Diverged
    from bladerub.studies.branch import continue_case

    case = replace(BUILTIN_CASES["case4"], speed_rpm=3000.0)
    limit = case.run.divergence_limit
    with pytest.warns(UserWarning, match=r"on blade \d's (elongation|bending|section rotation) coordinate \d, past the limit 1 "):
        branch = continue_case(case, "delta0", 500.0, 2500.0, n_harmonics=10, step=0.2, stability=False)
    reach = branch.largest_coordinate.values
    assert reach[0] < limit < reach[-1]
    assert branch.delta0_um.values[-1] >= 2500.0
    inside = simulate(replace(case, delta0_um=500.0), RunOptions(duration=0.02, transient=0.02))
    assert np.abs(inside.final_q.values).max() < limit
    with pytest.raises(Diverged) as stopped:
        simulate(replace(case, delta0_um=float(branch.delta0_um.values[-1])), RunOptions(duration=0.2, transient=0.2))
    # a finite state past the limit, named, and the cause points at the steady state's reach
    assert stopped.value.finite and "blade 1's section rotation coordinate 1" in str(stopped.value)
    assert "small deformations" in stopped.value.cause and "largest_coordinate" in stopped.value.cause


def test_branch_signals_taken_during_the_continuation_equal_branch_datasets_own():
    """continue_case records each point's signals while its condensation is at hand; branch_dataset computing them
    afresh from the branch's states (its own earlier output, compared) gives the same, point for point, and each
    point solves the harmonic balance at its own speed (Newton there from its state stays on it)."""
    import warnings

    from bladerub.solvers.periodic.continuation import Branch
    from bladerub.studies.branch import branch_dataset, continue_case

    case = BUILTIN_CASES["case2"]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")   # H = 6 is too few, and says so
        br = continue_case(case, "speed", 950.0, 1010.0, n_harmonics=6, step=0.3, stability=False)
        problem = SteadyProblem(case, 6, top_speed_rpm=1010.0)
        again = branch_dataset(problem, case, "speed", Branch(list(br.speed_rpm.values), list(br.state.values),
                                                      list(br.tangent_parameter.values), list(br.newton_iterations.values)),
                               case.run, False)
    assert br.sizes["point"] >= 3
    for name in ("order_amplitude", "peak_normal_force", "top_energy_fraction", "largest_coordinate"):
        np.testing.assert_array_equal(br[name].values, again[name].values)
    for speed, z in zip(br.speed_rpm.values, br.state.values):
        z_again, iterations, _ = problem.solve(speed_rpm=float(speed), start=z)
        assert iterations <= 1 and np.abs(z_again - z).max() <= 1e-8 * np.abs(z).max()
