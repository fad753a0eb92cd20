"""The harmonic balance's rub kernels on the compact vector (contact.compact_state) against the
same kernels on the whole rotor state, the path they replace: the force, the Jacobian and the diagnostics at random
states and angles, on the test rig's case 4 (4 blades rubbing), the compressor with blades 1, 2, 3 and 25 rubbing
(two stages, most blades not rubbing) and case 4 on a pretwisted rig (whose W blocks the kernels read)."""

from dataclasses import replace

import numpy as np
import pytest

from bladerub.contact.law import ANGLE, NORMAL, rub_samples, rubbing_blades
from bladerub.model.case import BUILTIN_CASES, Case
from bladerub.contact.compact_state import compact_geometry, kernel_dofs
from bladerub.studies.steady import SteadyProblem
from test_pretwisted_rotor import twisted_rig  # tests/ is on sys.path under pytest

CASES = {"case4": lambda: BUILTIN_CASES["case4"],
         "compressor": lambda: Case("compressor", "compressor", 10500.0, 50.0, (1, 2, 3, 25)),
         "pretwisted": lambda: replace(BUILTIN_CASES["case4"], system=twisted_rig())}
N_SAMPLES = 400


@pytest.fixture(scope="module", params=list(CASES))
def problem(request):
    return SteadyProblem(CASES[request.param](), n_harmonics=4)


def random_states(problem: SteadyProblem, seed: int):
    """Angles θ and states q (N, n_dof) in the span of the rub coordinates (what the harmonic balance's C⁺z is),
    each near the static state with its disks pushed toward +X and twisted, half of the angles putting a rubbing
    blade near its casing's near side (ϑ ≈ 0), the others anywhere."""
    rotor, rng = problem.rotor, np.random.default_rng(seed)
    geo = rotor.geometry
    q = rotor.static_state()[0] + 1e-6 * rng.normal(size=(N_SAMPLES, rotor.n_dof))
    for disk in np.unique(geo.blade_dofs[geo.blade_dofs[:, 3] >= 0], axis=0):
        q[:, disk[0]] += rng.uniform(0.0, 3e-5, N_SAMPLES)
        if disk[2] >= 0:
            q[:, disk[2]] += 1e-3 * rng.normal(size=N_SAMPLES)
    blades = rng.choice(rubbing_blades(geo.arrays()), N_SAMPLES)
    near = -geo.blade_real[blades, ANGLE] + rng.uniform(-0.1, 0.1, N_SAMPLES)
    theta = np.where(np.arange(N_SAMPLES) % 2 == 0, near, rng.uniform(0.0, 2.0 * np.pi, N_SAMPLES))
    return theta, q @ problem.coupling.T @ problem.pseudo_inverse.T


def full_samples(problem: SteadyProblem, geometry: tuple, theta: np.ndarray, q: np.ndarray):
    """rub_samples on the whole state, as the harmonic balance called it before the compact vector."""
    n, nt, nb = problem.rotor.n_dof, problem.touched.size, geometry[1].size
    force, jac, diagnostics = np.zeros((theta.size, n)), np.zeros((theta.size, nt, nt)), np.zeros((theta.size, 3, nb))
    rub_samples(theta, problem.rotor.speed, q, geometry, problem.position, force, jac, diagnostics)
    return force, jac, diagnostics


def test_the_compact_kernels_give_the_whole_states_force_jacobian_and_diagnostics_bit_for_bit(problem):
    geo, n = problem.rotor.geometry, problem.rotor.n_dof
    theta, q = random_states(problem, 5)
    force, jac, diagnostics = full_samples(problem, geo.arrays(), theta, q)
    rubbing = rubbing_blades(geo.arrays())
    touching = diagnostics[:, NORMAL, rubbing] > 0.0
    assert np.all(touching.any(axis=0))   # every rubbing blade, at some of the angles
    dofs = kernel_dofs(geo, problem.touched)
    assert np.array_equal(dofs, problem.kernel_dofs) and dofs.size < n
    assert np.all(force[:, np.setdiff1d(np.arange(n), dofs)] == 0.0)
    for blades in (np.arange(geo.blade_start.size), rubbing):   # the record's geometry, and Newton's
        compact = compact_geometry(geo, dofs, n, blades).arrays()
        c_force, c_jac = np.zeros((theta.size, dofs.size)), np.zeros_like(jac)
        c_diagnostics = np.zeros((theta.size, 3, blades.size))
        rub_samples(theta, problem.rotor.speed, q[:, dofs], compact, problem.kernel_position, c_force, c_jac,
                    c_diagnostics)
        np.testing.assert_array_equal(c_force, force[:, dofs])
        np.testing.assert_array_equal(c_jac, jac)
        np.testing.assert_array_equal(c_diagnostics, diagnostics[:, :, blades])


def test_the_harmonic_balances_force_and_contact_samples_equal_the_whole_states(problem):
    """hb.force (with and without its Jacobian) and contact_samples against rub_samples on the whole state C⁺z."""
    hb = problem.at()
    theta, q = random_states(problem, 6)
    z = q @ problem.coupling.T
    force, jac, _ = full_samples(problem, hb.geometry.arrays(), theta, z @ problem.pseudo_inverse.T)
    pinv_touched = problem.pseudo_inverse[problem.touched]
    phi, dphi = hb.force(theta, z, True)
    scale = np.abs(force @ problem.pseudo_inverse).max()
    assert scale > 1.0
    np.testing.assert_allclose(phi, force @ problem.pseudo_inverse, rtol=0.0, atol=1e-14 * scale)
    expected = pinv_touched.T @ jac @ pinv_touched
    np.testing.assert_allclose(dphi, expected, rtol=0.0, atol=1e-14 * np.abs(expected).max())
    np.testing.assert_array_equal(hb.force(theta, z, False)[0], phi)
    coef = np.random.default_rng(7).normal(scale=1e-5, size=(2 * problem.n_harmonics + 1) * hb.nz)
    coef[:hb.nz] = z[0]
    z_t = hb.samples(coef)
    expected = full_samples(problem, hb.geometry.arrays(), hb.theta, z_t @ problem.pseudo_inverse.T)[2]
    np.testing.assert_array_equal(problem.contact_samples(hb, coef), expected)


def test_a_steady_problem_is_freed_without_the_cyclic_collector():
    """The problem keeps its HarmonicBalance, whose force closure must not hold the problem: a cycle kept each
    condensation (50 MB at H = 40 on case 4) alive until the collector ran, and the process grew by as much a call."""
    import gc
    import weakref

    gc.collect()
    gc.disable()
    try:
        problem = SteadyProblem(BUILTIN_CASES["case4"], n_harmonics=4)
        hb = problem.at()
        hb.force(hb.theta[:8], np.zeros((8, hb.nz)))
        alive = weakref.ref(problem)
        del problem, hb
        assert alive() is None
    finally:
        gc.enable()
