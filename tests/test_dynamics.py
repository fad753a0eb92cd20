"""The nonlinear-dynamics toolkit against systems whose answer is known independently.

The Duffing oscillator x'' + k x' - x + x³ = Γ cos ωt with k = 0.3, ω = 1.2 goes through period
doubling to chaos as Γ grows: period 1 at Γ = 0.20, period 2 at 0.28, period 4 at 0.29, chaos at
0.50 (Jordan & Smith, Nonlinear Ordinary Differential Equations, 4th ed., Oxford 2007, Sect.
13.3, after Guckenheimer & Holmes 1983, Sect. 2.2). It is integrated here with scipy, apart from
the package's integrators.
"""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from bladerub.post.dynamics import classify_response, full_spectrum, poincare_samples, zero_one_test

DUFFING_ROUTE = {0.20: "period-1", 0.28: "period-2", 0.29: "period-4", 0.50: "chaotic"}


pytestmark = pytest.mark.slow   # reference ODE integrations: left out of `make test-fast`


def test_full_spectrum_of_forward_and_backward_circles():
    dt, n = 1e-3, 4000
    t = dt * np.arange(n)
    f = 25.0                                  # a whole number of cycles in the record
    for direction, radius in ((+1, 3.0), (-1, 2.0)):
        freq, forward, backward = full_spectrum(radius * np.cos(2 * np.pi * f * t),
                                                direction * radius * np.sin(2 * np.pi * f * t), dt)
        on, off = (forward, backward) if direction > 0 else (backward, forward)
        i = int(np.argmax(on))
        assert freq[i] == pytest.approx(f) and on[i] == pytest.approx(radius, rel=1e-9)
        assert off.max() < 1e-9 * radius
    # an ellipse: semi-axes a, b split into (a + b)/2 forward and (a - b)/2 backward
    _, forward, backward = full_spectrum(3.0 * np.cos(2 * np.pi * f * t), 1.0 * np.sin(2 * np.pi * f * t), dt)
    assert forward.max() == pytest.approx(2.0, rel=1e-9) and backward.max() == pytest.approx(1.0, rel=1e-9)


def test_poincare_samples_on_the_grid_and_between_it():
    f_r, per_rev = 10.0, 50
    t = np.arange(20 * per_rev) / (f_r * per_rev)
    x = np.cos(2 * np.pi * f_r * t + 0.4)
    times, values = poincare_samples(t, x, f_r)
    np.testing.assert_array_equal(times * f_r, np.round(times * f_r))
    np.testing.assert_allclose(values, np.cos(0.4), atol=1e-12)
    _, between = poincare_samples(t, x, f_r, angle_deg=90.0 + 0.5 * 360 / per_rev)   # half a sample off
    np.testing.assert_allclose(between, np.cos(0.4 + np.pi / 2 + np.pi / per_rev), atol=1e-5)
    _, rate = poincare_samples(t, x, f_r, derivative=1)
    np.testing.assert_allclose(rate[1:-1], -2 * np.pi * f_r * np.sin(0.4), rtol=1e-4)   # inside the record


def test_duffing_period_doubling_route_to_chaos_is_classified():
    gammas = np.array(list(DUFFING_ROUTE))
    omega, per_period, skip, record = 1.2, 32, 120, 120
    period = 2 * np.pi / omega

    def rhs(t, s):
        x, v = s[:len(gammas)], s[len(gammas):]
        return np.concatenate([v, -0.3 * v + x - x**3 + gammas * np.cos(omega * t)])

    times = period * np.arange(skip * per_period, (skip + record) * per_period) / per_period
    sol = solve_ivp(rhs, (0.0, times[-1]), np.r_[np.ones(len(gammas)), np.zeros(len(gammas))], method="DOP853",
                    rtol=1e-9, atol=1e-11, t_eval=times)
    dt = period / per_period
    for i, (gamma, expected) in enumerate(DUFFING_ROUTE.items()):
        x, v = sol.y[i], sol.y[len(gammas) + i]
        samples = np.column_stack([x[::per_period], v[::per_period]])
        got = classify_response(samples, x, dt, 1.0 / period)
        assert got["kind"] == expected, (gamma, got)


def test_two_incommensurate_tones_are_quasi_periodic_with_the_second_frequency():
    f_r, per_rev, revolutions = 10.0, 64, 200
    t = np.arange(revolutions * per_rev) / (f_r * per_rev)
    f_q = np.sqrt(2) * f_r
    x = np.cos(2 * np.pi * f_r * t) + 0.3 * np.cos(2 * np.pi * f_q * t)
    y = np.sin(2 * np.pi * f_r * t) + 0.3 * np.sin(2 * np.pi * f_q * t)
    samples = np.column_stack([poincare_samples(t, s, f_r)[1] for s in (x, y)])
    got = classify_response(samples, x, t[1] - t[0], f_r)
    assert got["kind"] == "quasi-periodic"
    assert got["frequency_hz"] == pytest.approx(f_q, rel=2e-3)
    assert got["zero_one_k"] < 0.5


def test_zero_one_test_separates_the_logistic_map_from_a_cycle():
    """The logistic map x → r x (1 - x): chaotic at r = 3.9, a 2-cycle at r = 3.2 (May, Nature 261, 1976)."""
    def orbit(r, n=600):
        x, out = 0.3, []
        for _ in range(200 + n):
            x = r * x * (1 - x)
            out.append(x)
        return np.array(out[200:])

    assert zero_one_test(orbit(3.9)) > 0.8
    assert zero_one_test(orbit(3.2) + 1e-3 * np.cos(2.0 * np.arange(600))) < 0.2


def test_response_figure_draws_the_poincare_section_and_full_spectrum_of_a_small_result(tmp_path):
    from bladerub.model.case import BUILTIN_CASES, RunOptions
    from bladerub.post.plotting import plot_response
    from bladerub.post.features import fault_features
    from bladerub.studies.simulate import simulate

    from dataclasses import replace

    ds = simulate(replace(BUILTIN_CASES["case4"], output_nodes=(4,)), RunOptions(duration=0.3, transient=0.1))
    features = fault_features(ds)
    assert ds.sizes["revolution"] == ds.attrs["revolutions"]
    # an orbit's full spectrum at every recorded node; the main node's is the rotor's
    assert set(features["node_orbits"]) == {"4", "9"}
    assert features["node_orbits"]["9"] == {k: features["rotor_orbit"][k]
                                            for k in ("forward_harmonics", "backward_harmonics")}
    assert features["node_orbits"]["4"] != features["node_orbits"]["9"]
    fig = plot_response(ds, features)
    ax = next(a for a in fig.axes if any(line.get_gid() == "poincare" for line in a.get_lines()))
    assert features["response"]["kind"] in ax.get_title()
    spectrum = next(a for a in fig.axes if any(line.get_gid() == "forward" for line in a.get_lines()))
    forward = next(line for line in spectrum.get_lines() if line.get_gid() == "forward")
    backward = next(line for line in spectrum.get_lines() if line.get_gid() == "backward")
    # the unbalance whirls forward: the 1× line is forward, far above its backward image
    at_one = np.argmin(np.abs(forward.get_xdata() - 1.0))
    assert forward.get_ydata()[at_one] > 10 * backward.get_ydata()[at_one]
    fig.savefig(tmp_path / "response.png", dpi=60)
