"""The rub-force law and the contact geometry."""

import numpy as np
import pytest

from bladerub.model.system import load_system
from bladerub.contact.law import (CASING_STIFFNESS, PENETRATION, SMALL_TWIST, RubLaw, normal_force, rub_diagnostics, rub_forces,
                                 rub_forces_bounded, stays_clear)
from bladerub.model.case import BUILTIN_CASES
from bladerub.contact.rubbing_rotor import RubbingRotor

LAW = RubLaw(length=0.122, root_radius=0.1, bending_stiffness=2e11 * 0.00475 * 0.006654**3 / 12,
             mass_per_length=7800 * 0.00475 * 0.006654, casing_stiffness=3e6, friction=0.2)


@pytest.mark.parametrize("speed", [0.0, 103.3, 300.0])
def test_no_force_without_penetration(speed):
    assert np.all(normal_force(np.array([-1e-3, -1e-9, 0.0]), LAW, speed) == 0.0)


@pytest.mark.parametrize("speed", [0.0, 103.3, 300.0])
def test_small_penetration_limit_is_casing_stiffness(speed):
    for delta in (1e-10, 1e-9, 1e-8):
        assert normal_force(delta, LAW, speed) / delta == pytest.approx(LAW.casing_stiffness, rel=2e-3)


def test_force_grows_and_softens_with_penetration():
    d = np.linspace(1e-7, 1e-4, 50)
    f = normal_force(d, LAW, 103.3)
    assert np.all(np.diff(f) > 0)
    assert np.all(f <= LAW.casing_stiffness * d * (1 + 1e-12))  # the blade's flexibility softens the contact


def test_undeformed_rotor_penetrates_delta0_at_theta_zero_only():
    rig = load_system("test-rig")
    rotor = RubbingRotor(rig, BUILTIN_CASES["case4"])
    q = np.zeros(rotor.n_dof)
    angles = np.linspace(0, 2 * np.pi, 73)
    delta = np.array([rotor.penetration(a / rotor.speed, q)[0] for a in angles])
    assert delta[0] == pytest.approx(50e-6, abs=1e-12)
    assert delta.max() == pytest.approx(50e-6, abs=1e-12)
    # contact only on the arc where (g0 + δ0) cos ϑ > g0, around ϑ = 0
    g0 = 2e-3
    np.testing.assert_array_equal(delta > 0, (g0 + 50e-6) * np.cos(angles) > g0)
    np.testing.assert_allclose(delta, (g0 + 50e-6) * np.cos(angles) - g0, atol=1e-15)


def test_single_blade_case_limits_contact_to_blade_1():
    rig = load_system("test-rig")
    rotor = RubbingRotor(rig, BUILTIN_CASES["case2"])
    q = np.zeros(rotor.n_dof)
    for t in np.linspace(0, 1 / 16.44, 40):
        f = rotor.contact_force(t, q, q)
        assert np.all(rotor.last_contact[1, 1:] == 0.0)
    # blade 1 sees contact when it sits at the rub arc (t = 0), with the casing pushed outward
    f = rotor.contact_force(0.0, q, q)
    assert rotor.last_contact[1, 0] > 0
    assert f[rotor.casing_dofs[0]] > 0


def test_a_blade_bound_clear_of_the_casing_is_found_out_of_contact_by_the_rub_law():
    # stays_clear lets the compiled loop skip a rub evaluation: wherever it says no blade can touch at
    # q + c·s, the rub law itself (sines, cosines) must find every penetration there negative
    rotor = RubbingRotor(load_system(BUILTIN_CASES["case4"].system), BUILTIN_CASES["case4"])
    geometry, n = rotor.geometry.arrays(), rotor.mass_h.shape[1]
    rng = np.random.default_rng(7)
    q0 = rotor.static_state()[0]
    force, at_q, there = np.zeros(n), np.zeros((3, 4)), np.zeros((3, 4))
    verdicts = []
    for _ in range(400):
        q = q0 + rng.standard_normal(n) * 10.0 ** rng.uniform(-6, -4)
        step = rng.standard_normal(n) * 10.0 ** rng.uniform(-7, -3)
        rub_forces(0.3, 100.0, q, geometry, force, at_q)
        if (at_q[PENETRATION] > 0).any():
            continue
        clear = stays_clear(q, step, 1.0, geometry, at_q)
        touching = rub_forces(0.3, 100.0, q + step, geometry, force, there)
        verdicts.append(clear)
        if clear:
            assert not touching and (there[PENETRATION] < 0).all()
    assert any(verdicts) and not all(verdicts)   # both outcomes met: the bound is neither vacuous nor always off


def test_the_bounded_rub_law_gives_the_exact_force_and_penetrations_that_bound_the_exact_ones_from_above():
    # rub_forces_bounded skips the sine and cosine of a blade a bound shows clear: the force and the touching blades'
    # diagnostics must be rub_forces' to the bit, a skipped blade's penetration a negative bound above the exact one
    rotor = RubbingRotor(load_system(BUILTIN_CASES["case4"].system), BUILTIN_CASES["case4"])
    geometry, n = rotor.geometry.arrays(), rotor.mass_h.shape[1]
    rng = np.random.default_rng(11)
    q0 = rotor.static_state()[0]
    exact, bounded, at_exact, at_bounded = np.zeros(n), np.zeros(n), np.zeros((3, 4)), np.zeros((3, 4))
    skipped = touched = 0
    for i in range(400):
        q = q0 + rng.standard_normal(n) * 10.0 ** rng.uniform(-6, -4)
        theta = rng.uniform(0.0, 2 * np.pi) + (2 * np.pi * rng.integers(1, 10**5) if i % 2 else 0.0)
        touching = rub_forces(theta, 100.0, q, geometry, exact, at_exact)
        assert rub_forces_bounded(theta, np.cos(theta), np.sin(theta), 100.0, q, geometry, bounded,
                                  at_bounded) == touching
        assert np.array_equal(bounded, exact) and np.array_equal(at_bounded[1:], at_exact[1:])
        differ = at_bounded[PENETRATION] != at_exact[PENETRATION]
        assert np.all(at_bounded[PENETRATION][differ] < 0.0)
        assert np.all(at_bounded[PENETRATION][differ] >= at_exact[PENETRATION][differ])
        skipped += differ.sum()
        touched += touching
    assert touched > 0 and skipped > 400       # both kinds met; most blades face away from the casing's near side


def test_the_recordings_rub_diagnostics_are_the_rub_laws_to_rounding():
    # rub_diagnostics takes e(θ + α + θZ) by the angles' addition and θZ's series (a twist below SMALL_TWIST) instead of
    # a sine and cosine per blade: its penetrations and forces against rub_forces', a twist beyond the series too
    rotor = RubbingRotor(load_system(BUILTIN_CASES["case4"].system), BUILTIN_CASES["case4"])
    geometry, n = rotor.geometry.arrays(), rotor.mass_h.shape[1]
    twists = sorted({d for d in geometry[0][:, 2] if d >= 0})
    rng = np.random.default_rng(12)
    q0 = rotor.static_state()[0]
    exact, at_exact, recorded = np.zeros(n), np.zeros((3, 4)), np.zeros((3, 4))
    touched = 0
    for i in range(400):
        q = q0 + rng.standard_normal(n) * 10.0 ** rng.uniform(-6, -4)
        q[twists] = rng.choice([1e-7, 0.5 * SMALL_TWIST, 3 * SMALL_TWIST]) * rng.standard_normal(len(twists))
        theta = rng.uniform(0.0, 2 * np.pi) + (2 * np.pi * rng.integers(1, 10**5) if i % 2 else 0.0)
        touched += rub_forces(theta, 100.0, q, geometry, exact, at_exact)
        rub_diagnostics(theta, np.cos(theta), np.sin(theta), 100.0, q, geometry, recorded)
        # rub_forces rounds the angle θ + α + θZ (by up to 1.1e-16 |θ|, θ up to 6e5 rad here) before its sine and
        # cosine, on offsets of a few mm: that, and 1e-17 m, is the difference allowed; the forces' k_c times it
        allowed = 1.2e-16 * (abs(theta) + 10.0) * 5e-3 + 1e-17
        np.testing.assert_allclose(recorded[PENETRATION], at_exact[PENETRATION], rtol=0, atol=allowed)
        np.testing.assert_allclose(recorded[1:], at_exact[1:], rtol=1e-12, atol=2 * geometry[4][:, CASING_STIFFNESS].max() * allowed)
    assert touched > 0
