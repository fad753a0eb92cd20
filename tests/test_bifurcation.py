"""Bifurcation studies on the sweep machinery: classes, continuation, resuming, the figure."""

import numpy as np
import pytest
import xarray as xr

from bladerub.cli import main
from bladerub.errors import ConfigError
from bladerub.model.case import BUILTIN_CASES, RunOptions
from bladerub.post.dynamics_plots import plot_bifurcation
from bladerub.studies.bifurcation import BifurcationStudy, class_ranges, run_bifurcation, study_cases
from bladerub.studies.simulate import simulate


pytestmark = pytest.mark.slow   # bifurcation studies: left out of `make test-fast`


def test_a_linear_rotor_driven_by_its_unbalance_is_period_one_and_continuation_starts_from_the_last_state(tmp_path):
    """Without rubbing the equations are linear with coefficients and forcing of period one
    revolution, so the steady response repeats every revolution (Floquet: a damped linear
    periodic system has one periodic solution, of the forcing's period)."""
    study = BifurcationStudy("speed_rpm", (900.0, 1000.0), revolutions=12, transient_revolutions=30,
                             continuation="up-down")
    ds = run_bifurcation(BUILTIN_CASES["case1"], study, RunOptions(), tmp_path, workers=0, progress=False)
    assert ds.response_class.values.tolist() == [["period-1", "period-1"]] * 2
    assert list(ds.branch.values) == ["up", "down"]
    cases = study_cases(BUILTIN_CASES["case1"], study, RunOptions())
    # the first point of each branch starts from rest: it is the plain run of that case
    alone = simulate(cases[0])
    np.testing.assert_array_equal(ds.poincare.sel(branch="up", speed_rpm=900.0, signal="rotor_x").values,
                                  alone.poincare_rotor_x.values)
    # the second of the "up" branch starts from the first's end: the same orbit (period 1, the
    # linear response is unique) reached from another state, so close but not bit-equal
    rest = simulate(cases[1]).poincare_rotor_x.values
    continued = ds.poincare.sel(branch="up", speed_rpm=1000.0, signal="rotor_x").values
    assert not np.array_equal(continued, rest)
    np.testing.assert_allclose(continued, rest, atol=1e-3 * np.ptp(alone.rotor_x.values))
    assert class_ranges(ds, "up") == [(900.0, 1000.0, "period-1")]
    # a rerun finds every point saved
    stamps = {p: p.stat().st_mtime_ns for p in (tmp_path / "points").glob("*.nc")}
    assert len(stamps) == 4
    again = run_bifurcation(BUILTIN_CASES["case1"], study, RunOptions(), tmp_path, workers=0, progress=False)
    assert {p: p.stat().st_mtime_ns for p in (tmp_path / "points").glob("*.nc")} == stamps
    assert again.identical(ds)


def test_bifurcation_figure_colours_each_class(tmp_path):
    values = np.array([600.0, 700.0, 800.0])
    samples = np.full((1, 3, 2, 8), np.nan)
    samples[0, 0, :, :] = 1e-6                       # period 1: one point
    samples[0, 1, :, :] = np.tile([1e-6, 2e-6], 4)   # period 2: two points
    samples[0, 2, :, :] = np.linspace(0, 3e-6, 8)    # anything else
    ds = xr.Dataset({"poincare": (("branch", "speed_rpm", "signal", "revolution"), samples, {"units": "m"}),
                     "response_class": (("branch", "speed_rpm"), [["period-1", "period-2", "chaotic"]])},
                    coords={"branch": ["from rest"], "speed_rpm": values, "signal": ["rotor_x", "rotor_y"],
                            "revolution": np.arange(8)}, attrs={"parameter": "speed_rpm", "base_case": "t"})
    fig = plot_bifurcation(ds)
    points = next(c for c in fig.axes[0].collections if c.get_gid() == "samples_from rest")
    assert len(points.get_offsets()) == 24
    assert len({tuple(c) for c in points.get_facecolors()}) == 3
    assert sorted(t.get_text() for t in fig.legends[0].get_texts()) == ["chaotic", "period-1", "period-2"]
    fig.savefig(tmp_path / "b.png", dpi=50)
    with pytest.raises(ValueError, match="signal"):
        plot_bifurcation(ds, signal="casing_x")


def test_bifurcation_inputs_are_checked(tmp_path, capsys):
    with pytest.raises(ConfigError, match="parameter"):
        BifurcationStudy("speed", (1.0,))
    with pytest.raises(ConfigError, match="continuation"):
        BifurcationStudy("speed_rpm", (900.0,), continuation="sideways")
    for argv, field in ((["--speeds-rpm", "900", "--mu", "0.1"], "exactly one swept parameter"),
                        ([], "exactly one swept parameter"),
                        (["--delta0-um", "0.00001"], "delta0_um"),
                        (["--speeds-rpm", "900", "--revolutions", "2"], "revolutions"),
                        (["--speeds-rpm", "900", "--tolerance", "2"], "--tolerance")):
        assert main(["bifurcation", "case4", "--out", str(tmp_path / "x"), "--quiet"] + argv) == 2, argv
        assert field in capsys.readouterr().err


def test_a_fixed_delta0_beside_the_swept_speeds_is_taken_as_sweep_takes_it(tmp_path, monkeypatch, capsys):
    """One --delta0-um value beside several --speeds-rpm: every point at that δ0, as `sweep` gives it."""
    import bladerub.studies.bifurcation as bifurcation
    from bladerub.studies.sweep import SweepGrid, point_cases

    class Started(Exception):
        pass

    def started(base, study, run, folder, **kwargs):
        seen.update(base=base, study=study)
        raise Started

    seen = {}
    monkeypatch.setattr(bifurcation, "run_bifurcation", started)
    with pytest.raises(Started):
        main(["bifurcation", "case4", "--speeds-rpm", "900,1000", "--delta0-um", "30", "--out", str(tmp_path / "b"),
              "--quiet"])
    study = seen["study"]
    assert study.parameter == "speed_rpm" and study.values == (900.0, 1000.0)
    swept = [case for _, case in point_cases(BUILTIN_CASES["case4"], SweepGrid((900.0, 1000.0), (30.0,), (None,)),
                                             RunOptions())]
    ours = study_cases(seen["base"], study, RunOptions())
    assert [(c.speed_rpm, c.delta0_um, c.friction_coefficient) for c in ours] == \
        [(c.speed_rpm, c.delta0_um, c.friction_coefficient) for c in swept]
    assert BUILTIN_CASES["case4"].delta0_um != 30.0       # the value given, not the case's
    # two parameters of several values each: which is swept is not clear
    assert main(["bifurcation", "case4", "--speeds-rpm", "900,1000", "--delta0-um", "30,40", "--out",
                 str(tmp_path / "c"), "--quiet"]) == 2
    assert "--speeds-rpm/--delta0-um" in capsys.readouterr().err
