"""The steady and continue commands: outputs, layout shared with simulate, bad input."""

import json

import numpy as np
import pytest
import xarray as xr

from bladerub.cli import main


pytestmark = pytest.mark.slow   # whole steady states and branches: left out of `make test-fast`


def test_steady_writes_simulate_layout(tmp_path, capsys):
    out = tmp_path / "st"
    assert main(["steady", "case2", "--harmonics", "8", "--duration", "0.2", "--out", str(out)]) == 0
    features = json.loads((out / "features.json").read_text())
    assert set(features["signals"]) >= {"rotor_x", "rotor_theta_z", "casing_x_acc", "blade1_bending"}
    assert features["blades"][0]["peak_normal_force_n"] > 0 and features["blades"][1]["peak_normal_force_n"] == 0
    ds = xr.load_dataset(out / "result.nc", engine="h5netcdf")
    assert ds.attrs["method"] == "harmonic balance" and ds.attrs["harmonics"] == 8
    assert {"rotor_x", "casing_x_acc", "normal_force", "penetration", "natural_frequency_hz"} <= set(ds.data_vars)
    assert (out / "response.png").stat().st_size > 10_000
    err = capsys.readouterr().err
    assert "top three harmonics" in err       # H = 8 is far too few for the rub, and the command says so


def test_steady_and_continue_refuse_bad_input(tmp_path, capsys):
    assert main(["steady", "case2", "--harmonics", "0", "--out", str(tmp_path / "a")]) == 2
    assert "--harmonics" in capsys.readouterr().err
    assert main(["continue", "case2", "--from-rpm", "900", "--out", str(tmp_path / "b")]) == 2
    assert "--to-rpm" in capsys.readouterr().err
    assert main(["continue", "case2", "--delta0-um", "20", "--out", str(tmp_path / "c")]) == 2
    assert "A:B" in capsys.readouterr().err
    assert main(["continue", "case2", "--delta0-um", "20:40", "--speed-rpm", "-5", "--out", str(tmp_path / "d")]) == 2
    assert "--speed-rpm" in capsys.readouterr().err
    assert main(["continue", "case2", "--from-rpm", "900", "--to-rpm", "950", "--speed-rpm", "1000",
                 "--out", str(tmp_path / "e")]) == 2
    assert "--speed-rpm" in capsys.readouterr().err


def test_continue_in_speed_writes_the_branch(tmp_path):
    out = tmp_path / "br"
    assert main(["continue", "case2", "--from-rpm", "950", "--to-rpm", "1010", "--harmonics", "6", "--step", "0.3",
                 "--no-stability", "--quiet", "--out", str(out)]) == 0
    br = xr.load_dataset(out / "branch.nc", engine="h5netcdf")
    speeds = br.speed_rpm.values
    assert speeds[0] == 950 and speeds[-1] >= 1010 and np.all(np.diff(speeds) > 0) and speeds.size >= 3
    assert br.peak_normal_force.sel(blade=1).min() > 0
    assert (out / "branch.png").is_file()
    # the branch's solution between two points (Newton from their interpolated state) is the steady state
    # solved there from scratch (from the linear response)
    from dataclasses import replace

    from bladerub.model.case import BUILTIN_CASES
    from bladerub.studies.branch import branch_at
    from bladerub.studies.steady import SteadyProblem
    mid = 0.5 * (speeds[0] + speeds[1])
    with pytest.warns(UserWarning, match="top three harmonics"):   # H = 6 is far too few, and says so
        at = branch_at(BUILTIN_CASES["case2"], br, [mid], stability=False)
    z, _, _ = SteadyProblem(replace(BUILTIN_CASES["case2"], speed_rpm=950.0), 6).solve(speed_rpm=mid)
    assert at.sizes["point"] == 1 and at.speed_rpm.values[0] == mid
    assert np.abs(at.state.values[0] - z).max() < 1e-6 * np.abs(z).max()


def test_continue_without_timed_leaves_no_earlier_timed_results(tmp_path):
    out = tmp_path / "co"
    branch = ["continue", "case1", "--from-rpm", "900", "--to-rpm", "950", "--harmonics", "2", "--max-points", "3",
              "--no-stability", "--out", str(out), "--quiet"]
    assert main(branch + ["--timed", "1"]) == 0
    assert (out / "timed.nc").exists() and (out / "branch_at_timed.nc").exists()
    assert main(branch) == 0
    # the folder's lock stays (flock on .lock, as every folder command holds it: store/lock.py)
    assert sorted(p.name for p in out.iterdir()) == [".lock", "branch.nc", "branch.png"]
