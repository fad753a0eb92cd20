"""The 1× unbalance response with the twist held and with it free, against closed forms.

An eccentric disk (mass m, eccentricity e) on a Jeffcott rotor spinning at Ω whirls, with its
twist held by a constant-speed drive, as X = 2 Re(X̂ e^{iΩt}), |2X̂| = meΩ²/|Z|, Z = k(Ω) − mΩ²
(k(Ω) the shaft in series with the damped bearings), lagging the unbalance by β = arg Z; the drive
supplies the torque meΩ²A sin β that the whirl's damping draws.

With the twist free, the linearised equations (the disk at angle Ωt + φ, cos(Ωt + φ) ≈ cos Ωt −
φ sin Ωt) have a periodic steady state only where that mean torque vanishes: the free twist turns
the unbalance by a constant φ0 until the response is in phase with it (or against it), which in
the linearised force e(1 + iφ0) takes φ0 = tan β and gives |2X̂| = meΩ²/|Re Z|: the undamped
response, 1/|cos β| times the held one, unbounded at the critical speed. The exact equations have
no such state: turning the unbalance by any φ0 leaves the lag β and the drag torque as they were,
so a free rotor slows down (docs/dynamics.md, "Unbalance response with the twist free").
"""

import numpy as np
import pytest
from scipy.optimize import brentq, minimize_scalar

from bladerub.model.system import load_system
from bladerub.studies.unbalance import unbalance_response
from test_unbalance import CB, DIAMETER, E, ECC, JEFFCOTT, KB, LENGTH, MASS  # tests/ is on sys.path under pytest

RESTRAINT = "[torsional_restraint]\nnode = 1\n"


def stiffness(omega):
    shaft = 48 * E * (np.pi * DIAMETER**4 / 64) / LENGTH**3
    return 1.0 / (1.0 / shaft + 1.0 / (2 * KB + 2j * omega * CB))


def systems(tmp_path):
    assert RESTRAINT in JEFFCOTT
    held_path, free_path = tmp_path / "held.toml", tmp_path / "free.toml"
    held_path.write_text(JEFFCOTT)
    free_path.write_text(JEFFCOTT.replace(RESTRAINT, ""))
    return load_system(str(held_path)), load_system(str(free_path))


def x_amplitude(system, speeds):
    return unbalance_response(system, speeds, nodes=(2,)).amplitude.sel(node=2, direction="X").values


def test_the_free_twist_gives_the_undamped_response_of_the_linearised_equations(tmp_path):
    held_system, free_system = systems(tmp_path)
    # below and above the critical (about 1335 rev/min), apart: the free twist's singular peak is not bracketed
    below, above = np.array([900.0, 1200.0, 1330.0]), np.array([1400.0, 1500.0, 1800.0, 2400.0])
    speeds = np.concatenate([below, above])
    omega = speeds * 2 * np.pi / 60
    z = stiffness(omega) - MASS * omega**2
    held = np.concatenate([x_amplitude(held_system, below), x_amplitude(held_system, above)])
    free = np.concatenate([x_amplitude(free_system, below), x_amplitude(free_system, above)])
    force = MASS * ECC * omega**2
    np.testing.assert_allclose(held, force / np.abs(z), rtol=3e-3)
    # the ratio is 1/|cos β|: under 1 % well below the critical, many times near it; there the closed form's
    # neglected shear and shaft mass (2e-4 of the compliance) count 1/|cos β| times more, as Re Z is small
    amplification = 1 / np.abs(np.cos(np.angle(z)))
    assert np.all(np.abs(free / (force / np.abs(z.real)) - 1) < 3e-3 * amplification)
    ratio = free / held
    assert np.all(np.abs(ratio / amplification - 1) < 3e-3 * amplification)
    assert ratio[0] < 1.01 and ratio[speeds == 1330.0][0] > 4


def test_a_free_twist_critical_is_the_undamped_one_of_the_closed_form_with_an_infinite_amplification_factor(tmp_path):
    """Through the critical the free twist's response is meΩ²/|Re Z|, singular where Re Z(Ω) = 0: located there, its
    amplitude unbounded, its half-power band of zero width (AF infinite: API 617's largest margins); the held
    twist's damped peak keeps the closed form's half-power band."""
    held_system, free_system = systems(tmp_path)
    speeds = np.arange(900.0, 2400.0, 100.0)
    operating = (1600.0, 2000.0)
    free = unbalance_response(free_system, speeds, nodes=(2,), operating_rpm=operating)
    held = unbalance_response(held_system, speeds, nodes=(2,), operating_rpm=operating)

    def z(rpm):
        omega = rpm * 2 * np.pi / 60
        return stiffness(omega) - MASS * omega**2

    undamped = brentq(lambda rpm: z(rpm).real, 1000.0, 2000.0, xtol=1e-9)
    assert free.sizes["critical"] == 2                     # X and Y
    # the closed form neglects the shear and the shaft's mass: 2e-4 of the compliance (first test)
    np.testing.assert_allclose(free.critical_speed_rpm.values, undamped, rtol=3e-4)
    assert np.all(np.isinf(free.critical_peak_amplitude.values))
    assert np.all(np.isinf(free.critical_amplification_factor.values))
    np.testing.assert_array_equal(free.critical_half_power_low_rpm.values, free.critical_speed_rpm.values)
    np.testing.assert_array_equal(free.critical_half_power_high_rpm.values, free.critical_speed_rpm.values)
    np.testing.assert_allclose(free.critical_required_margin_pct.values, 16.0)   # min(16, 17 (1 − 1/(AF − 1.5)))
    np.testing.assert_allclose(free.critical_separation_margin_pct.values,
                               100 * (operating[0] - free.critical_speed_rpm.values) / operating[0])

    # held: the damped peak of meΩ²/|Z| and its half-power points, where it falls to 1/√2 of the peak
    def amplitude(rpm):
        return (rpm * 2 * np.pi / 60) ** 2 / abs(z(rpm))

    peak_rpm = minimize_scalar(lambda rpm: -amplitude(rpm), bounds=(1200.0, 1500.0), method="bounded",
                               options={"xatol": 1e-6}).x
    level = amplitude(peak_rpm) / np.sqrt(2)
    low = brentq(lambda rpm: amplitude(rpm) - level, 900.0, peak_rpm)
    high = brentq(lambda rpm: amplitude(rpm) - level, peak_rpm, 2300.0)
    x = held.isel(critical=np.flatnonzero(held.critical_direction.values == "X")[0])
    assert float(x.critical_amplification_factor) == pytest.approx(peak_rpm / (high - low), rel=3e-3)
    assert np.isfinite(float(x.critical_peak_amplitude))


def test_the_bode_plot_marks_an_undamped_critical_at_its_curve(tmp_path):
    from bladerub.post.unbalance_plots import plot_bode

    _, free_system = systems(tmp_path)
    ds = unbalance_response(free_system, np.arange(900.0, 2400.0, 100.0), nodes=(2,))
    figure = plot_bode(ds)
    marks = [t for t in figure.axes[0].texts if "undamped" in t.get_text()]
    assert len(marks) == 2 and all(np.isfinite(t.xy[1]) for t in marks)
