"""Unbalance response of a Jeffcott rotor against its closed form.

A 10 kg disk at mid-span of a light, stiff shaft on two soft damped bearings is a Jeffcott rotor
(Jeffcott, Phil. Mag. 37, 1919) on flexible supports: the disk's mass m on the shaft's mid-span
stiffness k_s = 48EI/L³ in series with the two bearings in parallel, 2(k_b + iΩc_b). Its
unbalance response is A(Ω) = m e Ω² / |k(Ω) − mΩ²|, k(Ω) = 1/(1/k_s + 1/(2k_b + 2iΩc_b)); with
the shaft rigid it is the textbook e r²/√((1 − r²)² + (2ζr)²), ζ = c/(2√(km)), whose half-power
amplification factor is 1/(2ζ) for light damping and whose phase lag is 90° at ω_n. The shaft's
shear flexibility (about 2e-4 of the total compliance) and mass (1e-4 of the disk's) are left out.
"""

import numpy as np
import pytest
from scipy.optimize import brentq, minimize_scalar

from bladerub.cli import main
from bladerub.model.system import load_system
from bladerub.studies.unbalance import required_margin_pct, unbalance_response

MASS, ECC, KB, CB, LENGTH, DIAMETER, E = 10.0, 1e-4, 1.0e5, 70.0, 0.5, 0.05, 2.0e11
JEFFCOTT = f"""
name = "jeffcott"
[materials.light]
density = 1.0
youngs_modulus = {E}
poisson_ratio = 0.3
[shaft]
material = "light"
element_lengths = [{LENGTH / 2}, {LENGTH / 2}]
outer_diameters = [{DIAMETER}, {DIAMETER}]
[[bearings]]
node = 1
kx = {KB}
ky = {KB}
kz = 1.0e7
cx = {CB}
cy = {CB}
[[bearings]]
node = 3
kx = {KB}
ky = {KB}
kz = 1.0e7
cx = {CB}
cy = {CB}
[torsional_restraint]
node = 1
[[disks]]
node = 2
mass = {MASS}
polar_inertia = 0.1
diametral_inertia = 0.05
radius = 0.1
eccentricity = {ECC}
[damping]
xi1 = 0.0
xi2 = 0.0
"""


def closed_form():
    shaft = 48 * E * (np.pi * DIAMETER**4 / 64) / LENGTH**3
    k = 1.0 / (1.0 / (2 * KB) + 1.0 / shaft)
    zeta = 2 * CB / (2 * np.sqrt(k * MASS))
    omega_n = np.sqrt(k / MASS)
    rpm = 60 / (2 * np.pi)

    def amplitude(speed_rpm):
        w = np.asarray(speed_rpm) / rpm
        stiffness = 1.0 / (1.0 / shaft + 1.0 / (2 * KB + 2j * w * CB))
        return MASS * ECC * w**2 / np.abs(stiffness - MASS * w**2)

    return omega_n * rpm, zeta, amplitude


@pytest.fixture(scope="module")
def jeffcott(tmp_path_factory):
    path = tmp_path_factory.mktemp("jeffcott") / "jeffcott.toml"
    path.write_text(JEFFCOTT)
    return str(path)


def test_bode_peak_half_power_band_and_phase_of_a_jeffcott_rotor(jeffcott):
    n_n, zeta, amplitude = closed_form()
    ds = unbalance_response(load_system(jeffcott), np.arange(500.0, 2500.0, 25.0), nodes=(2,),
                            operating_rpm=(1800.0, 2400.0))
    assert ds.sizes["critical"] == 2                     # X and Y: the bearings are isotropic
    peak = minimize_scalar(lambda s: -amplitude(s), bounds=(0.9 * n_n, 1.2 * n_n), method="bounded",
                           options={"xatol": 1e-6}).x
    top = amplitude(peak)
    low = brentq(lambda s: amplitude(s) - top / np.sqrt(2), 0.5 * n_n, peak)
    high = brentq(lambda s: amplitude(s) - top / np.sqrt(2), peak, 1.5 * n_n)
    for c in ds.critical.values:
        got = ds.sel(critical=c)
        assert float(got.critical_speed_rpm) == pytest.approx(peak, rel=2e-3)
        assert float(got.critical_peak_amplitude) == pytest.approx(top, rel=2e-3)
        assert float(got.critical_half_power_low_rpm) == pytest.approx(low, rel=2e-3)
        assert float(got.critical_half_power_high_rpm) == pytest.approx(high, rel=2e-3)
        # the half-power amplification factor of light damping, 1/(2ζ)
        assert float(got.critical_amplification_factor) == pytest.approx(1 / (2 * zeta), rel=0.02)
        assert float(got.critical_separation_margin_pct) == pytest.approx(100 * (1800 - peak) / 1800, rel=2e-3)
    # amplitude along the whole curve, and the phase lag through resonance
    np.testing.assert_allclose(ds.amplitude.sel(node=2, direction="X").values, amplitude(ds.speed_rpm.values),
                               rtol=3e-3)
    lag = ds.phase_lag_deg.sel(node=2, direction="X")
    assert float(lag.interp(speed_rpm=n_n)) == pytest.approx(90.0, abs=1.0)
    assert float(lag[0]) < 15 and float(lag[-1]) > 165
    # Y lags X by a quarter turn: the orbit is a forward circle
    np.testing.assert_allclose((ds.phase_lag_deg.sel(direction="Y") - ds.phase_lag_deg.sel(direction="X")).values
                               % 360, 90.0, atol=0.5)


def test_required_separation_margins_of_api_617():
    assert required_margin_pct(2.0, below=True) == 0.0
    assert required_margin_pct(3.5, below=True) == pytest.approx(8.5)
    assert required_margin_pct(3.5, below=False) == pytest.approx(18.5)
    assert required_margin_pct(100.0, below=True) == 16.0 and required_margin_pct(100.0, below=False) == 26.0


@pytest.mark.slow
def test_unbalance_response_command_prints_the_criticals_and_draws_bode_and_polar(jeffcott, tmp_path, capsys):
    out = tmp_path / "ub"
    assert main(["unbalance-response", jeffcott, "--speeds-rpm", "500:2500:50", "--nodes", "2",
                 "--operating-rpm", "1800:2400", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    n_n, zeta, _ = closed_form()
    assert "AF" in text and f"{1 / (2 * zeta):.1f}"[:2] in text
    for name in ("unbalance.nc", "bode.png", "polar.png"):
        assert (out / name).stat().st_size > 5_000
    assert main(["unbalance-response", jeffcott, "--speeds-rpm", "500:2500:50", "--nodes", "7",
                 "--out", str(out)]) == 2
    assert "nodes" in capsys.readouterr().err


def test_bode_and_polar_figures_draw_the_linear_curves_and_a_runup_track(jeffcott, tmp_path):
    import xarray as xr

    from bladerub.post.unbalance_plots import plot_bode, plot_polar

    ds = unbalance_response(jeffcott, np.arange(800.0, 2000.0, 50.0), nodes=(2,))
    bins = np.array([900.0, 1200.0, 1500.0])
    runup = xr.Dataset({"order_amplitude": (("signal", "speed_bin_rpm", "order"), np.full((1, 3, 1), 1e-4)),
                        "order_phase_lag_deg": (("signal", "speed_bin_rpm", "order"), [[[10.0], [90.0], [170.0]]])},
                       coords={"signal": ["rotor_x"], "speed_bin_rpm": bins, "order": [1]}, attrs={"output_node": 2})
    fig = plot_bode(ds, runup=runup)
    amplitude_axes, phase_axes = fig.axes
    gids = {line.get_gid() for line in amplitude_axes.get_lines()}
    assert {"bode_2X", "bode_2Y", "runup", "critical_0", "critical_1"} <= gids
    track = next(line for line in amplitude_axes.get_lines() if line.get_gid() == "runup")
    np.testing.assert_allclose(track.get_ydata(), 100.0)          # µm
    np.testing.assert_allclose(phase_axes.get_lines()[-1].get_ydata(), [10.0, 90.0, 170.0])
    fig.savefig(tmp_path / "bode.png", dpi=50)
    polar = plot_polar(ds)
    line = next(line for line in polar.axes[0].get_lines() if line.get_gid() == "polar_2X")
    radius = np.hypot(line.get_xdata(), line.get_ydata())
    np.testing.assert_allclose(radius, ds.amplitude.sel(node=2, direction="X").values * 1e6)
    polar.savefig(tmp_path / "polar.png", dpi=50)


# Bearings tabled against speed: stiffer in Y than in X, kxy = −kyx rising with the speed, the damping
# falling; between 500 and 3000 rev/min the stiffness changes by 2.4x, so that coefficients frozen at
# 0 rev/min put the critical speeds 30 % low.
TABLE_RPM = [0.0, 1000.0, 2000.0, 3000.0]
TABLES = {"kxx": [1.0e5, 1.4e5, 2.0e5, 2.4e5], "kyy": [1.5e5, 2.0e5, 2.6e5, 3.0e5],
          "kxy": [0.0, 2.0e3, 4.0e3, 6.0e3], "kyx": [0.0, -2.0e3, -4.0e3, -6.0e3],
          "cxx": [80.0, 75.0, 70.0, 65.0], "cyy": [90.0, 85.0, 80.0, 75.0]}
POISSON = 0.3


def tabled_jeffcott_text(tables=TABLES, table_rpm=TABLE_RPM) -> str:
    bearing = "".join(f"{k} = {v}\n" for k, v in tables.items())
    # a shaft of 1e-7 of the disk's mass: the closed form's massless shaft
    text = JEFFCOTT.replace("poisson_ratio = 0.3", f"poisson_ratio = {POISSON}").replace("density = 1.0", "density = 1e-4")
    old = f"kx = {KB}\nky = {KB}\nkz = 1.0e7\ncx = {CB}\ncy = {CB}\n"
    assert text.count(old) == 2
    return text.replace(old, f"speeds_rpm = {table_rpm}\n{bearing}kz = 1.0e7\n")


def tabled_jeffcott_phasors(speed_rpm: float) -> np.ndarray:
    """The disk's (X, Y) phasors, x(t) = Re(X e^{iΩt}), of the Jeffcott rotor on the tabled bearings.

    The massless Timoshenko shaft (mid-span compliance L³/48EI + L/4κGA, κ = 6(1+ν)/(7+6ν) for a solid
    section) in series with the two bearings in parallel, each of dynamic stiffness K(Ω) + iΩC(Ω) (2 × 2,
    its coefficients interpolated in the table): K_eff = (I/k_s + (2(K + iΩC))⁻¹)⁻¹, and
    (K_eff − mΩ²) X = m e Ω² (1, −i), the unbalance force m e Ω² (cos Ωt, sin Ωt).
    """
    w = speed_rpm * 2 * np.pi / 60
    c = {k: np.interp(speed_rpm, TABLE_RPM, v) for k, v in TABLES.items()}
    bearing = np.array([[c["kxx"] + 1j * w * c["cxx"], c["kxy"]], [c["kyx"], c["kyy"] + 1j * w * c["cyy"]]])
    area, inertia = np.pi * DIAMETER**2 / 4, np.pi * DIAMETER**4 / 64
    kappa, shear_modulus = 6 * (1 + POISSON) / (7 + 6 * POISSON), E / (2 * (1 + POISSON))
    compliance = LENGTH**3 / (48 * E * inertia) + LENGTH / (4 * kappa * shear_modulus * area)
    k_eff = np.linalg.inv(compliance * np.eye(2) + np.linalg.inv(2 * bearing))
    return np.linalg.solve(k_eff - MASS * w**2 * np.eye(2), MASS * ECC * w**2 * np.array([1.0, -1j]))


def test_unbalance_response_takes_the_bearings_at_each_speed_against_a_closed_form(tmp_path):
    """Bearings whose coefficients are tabled against speed (anisotropic, cross-coupled) are taken at each
    speed: amplitude and phase lag of X and Y along the curve, and the critical speeds, against the
    closed-form Jeffcott rotor on those bearings. (The code before took every speed's bearings at 0 rev/min:
    its criticals came 25-27 % low, its amplitudes off by up to 4.6 times.)"""
    path = tmp_path / "tabled.toml"
    path.write_text(tabled_jeffcott_text())
    speeds = np.arange(500.0, 3000.0, 20.0)
    ds = unbalance_response(str(path), speeds, nodes=(2,))
    want = np.array([tabled_jeffcott_phasors(s) for s in speeds])
    got = ds.amplitude.sel(node=2).values
    np.testing.assert_allclose(got, np.abs(want), rtol=1e-5)     # measured 1.6e-7
    lag = np.degrees(-np.angle(want))
    np.testing.assert_allclose((ds.phase_lag_deg.sel(node=2).values - lag + 180) % 360 - 180, 0.0, atol=1e-3)
    # each curve's peaks where the closed form's are (X's and Y's split by the anisotropy)
    for d, name in enumerate(("X", "Y")):
        closed = [minimize_scalar(lambda s: -abs(tabled_jeffcott_phasors(s)[d]), bounds=(speeds[i - 1], speeds[i + 1]),
                                  method="bounded", options={"xatol": 1e-3}).x
                  for i in range(1, len(speeds) - 1) if np.abs(want[i, d]) > np.abs(want[[i - 1, i + 1], d]).max()]
        found = ds.critical_speed_rpm.values[ds.critical_direction.values == name]
        assert len(closed) == len(found) >= 1
        np.testing.assert_allclose(np.sort(found), closed, rtol=1e-4)


def small_anisotropic_two_stage(tmp_path) -> str:
    """The two-stage preset with 5 and 6 blades of 2 modes on the compressor preset's speed-tabled bearings
    (kxx ≠ kyy, kxy = −kyx rising with speed): small enough for the dense Hill solve."""
    from bladerub.store.presets import read_text

    text = read_text("two-stage")[0]
    for old, new in (("count = 12", "count = 5"), ("count = 16", "count = 6"), ("n_modes = 3", "n_modes = 2")):
        text = text.replace(old, new)
    compressor = read_text("compressor")[0]
    bearings = compressor[compressor.index("[[bearings]]"):compressor.index("[torsional_restraint]")]
    text = text[:text.index("[[bearings]]")] + bearings.replace("node = 12", "node = 9") + \
        text[text.index("[torsional_restraint]"):]
    path = tmp_path / "anisotropic-two-stage.toml"
    path.write_text(text)
    return str(path)


@pytest.mark.parametrize("name, method", [("test-rig", "rotating-frame"), ("anisotropic-two-stage", "hill")])
def test_unbalance_phasors_are_the_dense_hill_solve_of_the_model_built_at_each_speed(name, method, tmp_path):
    """Each speed's phasors against periodic_response (the whole Hill system, dense) on build_model(system,
    speed)'s equations: the rig's isotropic bearings take the rotating frame's static solve, the tabled
    anisotropic ones the hubs' Schur complement."""
    from bladerub.model.assembly import build_model, node_dofs
    from bladerub.solvers.periodic.forced_response import periodic_response
    from bladerub.studies.unbalance import LinearUnbalanceResponse

    system = load_system(small_anisotropic_two_stage(tmp_path) if method == "hill" else name)
    nodes = (4, 9) if name == "test-rig" else (4, 6)
    response = LinearUnbalanceResponse(system, nodes, n_harmonics=3, top_speed_rpm=12000.0)
    for speed_rpm in (1500.0, 7990.0, 12000.0):
        model = build_model(system, speed_rpm)
        speed = speed_rpm * np.pi / 30
        q = periodic_response(*model.equation_harmonics(speed), speed, 3)[1]
        position = np.full(len(model.dofs_full), -1)
        position[model.free] = np.arange(model.n_dof)
        want = np.array([q[position[node_dofs(n)][:2]] for n in nodes])
        got = response.phasors(speed_rpm)
        assert response.methods[speed_rpm] == method
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-8 * np.abs(want).max())


# Bearings isotropic at some speeds only: kyy ≠ kxx between 1,000 and 3,000 rev/min, cyy ≠ cxx between 2,000
# and 4,000, kxy = −kyx (which the rotating frame keeps constant) rising from 3,000 on.
PART_ISOTROPIC_RPM = [0.0, 1000.0, 2000.0, 3000.0, 4000.0, 5000.0]
PART_ISOTROPIC = {"kxx": [1.0e5, 1.4e5, 2.0e5, 2.4e5, 2.4e5, 2.4e5], "kyy": [1.0e5, 1.4e5, 2.6e5, 2.4e5, 2.4e5, 2.4e5],
                  "kxy": [0.0, 0.0, 0.0, 0.0, 6.0e3, 6.0e3], "kyx": [0.0, 0.0, 0.0, 0.0, -6.0e3, -6.0e3],
                  "cxx": [80.0, 80.0, 80.0, 70.0, 70.0, 70.0], "cyy": [80.0, 80.0, 80.0, 90.0, 70.0, 70.0]}


def test_unbalance_path_follows_bearings_isotropic_at_some_speeds_only_against_the_dense_hill_solve(tmp_path):
    """The rotating frame's check is prepared once per study (the speeds' shared parts) with the bearings
    taken at each speed: at every speed the path is the one the bearings' coefficients there call for (the
    rotating frame exactly where kxx = kyy, kxy = −kyx, cxx = cyy, interpolated in the table; the Hill system
    where only K or only D is anisotropic), and the phasors are the dense Hill solve's of build_model(system,
    speed). Rayleigh damping makes ζ and η change with the bearings too."""
    from bladerub.model.assembly import build_model, node_dofs
    from bladerub.solvers.periodic.forced_response import periodic_response
    from bladerub.studies.unbalance import LinearUnbalanceResponse

    path = tmp_path / "part-isotropic.toml"
    path.write_text(tabled_jeffcott_text(PART_ISOTROPIC, PART_ISOTROPIC_RPM).replace(
        "xi1 = 0.0\nxi2 = 0.0", "xi1 = 0.01\nxi2 = 0.02"))
    system = load_system(str(path))
    response = LinearUnbalanceResponse(system, (2,), n_harmonics=3, top_speed_rpm=5000.0)
    speeds = [500.0, 1000.0, 1500.0, 2500.0, 3000.0, 3500.0, 4000.0, 4500.0]
    for speed_rpm in speeds:
        c = {k: np.interp(speed_rpm, PART_ISOTROPIC_RPM, v) for k, v in PART_ISOTROPIC.items()}
        isotropic = c["kxx"] == c["kyy"] and c["kxy"] == -c["kyx"] and c["cxx"] == c["cyy"]
        model = build_model(system, speed_rpm)
        speed = speed_rpm * np.pi / 30
        q = periodic_response(*model.equation_harmonics(speed), speed, 3)[1]
        position = np.full(len(model.dofs_full), -1)
        position[model.free] = np.arange(model.n_dof)
        want = q[position[node_dofs(2)][:2]]
        got = response.phasors(speed_rpm)[0]
        assert response.methods[speed_rpm] == ("rotating-frame" if isotropic else "hill"), speed_rpm
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-8 * np.abs(want).max())
    assert [response.methods[s] for s in speeds].count("rotating-frame") == 4     # 500, 1000, 4000, 4500
