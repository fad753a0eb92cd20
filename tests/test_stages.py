"""Several bladed stages: the two system-file forms, the assembly, and the modes of the two-stage preset."""

import copy
import tomllib
from pathlib import Path

import numpy as np
import pytest

from bladerub.errors import ConfigError
from bladerub.model.assembly import build_model
from bladerub.model.case import RunOptions, load_case
from bladerub.model.system import System, load_system
from bladerub.post.features import fault_features
from bladerub.store.presets import read_text
from bladerub.studies.modes import natural_modes
from bladerub.studies.simulate import simulate

EXAMPLES = Path(__file__).parent.parent / "examples"
RIG = tomllib.loads(read_text("test-rig")[0])


pytestmark = pytest.mark.slow   # two-stage runs against the dense reference: left out of `make test-fast`


def rig_in_the_stage_form() -> dict:
    """The test rig written with its blades and casing inside its first [[disks]] entry."""
    d = copy.deepcopy(RIG)
    blades, casing = d.pop("blades"), d.pop("casing")
    assert blades.pop("disk") == 1
    d["disks"][0].update(blades=blades, casing=casing)
    return d


def test_the_stage_form_of_the_rig_is_the_same_system_with_the_same_matrices():
    old, new = load_system("test-rig"), System.from_dict(rig_in_the_stage_form())
    assert old == new and len(new.stages) == 1 and new.casing == old.casing
    a, b = build_model(old), build_model(new)
    for name in ("mass_const", "stiffness_const", "damping_const", "gyroscopic_per_speed"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    np.testing.assert_array_equal(a.mass(0.3), b.mass(0.3))


def test_the_two_forms_do_not_mix_and_a_casing_needs_blades():
    mixed = rig_in_the_stage_form()
    mixed["casing"] = mixed["disks"][0]["casing"]
    with pytest.raises(ConfigError, match=r"^casing"):
        System.from_dict(mixed)
    bare = rig_in_the_stage_form()
    del bare["disks"][0]["blades"]
    with pytest.raises(ConfigError, match=r"disks\[0\]\.casing"):
        System.from_dict(bare)
    too_long = rig_in_the_stage_form()
    too_long["disks"][0]["blades"]["length"] = 0.2
    with pytest.raises(ConfigError, match=r"disks\[0\]\.blades\.length.*disks\[0\]\.casing\.radius"):
        System.from_dict(too_long)
    named_disk = rig_in_the_stage_form()
    named_disk["disks"][0]["blades"]["disk"] = 1   # implied by where the table sits
    with pytest.raises(ConfigError, match=r"disks\[0\]\.blades\.disk"):
        System.from_dict(named_disk)


def test_two_stage_preset_has_its_stages_blades_and_casings():
    system = load_system("two-stage")
    assert [s.blades.count for s in system.stages] == [12, 16] and system.n_blades == 28
    assert [d.node for d in system.stage_disks] == [4, 6]
    assert [s.casing.radius for s in system.stages] == [0.1805, 0.1605]
    assert [b.length for b in system.stages[1].blades.blades].count(0.049) == 1
    model = build_model(system)
    dofs = model.dofs
    blade = dofs.part == "blade"
    assert set(dofs.number[blade & (dofs.stage == 1)]) == set(range(1, 13))
    assert set(dofs.number[blade & (dofs.stage == 2)]) == set(range(13, 29))
    # each blade body sits on its own stage's disk node
    for (body, idx), bm in zip(model.bodies[len(system.disks):], model.blade_models):
        assert idx[0] in (6 * 3, 6 * 5)


def test_two_stage_system_written_back_is_the_same_system(tmp_path):
    from bladerub.model.serialise import save_system

    system = load_system("two-stage")
    path = save_system(system, tmp_path / "two.toml")
    assert load_system(str(path)) == system
    assert "[disks.blades]" in path.read_text() and "\n[blades]" not in path.read_text()


def cantilever_frequency_hz(blade) -> float:
    """First bending frequency of a uniform Euler-Bernoulli cantilever, β₁L = 1.87510."""
    m = blade.material
    return 1.87510**2 / (2 * np.pi) * np.sqrt(m.youngs_modulus * blade.thickness**2 / (12 * m.density)) / blade.length**2


def test_two_stage_blade_families_are_told_apart_by_stage():
    system = load_system("two-stage")
    ds = natural_modes(system, 0.0, count=40)
    for stage, tuned_blade, expected_count in ((1, 0, 12 - 3), (2, 0, 16 - 3 - 1)):
        # modes of the blades alone leave the disk at rest: cyclic symmetry couples only nodal
        # diameters 0 and 1 to the disk node, so 3 of a tuned stage's modes move the rotor; a
        # mistuned blade (stage 2's blade 5) takes one more out of the degenerate family
        blade = system.stages[stage - 1].blades.blades[tuned_blade]
        family = ds.where((ds.family == "blade-blade") & (ds.mode_stage == stage), drop=True)
        assert family.sizes["mode"] == expected_count
        # at rest, each is the cantilever's first bending (3 assumed modes: +0.2 % above Euler-Bernoulli)
        np.testing.assert_allclose(family.frequency_hz.values, cantilever_frequency_hz(blade), rtol=5e-3)
        assert (family.stage_blade_energy_share.sel(stage=stage).values > 0.999).all()
    # the lowest modes are the rotor's own, with no stage
    assert ds.mode_stage.values[0] == 0 and ds.family.values[0] == "lateral"
    assert list(ds.blade_stage.values) == [1] * 12 + [2] * 16


# ----------------------------------------------------------------------------- simulation
def small_two_stage(tmp_path) -> str:
    """The two-stage preset with 5 and 6 blades of 2 assumed modes: small enough for the dense reference."""
    text = read_text("two-stage")[0]
    for old, new in (("count = 12", "count = 5"), ("count = 16", "count = 6"), ("n_modes = 3", "n_modes = 2")):
        assert old in text
        text = text.replace(old, new)
    path = tmp_path / "small-two-stage.toml"
    path.write_text(text)
    return str(path)


def test_compiled_integrator_equals_the_dense_reference_on_two_stages(tmp_path):
    case_path = tmp_path / "case.toml"
    case_path.write_text(f'system = "{small_two_stage(tmp_path)}"\nspeed_rpm = 3000\ndelta0_um = 30\n'
                         'rubbing_blades = {1 = [1, 3], 2 = "all"}\n')
    case = load_case(str(case_path))
    assert case.rubbing_blades == (1, 3, 6, 7, 8, 9, 10, 11)
    runs = [simulate(case, RunOptions(duration=0.02, transient=0.004, dt=2e-5, output_every=2, integrator=kind))
            for kind in ("compiled", "reference")]
    fast, reference = runs
    assert reference.normal_force.sel(blade=[1, 6]).values.max(axis=1).min() > 0   # both stages rub
    for name, da in reference.data_vars.items():
        if "time" in da.dims:
            scale = np.abs(da.values).max()
            assert np.abs(fast[name].values - da.values).max() <= 1e-9 * scale, name


def test_a_rub_in_stage_2_loads_only_stage_2s_blades_and_casing():
    case = load_case(str(EXAMPLES / "two-stage-rub.toml"))
    ds = simulate(case, RunOptions(duration=0.02, transient=0.01, dt=2e-5, output_every=2))
    stage1, stage2 = (ds.blade_stage == 1).values, (ds.blade_stage == 2).values
    assert stage1.sum() == 12 and stage2.sum() == 16
    assert not ds.normal_force.values[stage1].any() and not ds.tangential_force.values[stage1].any()
    assert (ds.normal_force.values[stage2].max(axis=1) > 1.0).sum() >= 14    # all but the short blade 5
    # stage 1's casing is moved by nothing but a rub: it stays exactly at rest; stage 2's is pushed
    assert not ds.stage_casing_x.sel(stage=1).values.any() and not ds.stage_casing_y.sel(stage=1).values.any()
    assert np.abs(ds.stage_casing_x.sel(stage=2).values).max() > 1e-7
    # the casing signals the features read are those of the rubbing stage
    assert ds.attrs["casing_stage"] == 2
    np.testing.assert_array_equal(ds.casing_x_acc.values, ds.stage_casing_x_acc.sel(stage=2).values)
    features = fault_features(ds)
    assert features["blade_passing_orders"] == [12, 16] and features["blade_passing_order"] == 16
    # stage 1's casing, which nothing may rub, sits concentric: its blades stay their 0.5 mm gap clear, give or
    # take the disk's whirl and the tips' stretch (before: the casing was offset by δ0 too, and they reached 30 µm in)
    gap = 0.1805 - (0.120 + 0.060)
    whirl = np.hypot(ds.disk_x.sel(stage=1).values, ds.disk_y.sel(stage=1).values).max()
    stretch = np.abs(ds.blade_elongation.values[stage1]).max()
    assert -gap - whirl - stretch <= ds.penetration.values[stage1].min()
    assert ds.penetration.values[stage1].max() <= -gap + whirl + stretch < -0.9 * gap
    assert list(ds.casing_offset.values) == [0.0, pytest.approx(0.1605 - (0.110 + 0.050) + 30e-6, abs=1e-15)]
    assert np.isnan(ds.stage_delta0_um.sel(stage=1)) and ds.stage_delta0_um.sel(stage=2) == 30.0
    assert list(ds.stage_disk_node.values) == [4, 6] and list(ds.node.values) == [4, 6]
    # the feature table reports per stage and picks a rubbing blade to show
    assert features["blade_signal"] == "blade13_bending" and features["signals"]["blade13_bending"]["stage"] == 2
    assert [(b["stage"], b["stage_blade"], b["may_rub"]) for b in features["blades"]] == \
        [(1, i, False) for i in range(1, 13)] + [(2, i, True) for i in range(1, 17)]
    first, second = features["stages"]
    assert (first["delta0_um"], first["casing_offset_um"], first["rubbing_blades"], first["peak_normal_force_n"]) == \
        (None, 0.0, [], 0.0)
    assert second["delta0_um"] == 30.0 and second["rubbing_blades"] == list(range(13, 29))
    assert second["casing_offset_um"] == pytest.approx(530.0) and second["peak_normal_force_n"] > 1.0
    # "near natural" is the nearest of all the modes, not of a list cut at the 24th (894 Hz here)
    every = natural_modes(load_system("two-stage"), 3000.0, count=None)
    fixed = np.concatenate([every.stationary_hz.values.ravel(), ds.casing_frequency_hz.values.ravel()])
    fixed = fixed[np.isfinite(fixed)]
    peaks = [p for name in ("rotor_x", "casing_x_acc") for p in features["signals"][name]["peaks"]]
    assert max(p["frequency_hz"] for p in peaks) > 1000.0
    for p in peaks:
        assert p["near_natural_hz"] == fixed[np.argmin(np.abs(fixed - p["frequency_hz"]))], p
