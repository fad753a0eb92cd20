"""The rub geometry stage by stage (docs/input-files.md, "The rub geometry"): each blade's own gap, each
stage's δ0, the casing offset set by the longest blade that may rub, a concentric casing where none may.

The references are the preset's dimensions (two-stage: stage 1 R_c 0.1805, R_d 0.120, L 0.060 m, so a
0.5 mm gap; stage 2 R_c 0.1605, R_d 0.110, L 0.050 m, 0.5 mm, its blade 5 1 mm shorter, 1.5 mm) and the
undeformed rotor at rest, where δ_i = e_c cos ϑ_i − g_i in closed form.
"""

from __future__ import annotations

import numpy as np
import pytest

from bladerub import Case, ConfigError, load_case
from bladerub.contact.rubbing_rotor import RubbingRotor
from bladerub.model.case import stage_delta0_um
from bladerub.model.system import load_system
from bladerub.studies.modes import modes_reaching
from bladerub.studies.modes import natural_modes

STAGE_1, STAGE_2 = range(1, 13), range(13, 29)
GAP_1, GAP_2, GAP_17 = 0.1805 - (0.120 + 0.060), 0.1605 - (0.110 + 0.050), 0.1605 - (0.110 + 0.049)


def rest_penetration(rotor: RubbingRotor, blade: int) -> float:
    """δ of a blade of the undeformed rotor at rest, turned so that the blade points at +X (ϑ = 0)."""
    angle = np.deg2rad(rotor.system.stages[rotor.blade_stage[blade - 1] - 1].blades.blades[
        blade - 1 - (12 if blade > 12 else 0)].angle_deg)
    return float(rotor.penetration((2 * np.pi - angle) / rotor.speed, np.zeros(rotor.n_dof))[blade - 1])


def two_stage(delta0_um, rubbing_blades) -> RubbingRotor:
    system = load_system("two-stage")
    return RubbingRotor(system, Case("t", system, 3000.0, delta0_um, rubbing_blades))


def test_only_the_rubbing_stage_s_casing_is_offset():
    rotor = two_stage(30.0, {2: "all"})
    assert rotor.stage_delta0_um == (None, 30.0)
    np.testing.assert_allclose(rotor.stage_casing_offset, [0.0, GAP_2 + 30e-6], rtol=0, atol=1e-15)
    # stage 1's casing is concentric: its blades sit their gap away at rest (before: 30 µm into it)
    for blade in STAGE_1:
        assert rest_penetration(rotor, blade) == pytest.approx(-GAP_1, abs=1e-12)
    for blade in STAGE_2:   # the longest rubbing blades go δ0 in, the short blade 5 (17) 1 mm less
        assert rest_penetration(rotor, blade) == pytest.approx(30e-6 - (GAP_17 - GAP_2) * (blade == 17), abs=1e-12)


def test_delta0_by_stage():
    rotor = two_stage({1: 20.0, 2: 40.0}, "all")
    assert rotor.stage_delta0_um == (20.0, 40.0)
    assert rest_penetration(rotor, 1) == pytest.approx(20e-6, abs=1e-12)
    assert rest_penetration(rotor, 13) == pytest.approx(40e-6, abs=1e-12)


def test_the_casing_offset_follows_the_longest_blade_that_may_rub():
    # only stage 2's short blade 5 (17) may rub: it, not its longer neighbours, goes δ0 into the casing
    rotor = two_stage({2: 40.0}, {2: [5]})
    assert rotor.stage_casing_offset[1] == pytest.approx(GAP_17 + 40e-6, abs=1e-15)
    assert rest_penetration(rotor, 17) == pytest.approx(40e-6, abs=1e-12)
    # a longer blade that may not rub reaches 1 mm further, and carries no force
    assert rest_penetration(rotor, 13) == pytest.approx(40e-6 + GAP_17 - GAP_2, abs=1e-12)
    q = np.zeros(rotor.n_dof)
    rotor.contact_force(2 * np.pi / rotor.speed, q, q)
    assert rotor.last_contact[1, 12] == 0.0 and rotor.last_contact[0, 12] > 0


def test_a_case_file_gives_delta0_by_stage_as_python_does(tmp_path):
    path = tmp_path / "case.toml"
    path.write_text('system = "two-stage"\nspeed_rpm = 3000\ndelta0_um = {2 = 40}\nrubbing_blades = {2 = "all"}\n')
    by_file = load_case(str(path))
    by_python = Case("case", "two-stage", 3000.0, {2: 40}, {2: "all"})
    assert by_file == by_python and by_python.delta0_um == ((2, 40.0),)
    assert stage_delta0_um(by_python, load_system("two-stage")) == (None, 40.0)


@pytest.mark.parametrize("delta0, blades, field", [
    ({"1": 40.0}, {"2": "all"}, "delta0_um.1"),       # stage 1 does not rub: its casing is concentric
    ({"2": 40.0}, "all", "delta0_um"),                # stage 1 rubs too, and has no δ0
    ({"3": 40.0}, {"2": "all"}, "delta0_um.3"),       # no stage 3
    ({"2": 5e-5}, {"2": "all"}, "delta0_um.2"),       # metres
    ({"2": "deep"}, {"2": "all"}, "delta0_um.2"),
])
def test_bad_delta0_tables_are_refused_alike_in_a_file_and_in_python(delta0, blades, field, tmp_path):
    import tomli_w

    path = tmp_path / "case.toml"
    path.write_text(tomli_w.dumps({"system": "two-stage", "speed_rpm": 3000.0, "delta0_um": delta0,
                                   "rubbing_blades": blades}))
    with pytest.raises(ConfigError) as by_file:
        load_case(str(path))
    python = {int(k): v for k, v in delta0.items()}
    with pytest.raises(ConfigError) as by_python:
        Case("case", "two-stage", 3000.0, python, {int(k): v for k, v in blades.items()} if isinstance(blades, dict)
             else blades)
    assert by_file.value.field == by_python.value.field == field
    assert str(by_file.value) == str(by_python.value)


def test_the_law_limit_names_the_stage_s_delta0():
    # a stiff, frictionless stage-2 casing brings Eq. (20)'s end δ* down to 0.29 mm
    system = load_system("two-stage").replace(**{"disks[1].casing.contact_stiffness": 1e8,
                                                 "disks[1].casing.friction_coefficient": 0.0})
    RubbingRotor(system, Case("t", system, 3000.0, {1: 400.0, 2: 100.0}, "all"))
    with pytest.raises(ConfigError, match=r"^delta0_um\.2 = 200\.0: expected a penetration well below δ\* = 289"):
        RubbingRotor(system, Case("t", system, 3000.0, {1: 400.0, 2: 200.0}, "all"))


def test_case4_geometry_is_unchanged():
    """One stage, all four blades rubbing: e_c = g0 + δ0 with the rig's 2 mm gap, as the paper's set-up."""
    rotor = RubbingRotor(load_system("test-rig"), load_case("case4"))
    assert rotor.stage_casing_offset[0] == 0.224 - (0.100 + 0.122) + 50e-6
    np.testing.assert_array_equal(rotor.geometry.eccentricity[:, 0], rotor.stage_casing_offset[0])


# ----------------------------------------------------------------------------- the natural frequencies' reach
@pytest.mark.parametrize("name, speed_rpm", [("two-stage", 10500.0), ("two-stage", 3000.0), ("test-rig", 986.4)])
def test_the_natural_frequencies_reach_above_the_top_harmonic(name, speed_rpm):
    """Every mode of the full list below 40 f_r is in the result's list, in each frame, and one lies above."""
    top = 40 * speed_rpm / 60
    reaching = modes_reaching(load_system(name), speed_rpm, top)     # as many modes solved as reach past top
    every = natural_modes(load_system(name), speed_rpm, count=None)
    for frame in ("frequency_hz", "rotating_hz", "stationary_hz"):
        values, got = every[frame].values.ravel(), getattr(reaching, frame).ravel()
        wanted = values[values <= top]
        assert all(np.any(np.abs(got - f) <= 1e-9 * f) for f in wanted), frame
        assert np.nanmax(got) > top, frame
