"""The blade model's range: tip deflection, section rotation and rub force against hand computations.

The rig's blade (preset test-rig): L = 122 mm, width 4.75 mm, thickness 6.654 mm along its
bending, steel E = 200 GPa. By hand: I = 4.75e-3 × (6.654e-3)³ / 12 = 1.1662e-10 m⁴,
EI = 23.32 N m², and the clamped-free Euler load π²EI/(4L²) = 230.2 / 0.059536 = 3866 N; a quarter
of it, the default limit of the compressive rub force, is 967 N. A tip force P bends a cantilever
to v(L) = PL³/(3EI) with the section turned by ψ(L) = PL²/(2EI): ψ(L) = 1.5 v(L)/L.
"""

import json
import warnings
from dataclasses import replace

import numpy as np
import pytest

from bladerub.errors import ConfigError
from bladerub.model.blade import euler_load
from bladerub.model.case import BUILTIN_CASES, ModelRange, RunOptions, load_case
from bladerub.model.system import load_system

HAND_EULER_N = np.pi**2 * 2.0e11 * (4.75e-3 * 6.654e-3**3 / 12) / (4 * 0.122**2)


def test_the_euler_load_of_the_rigs_blade_by_hand():
    assert HAND_EULER_N == pytest.approx(3866.4, abs=0.1)
    for blade in load_system("test-rig").blades.blades:
        assert euler_load(blade) == pytest.approx(HAND_EULER_N, rel=1e-12)


def test_the_limits_load_from_a_case_file_as_from_python(tmp_path):
    path = tmp_path / "case.toml"
    path.write_text('speed_rpm = 986.4\ndelta0_um = 50.0\nrubbing_blades = "all"\n'
                    '[model_range]\ntip_deflection_share = 0.1\neuler_load_share = 0.5\n', encoding="utf-8")
    case = load_case(str(path))
    assert case.run == RunOptions(model_range=ModelRange(tip_deflection_share=0.1, euler_load_share=0.5))
    assert case.run.model_range.section_rotation_rad == 0.1           # the default where not given
    assert load_case("case4").run.model_range == ModelRange(0.05, 0.1, 0.25)
    for text, field in (("tip_deflection_share = -0.1", "model_range.tip_deflection_share"),
                        ('section_rotation_rad = "0.1"', "model_range.section_rotation_rad"),
                        ("stress_share = 1.0", "model_range.stress_share")):
        path.write_text(f"speed_rpm = 986.4\n[model_range]\n{text}\n", encoding="utf-8")
        with pytest.raises(ConfigError) as info:
            load_case(str(path))
        assert info.value.field == field


def run(delta0_um: float):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        from bladerub.studies.simulate import ModelRangeWarning, simulate

        ds = simulate(replace(BUILTIN_CASES["case4"], delta0_um=delta0_um), RunOptions(duration=0.3))
    return ds, [str(w.message) for w in caught if issubclass(w.category, ModelRangeWarning)]


def limits(ds, **changes):
    """The result held to other limits (the check reads them from the result, as a run records them)."""
    held = ds.copy()
    held.attrs["model_range"] = json.dumps({**json.loads(ds.attrs["model_range"]), **changes})
    return held


@pytest.mark.slow
def test_a_run_inside_the_range_is_quiet_and_one_past_each_limit_is_warned_about():
    from bladerub.post.features import fault_features, model_range_check

    inside, said = run(50.0)
    assert said == [] and fault_features(inside)["model_range"]["warnings"] == []
    check = model_range_check(inside)
    assert all(b["euler_load_n"] == pytest.approx(HAND_EULER_N) for b in check["blades"])
    assert check["root_stress"].startswith("not checked")
    # 1 mm of interference: about 1.2 kN on each blade, 10 mm of tip bending, 0.13 rad at the tip
    past, said = run(1000.0)
    check = model_range_check(past)
    for b, entry in enumerate(check["blades"]):
        # the largest |v(L)| and F_n over every step (the recorded blade_bending and normal_force are band-limited)
        v = max(past.blade_bending_max.values[b].max(), -past.blade_bending_min.values[b].min())
        assert entry["tip_deflection_share"] == pytest.approx(v / 0.122) and entry["tip_deflection_share"] > 0.05
        assert entry["euler_load_share"] == pytest.approx(past.normal_force_max.values[b].max() / HAND_EULER_N)
        assert entry["euler_load_share"] > 0.25 and entry["section_rotation_rad"] > 0.1
        # the section rotation of a tip-loaded cantilever: 1.5 v(L)/L
        assert entry["section_rotation_rad"] == pytest.approx(1.5 * v / 0.122, rel=0.05)
    assert len(said) == 3 * 4 and said == check["warnings"]
    # each limit alone: with the other two out of reach, only its own warning, for every blade
    far = {"tip_deflection_share": 1.0, "section_rotation_rad": 1.0, "euler_load_share": 1.0}
    for name, word in (("tip_deflection_share", "tip deflection"), ("section_rotation_rad", "section rotation"),
                       ("euler_load_share", "Euler load")):
        alone = model_range_check(limits(past, **{**far, name: json.loads(past.attrs["model_range"])[name]}))
        assert len(alone["warnings"]) == 4 and all(word in w for w in alone["warnings"]), name
    # a limit just above what the run reached is quiet, just below it warns
    top = max(b["euler_load_share"] for b in check["blades"])
    assert not model_range_check(limits(past, **{**far, "euler_load_share": 1.001 * top}))["warnings"]
    assert len(model_range_check(limits(past, **{**far, "euler_load_share": 0.999 * top}))["warnings"]) == 1


@pytest.mark.slow
def test_the_simulate_command_warns_and_writes_the_check_to_features_json(tmp_path, capsys):
    from bladerub.cli import main

    case = tmp_path / "deep.toml"
    case.write_text('system = "test-rig"\nspeed_rpm = 986.4\ndelta0_um = 1000.0\nrubbing_blades = "all"\n'
                    "[model_range]\nsection_rotation_rad = 0.5\n", encoding="utf-8")
    out = tmp_path / "run"
    assert main(["simulate", str(case), "--out", str(out), "--duration", "0.3", "--quiet"]) == 0
    captured = capsys.readouterr()
    assert "bladerub: warning: blade 1: tip deflection" in captured.err
    assert "section rotation" not in captured.err                   # its limit was raised to 0.5 rad
    assert "PAST THE BLADE MODEL'S RANGE" in captured.out
    features = json.loads((out / "features.json").read_text())
    assert features["model_range"]["limits"]["section_rotation_rad"] == 0.5
    assert len(features["model_range"]["warnings"]) == 2 * 4
