"""The paper's five cases (Table 6) on the reconstructed rig: features of Table 7 and Sects. 4.1-4.3.

Each case runs once (about 15 s) and is shared by the tests. Where the reconstructed rig does
not reproduce the paper, the test pins what the model gives; docs/rubbing.md says why.
"""

from dataclasses import replace
from functools import lru_cache

import numpy as np
import pytest

from bladerub.model.assembly import node_dofs
from bladerub.model.system import load_system
from bladerub.solvers.periodic.forced_response import periodic_response
from bladerub.post.features import fault_features
from bladerub.post.signals import harmonic_amplitudes
from bladerub.model.case import BUILTIN_CASES, RunOptions
from bladerub.contact.rubbing_rotor import RubbingRotor
from bladerub.studies.simulate import simulate


pytestmark = pytest.mark.slow   # whole cases or studies: left out of `make test-fast`


@lru_cache(maxsize=None)
def run(name: str, delta0_um: float | None = None, dt: float | None = None):
    case = BUILTIN_CASES[name]
    if delta0_um is not None:
        case = replace(case, delta0_um=delta0_um)
    options = RunOptions() if dt is None else RunOptions(dt=dt, output_every=int(round(RunOptions().dt
                                                                                       * RunOptions().output_every / dt)))
    ds = simulate(case, options)
    return ds, fault_features(ds)


def peak_orders(features, signal):
    return [p["order"] for p in features["signals"][signal]["peaks"]]


def harmonics(features, signal):
    return np.array(features["signals"][signal]["harmonics"])


def test_case1_lateral_response_is_synchronous_and_matches_harmonic_balance():
    ds, features = run("case1")
    for name in ("rotor_x",):
        h = harmonics(features, name)
        assert np.all(h[1:] < 0.01 * h[0])
    dt = float(ds.time[1] - ds.time[0])
    hy = harmonic_amplitudes(ds.rotor_y.values, dt, int(ds.attrs["revolutions"]), 20)
    assert np.all(hy[1:] < 0.01 * hy[0])
    # the frequency-domain steady state of the same linear, time-periodic system
    rotor = RubbingRotor(load_system("test-rig"), BUILTIN_CASES["case1"])
    q = periodic_response(rotor.mass_h, rotor.damping_h, rotor.stiffness_h, rotor.force_h, rotor.speed)
    x, y = rotor._position[node_dofs(9)][:2]
    assert harmonics(features, "rotor_x")[0] == pytest.approx(2 * abs(q[1][x]), rel=0.01)
    assert hy[0] == pytest.approx(2 * abs(q[1][y]), rel=0.01)
    assert ds.normal_force.values.max() == 0.0


def test_case2_single_blade_amplifications():
    ds, f = run("case2")
    assert 8 in peak_orders(f, "rotor_x")          # near the conical modes, 132.9 Hz
    assert 8 in peak_orders(f, "casing_x_acc")     # near the casing's 123.3 Hz
    assert 22 in peak_orders(f, "blade1_bending")  # near the blade modes, 364.7-371.3 Hz
    # the paper has 10 f_r in torsion; the rig's torsional mode, 156.5 Hz = 9.52 f_r, sits between
    # 9 and 10, and the model's top is 9 with 10 close behind
    torsion = harmonics(f, "rotor_theta_z")
    assert np.argmax(torsion[4:15]) + 5 == 9
    assert torsion[9] > 0.9 * torsion[8]
    blades = f["blades"]
    assert blades[0]["peak_normal_force_n"] > 0 and all(b["peak_normal_force_n"] == 0 for b in blades[1:])


def test_case3_single_blade_amplifications_match_table7():
    _, f = run("case3")
    assert 5 in peak_orders(f, "rotor_x")
    assert 6 in peak_orders(f, "rotor_theta_z")
    assert 5 in peak_orders(f, "casing_x_acc")
    assert 15 in peak_orders(f, "blade1_bending")


def test_case3_rubs_harder_than_case2():
    """Sect. 4.2: at the higher speed the rubbing level, and the normal force, rise."""
    assert run("case3")[1]["blades"][0]["peak_normal_force_n"] > run("case2")[1]["blades"][0]["peak_normal_force_n"]


def test_case4_blade_passing_frequency_and_multiples_dominate():
    _, f = run("case4")
    # the three largest harmonics above 1×: BPF multiples, and in torsion also 9 f_r near the
    # torsional mode (156.5 Hz), as Table 7 lists for case 4
    for signal, extra in (("rotor_x", set()), ("casing_x_acc", set()), ("rotor_theta_z", {9})):
        h = harmonics(f, signal)
        top = np.argsort(h[1:])[::-1][:3] + 2
        assert all(n % 4 == 0 or n in extra for n in top), (signal, top)
    for signal in ("casing_x_acc", "rotor_theta_z"):
        assert {4, 8, 12, 16, 20, 24} <= set(peak_orders(f, signal)), signal
    assert 22 in peak_orders(f, "blade1_bending")


def test_case4_rub_severity_follows_the_whirl():
    """Blade 1 most, blades 2 and 4 alike and moderate, blade 3 least (Sect. 4.3, Fig. 17)."""
    _, f = run("case4")
    peak = [b["peak_normal_force_n"] for b in f["blades"]]
    assert peak[0] > max(peak[1], peak[3]) and min(peak[1], peak[3]) > peak[2] > 0
    assert peak[1] == pytest.approx(peak[3], rel=0.02)


def test_case5_all_blades_rub_at_80um_and_blade3_least_at_50um():
    """The paper has blade 3 free of contact at 50 µm; the model's whirl is too small for that
    (docs/rubbing.md), so at 50 µm blade 3 rubs least, and at 80 µm all four rub harder."""
    _, f50 = run("case5")
    _, f80 = run("case5", delta0_um=80.0)
    p50 = [b["peak_normal_force_n"] for b in f50["blades"]]
    p80 = [b["peak_normal_force_n"] for b in f80["blades"]]
    assert np.argmin(p50) == 2 and np.argmax(p50) == 0
    assert all(p > 0 for p in p80)
    assert all(b > a for a, b in zip(p50, p80))
    assert 15 in peak_orders(f50, "blade1_bending")
    assert {4, 8, 12, 16} <= set(peak_orders(f50, "casing_x_acc"))


def test_the_five_cases_settle_period_one_after_their_default_transients():
    """Each case's transient is sized from its slowest decaying mode (the rig's torsional mode, 156.5 Hz,
    σ = 20.8 1/s: 0.44 s), and each record has settled to a period-1 orbit by the samples' settle test."""
    for name in BUILTIN_CASES:
        ds, f = run(name)
        assert f["response"]["kind"] == "period-1" and f["response"]["settled"], (name, f["response"])
        assert "156.5 Hz torsional" in f["transient"], name
        f_r = BUILTIN_CASES[name].speed_rpm / 60
        assert float(ds.time[0]) * f_r == pytest.approx(np.ceil(np.log(1e4) / 20.8 * f_r) + 1 / 256, abs=1e-6), name


def test_case4_converged_in_dt():
    """Halving dt changes the peak normal force and the 1× and BPF amplitudes by less than 1 %."""
    _, coarse = run("case4")
    _, fine = run("case4", dt=RunOptions().dt / 2)
    assert fine["blades"][0]["peak_normal_force_n"] == pytest.approx(coarse["blades"][0]["peak_normal_force_n"], rel=0.01)
    for signal in ("rotor_x", "casing_x_acc", "rotor_theta_z", "blade1_bending"):
        for order in (1, 4, 8):
            assert fine["signals"][signal]["harmonics"][order - 1] == pytest.approx(
                coarse["signals"][signal]["harmonics"][order - 1], rel=0.01, abs=1e-12), (signal, order)
