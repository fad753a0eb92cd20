"""Transients sized from the slowest decaying mode, and the settle test of the once-per-revolution samples.

References, none of them produced by the code under test:

- a lightly damped mode started off equilibrium decays as e^{-ζω_n t} (written out below in closed
  form, on top of a 1× forced response): the issue's 98 Hz mode at 12,000 rev/min, 0.49 f_r, which
  the repeat test alone called period-2 after 50 transient revolutions and quasi-periodic after 0.1 s;
- mass-proportional damping C = αM decays every undamped mode at α/2 exactly, and a torsional mode
  feels no bearing damping: on a Jeffcott rotor the slowest mode's decay is α/2 = ξ1 ω1;
- the paper's case 1 from rest, whose samples decay at the rate the eigenanalysis gives its
  slowest (torsional) mode (a time integration against an eigenvalue problem), and whose default
  transient is that mode's ln(1e4)/σ.
"""

import numpy as np
import pytest

from bladerub.model.assembly import build_model, undamped_frequencies
from bladerub.model.system import load_system
from bladerub.post.dynamics import (REPEAT_TOLERANCE, classify_response, poincare_samples, repeat_differences,
                                    strongest_asynchronous_line)
from bladerub.studies.settling import SETTLE_FACTOR, settling

F_R, PER_REV = 200.0, 64              # 12,000 rev/min
F_MODE, ZETA, START = 98.0, 0.01, 0.05
SIGMA = ZETA * 2 * np.pi * F_MODE      # e^{-ζ ω_n t}
OMEGA_D = 2 * np.pi * F_MODE * np.sqrt(1 - ZETA**2)


def whirl(t0: float, revolutions: int = 100, start: float = START, sigma: float = SIGMA):
    """A forward 1× circle of radius 1 and a forward transient of the mode, started at t = 0 with ``start``:
    (samples at θ = 0, x, dt), recorded from t0 on."""
    dt = 1.0 / (F_R * PER_REV)
    t = t0 + dt * np.arange(revolutions * PER_REV)
    transient = start * np.exp(-sigma * t)
    x = np.cos(2 * np.pi * F_R * t) + transient * np.cos(OMEGA_D * t)
    y = np.sin(2 * np.pi * F_R * t) + transient * np.sin(OMEGA_D * t)
    return np.column_stack([x[::PER_REV], y[::PER_REV]]), x, dt


def repeat_period(samples, scale) -> int:
    """The classification before the settle test: the least n whose samples repeat every n to the tolerance."""
    return next((n for n in range(1, 13) if np.max(repeat_differences(samples, n)) <= REPEAT_TOLERANCE * scale), 0)


def test_a_decaying_mode_near_half_the_speed_is_not_settled_rather_than_period_2():
    samples, x, dt = whirl(t0=50 / F_R)                       # the bifurcation study's 50 transient revolutions
    scale = np.ptp(x)
    assert repeat_period(samples, scale) == 2                 # the repeat test alone: period-2, the report
    got = classify_response(samples, x, dt, F_R, modes=[("the 98 Hz mode", SIGMA), ("a 300 Hz mode", 40.0)])
    assert got["kind"] == "not settled" and not got["settled"]
    assert got["converging_to"] == 1
    assert got["decay_rate_per_s"] == pytest.approx(SIGMA, rel=1e-3)
    assert got["mode"].startswith("the 98 Hz mode")
    # the revolutions it needs, in closed form: the samples still move by Σ of the remaining differences,
    # |λ - 1| a e^{-σt}/(1 - e^{-σT}) with λ = e^{(-σ + iω_d)T} per revolution T, down to the tolerance
    period = 1.0 / F_R
    lam = np.exp((-SIGMA + 1j * OMEGA_D) * period)
    end = (50 + 99) * period
    remaining = abs(lam - 1) * START * np.exp(-SIGMA * end) / (1 - np.exp(-SIGMA * period))
    expected = np.log(remaining / (REPEAT_TOLERANCE * scale)) / (SIGMA * period)
    assert got["revolutions_needed"] == pytest.approx(expected, abs=4)
    # and they are enough: the same record that many revolutions later has settled, half as many not
    later = whirl(t0=(50 + 1.1 * got["revolutions_needed"]) / F_R)
    assert classify_response(*later, F_R)["kind"] == "period-1"
    halfway = whirl(t0=(50 + 0.5 * got["revolutions_needed"]) / F_R)
    assert classify_response(*halfway, F_R)["kind"] == "not settled"


def test_a_short_transient_is_not_called_quasi_periodic_but_an_undamped_mode_is():
    samples, x, dt = whirl(t0=0.1, start=0.5)                 # the 0.1 s transient
    # what the classes were made of before: no repeat, and the decaying mode's line in the spectrum
    assert repeat_period(samples, np.ptp(x)) == 0
    assert strongest_asynchronous_line(x, dt, F_R) == pytest.approx(F_MODE, rel=2e-3)
    got = classify_response(samples, x, dt, F_R)
    assert got["kind"] == "not settled" and got["decay_rate_per_s"] == pytest.approx(SIGMA, rel=1e-3)
    # the same mode without damping never dies out: a torus, quasi-periodic at the mode's frequency
    samples, x, dt = whirl(t0=0.1, sigma=0.0)
    got = classify_response(samples, x, dt, F_R)
    assert got["kind"] == "quasi-periodic" and got["settled"]
    assert got["frequency_hz"] == pytest.approx(F_MODE, rel=2e-3)


def test_a_transient_far_below_the_tolerance_leaves_period_one():
    samples, x, dt = whirl(t0=1.5)                            # e^{-σt} = 1e-4 of the start
    assert classify_response(samples, x, dt, F_R)["kind"] == "period-1"


JEFFCOTT = """
name = "jeffcott"
[materials.light]
density = 1.0
youngs_modulus = 2.0e11
poisson_ratio = 0.3
[shaft]
material = "light"
element_lengths = [0.25, 0.25]
outer_diameters = [0.05, 0.05]
[[bearings]]
node = 1
kx = 1.0e5
ky = 1.0e5
kz = 1.0e7
cx = 70.0
cy = 70.0
cz = 1.0e4
[[bearings]]
node = 3
kx = 1.0e5
ky = 1.0e5
kz = 1.0e7
cx = 70.0
cy = 70.0
cz = 1.0e4
{restraint}
[[disks]]
node = 2
mass = 10.0
polar_inertia = 0.1
diametral_inertia = 0.05
radius = 0.1
[damping]
xi1 = {xi1}
xi2 = {xi2}
"""


def jeffcott(tmp_path, restraint: str = "[torsional_restraint]\nnode = 1", xi1: float = 0.0, xi2: float = 0.0):
    path = tmp_path / "jeffcott.toml"
    path.write_text(JEFFCOTT.format(restraint=restraint, xi1=xi1, xi2=xi2))
    return load_system(str(path))


def test_the_transient_is_sized_from_the_slowest_decaying_mode_of_mass_proportional_damping(tmp_path):
    # Rayleigh's ξ at the first two frequencies in the ratio f1/f2 makes η = 0: C = αM, α = 2ξ1ω1, so every
    # mode decays at α/2 plus what the bearings add; the twist (held at node 1) has no bearing damping
    undamped = build_model(jeffcott(tmp_path))
    f = undamped_frequencies(undamped.mass(), undamped.stiffness())
    f1 = f[0]
    f2 = f[f > f1 * (1 + 1e-6)][0]            # the lateral pair counts once
    xi1 = 0.05
    system = jeffcott(tmp_path, xi1=xi1, xi2=xi1 * f1 / f2)
    model = build_model(system)
    assert abs(model.rayleigh[1]) < 1e-15
    # the first frequency of a Jeffcott rotor in closed form: the disk on the shaft in series with both bearings
    shaft = 48 * 2.0e11 * (np.pi * 0.05**4 / 64) / 0.5**3
    omega_1 = np.sqrt(1.0 / (1.0 / shaft + 1.0 / 2.0e5) / 10.0)
    assert 2 * np.pi * f1 == pytest.approx(omega_1, rel=1e-3)
    sigma = xi1 * omega_1
    for speed in (0.0, 3000.0):
        got = settling(model, speed, max_transient=5.0)
        assert got.slowest.family == "torsional"
        assert got.slowest.decay_rate_per_s == pytest.approx(sigma, rel=1e-3)
        assert got.transient_s == pytest.approx(np.log(1 / SETTLE_FACTOR) / sigma, rel=1e-3)
        assert not got.capped and not got.rigid and not got.unstable
    capped = settling(model, 0.0, max_transient=0.5)
    assert capped.capped and capped.transient_s == 0.5 and "capped at max_transient = 0.5 s" in capped.message()


def test_a_free_twist_is_left_out_and_reported_and_an_undamped_mode_caps_the_transient(tmp_path):
    # no Rayleigh damping: the free twist is a double λ = 0, and the shaft's own torsional modes (about
    # 306 kHz) feel no damping at all, the bearings acting on X, Y and Z only
    system = jeffcott(tmp_path, restraint="")
    got = settling(build_model(system), 0.0, max_transient=5.0)
    assert len(got.rigid) == 1 and all(m.family == "rigid twist" and m.frequency_hz == 0.0 for m in got.rigid)
    assert "rigid-body modes left out" in got.message()
    assert got.slowest.family == "torsional" and got.slowest.frequency_hz > 1e5
    assert got.capped and got.needed_s == np.inf and got.transient_s == 5.0
    assert "never decays" in got.message()


@pytest.mark.slow
def test_case1_from_rest_decays_like_its_slowest_mode_and_its_default_transient_settles():
    from bladerub.model.case import BUILTIN_CASES, RunOptions
    from bladerub.post.dynamics import classify_result
    from bladerub.studies.simulate import simulate

    case = BUILTIN_CASES["case1"]
    ds = simulate(case, RunOptions(duration=1.0, transient=0.0))
    # case 1's slowest mode is the rig's torsional mode, 156.5 Hz, σ = ζω_n from the eigenvalues
    modes = ds.natural_frequency_hz.values, ds.natural_damping_ratio.values, ds.natural_family.values
    torsional = next(2 * np.pi * f * z for f, z, family in zip(*modes) if family == "torsional")
    # from rest, the differences of consecutive samples fall at that mode's rate (a time integration against
    # the eigenvalues) until round-off, within the first half of the record: the record settles
    t, f_r = ds.time.values, case.speed_rpm / 60
    samples = np.column_stack([poincare_samples(t, ds[s].values, f_r)[1] for s in ("rotor_x", "rotor_y")])
    d = repeat_differences(samples, 1) / np.ptp(ds.rotor_x.values)
    falling = np.arange(8, 13)                 # after the faster lateral modes (σ = 35 1/s), above round-off
    assert np.all(d[falling] > 1e-11) and d[falling][0] < 1e-8
    rate = -np.polyfit(falling, np.log(d[falling]), 1)[0] * f_r
    assert rate == pytest.approx(torsional, rel=0.05)
    assert classify_result(ds)["kind"] == "period-1"
    # the default transient: ln(1e4)/σ of that mode, rounded up to whole revolutions
    sized = simulate(case, RunOptions(duration=1.0))
    f_r = case.speed_rpm / 60
    revolutions = np.ceil(np.log(1 / SETTLE_FACTOR) / torsional * f_r)
    assert float(sized.time[0]) == pytest.approx((revolutions + 1 / 256) / f_r, rel=1e-9)
    assert "156.5 Hz torsional" in sized.attrs["transient_sizing_text"]
    assert classify_result(sized)["kind"] == "period-1"
    np.testing.assert_allclose(sized.rotor_x.values[-256:], ds.rotor_x.values[-256:], atol=1e-9 * np.ptp(ds.rotor_x.values))


def test_an_unstable_mode_is_left_out_and_reported(tmp_path):
    # cross-coupled bearings, F_X = -kxy Y, F_Y = -kyx X with kxy = -kyx = q: a follower force that feeds the
    # forward whirl, unstable once 2q exceeds the bearings' damping 2 c ω ≈ 2e4 N/m
    jeffcott(tmp_path, xi1=0.02, xi2=0.02)
    text = (tmp_path / "jeffcott.toml").read_text().replace("cy = 70.0\n", "cy = 70.0\nkxy = 5.0e4\nkyx = -5.0e4\n")
    (tmp_path / "jeffcott.toml").write_text(text)
    system = load_system(str(tmp_path / "jeffcott.toml"))
    got = settling(build_model(system), 1000.0, max_transient=5.0)
    assert got.unstable and all(m.decay_rate_per_s < 0 for m in got.unstable)
    assert got.slowest.decay_rate_per_s > 0 and np.isfinite(got.needed_s)
    assert "UNSTABLE modes left out" in got.message()
