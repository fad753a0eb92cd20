"""Long runs lose nothing; diverging runs stop at once and say why; the same inputs give the same bits."""

import json
import os
import signal
import subprocess
import sys
import time
from dataclasses import replace

import numpy as np
import pytest
import xarray as xr

from bladerub.cli import main
from bladerub.model.system import load_system
from bladerub.solvers.timestep.newmark import Diverged, initial_state
from bladerub.model.case import BUILTIN_CASES, RunOptions
from bladerub.contact.rubbing_rotor import RubbingRotor
from bladerub.studies.diagnosis import divergence_cause
from bladerub.studies.simulate import integrate_recorded, simulate
from bladerub.studies.result import recorded_channels

SIGNALS = ("rotor_x", "rotor_y", "casing_x_acc", "blade_bending", "penetration", "normal_force")


pytestmark = pytest.mark.slow   # whole cases or studies: left out of `make test-fast`


def test_conditionally_stable_rule_with_large_dt_stops_with_time_step_and_cause(tmp_path, capsys):
    out = tmp_path / "run"
    code = main(["simulate", "case1", "--out", str(out), "--beta", "0.1", "--transient", "0", "--quiet"])
    err = capsys.readouterr().err
    assert code == 3
    assert "diverged at t = " in err and "(step " in err
    assert "likely cause: Newmark γ = 0.5, β = 0.1 is only conditionally stable" in err
    # what was recorded before the blow-up is kept, under the final name, and marked as failed
    ds = xr.load_dataset(out / "result.nc", engine="h5netcdf")
    assert ds.attrs["status"].startswith("failed")
    assert 0 < ds.sizes["time"] < 100
    assert np.isfinite(ds.rotor_x.values).all()
    assert not list(out.glob("*.part")) and not (out / "checkpoint.npz").exists()


def test_unstable_system_is_diagnosed_and_stopped():
    case = BUILTIN_CASES["case1"]
    rotor = RubbingRotor(load_system(case.system), case)
    rotor.damping_h = -rotor.damping_h          # negative damping: every mode grows
    run = RunOptions(dt=4e-5, transient=0.0)
    channels = recorded_channels(rotor)
    rows = np.zeros((1000, channels.row_width))
    state = initial_state(rotor, 0.0, *rotor.static_state())
    with pytest.raises(Diverged) as err:
        integrate_recorded(rotor, run, state, 5000 * 1000, channels.recording(0, 5), rows)
    assert err.value.step < 5000 * 1000
    assert "unstable at 986.4 rev/min" in divergence_cause(rotor, run, err.value)


def run_options(**changes):
    return replace(RunOptions(duration=0.1, transient=0.05), **changes)


def test_same_inputs_give_identical_bits_and_the_inputs_hash_is_recorded():
    case = BUILTIN_CASES["case4"]
    first, second = simulate(case, run_options()), simulate(case, run_options())
    for name in SIGNALS:
        assert np.array_equal(first[name].values, second[name].values), name
    assert first.attrs["inputs_sha256"] == second.attrs["inputs_sha256"]
    inputs = json.loads(first.attrs["inputs"])
    assert inputs["case"]["delta0_um"] == 50.0 and "[shaft]" in inputs["system_toml"]
    assert inputs["bladerub_version"] == first.attrs["bladerub_version"]
    other = simulate(replace(case, delta0_um=40.0), run_options())
    assert other.attrs["inputs_sha256"] != first.attrs["inputs_sha256"]


def test_resume_refuses_a_checkpoint_of_other_inputs(tmp_path, capsys):
    out = tmp_path / "run"
    args = ["simulate", "case4", "--out", str(out), "--duration", "0.06", "--transient", "0.02", "--quiet"]
    assert main(args + ["--checkpoint-every", "500"]) == 0
    assert not (out / "checkpoint.npz").exists()        # a finished run leaves no work files
    assert main(args + ["--resume"]) == 2
    assert "--resume" in capsys.readouterr().err


def test_killed_run_resumes_to_the_uninterrupted_result(tmp_path):
    out = tmp_path / "killed"
    options = dict(duration=3.0, transient=0.1, dt=1e-5)
    cmd = [sys.executable, "-m", "bladerub.cli", "simulate", "case4", "--out", str(out), "--quiet",
           "--duration", str(options["duration"]), "--transient", str(options["transient"]),
           "--dt", str(options["dt"]), "--checkpoint-every", "40000"]
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1")
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 120
    while not (out / "checkpoint.npz").exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.01)
    time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert proc.returncode == -signal.SIGKILL, proc.stderr.read().decode()
    assert (out / "checkpoint.npz").exists() and not (out / "result.nc").exists()  # killed mid-run

    resumed = subprocess.run(cmd + ["--resume"], env=env, capture_output=True, text=True)
    assert resumed.returncode == 0, resumed.stderr
    got = xr.load_dataset(out / "result.nc", engine="h5netcdf")
    want = simulate(BUILTIN_CASES["case4"], RunOptions(**options))
    assert got.attrs["inputs_sha256"] == want.attrs["inputs_sha256"]
    assert got.sizes["time"] == want.sizes["time"]
    for name in SIGNALS + ("time",):
        assert np.array_equal(got[name].values, want[name].values), name


def test_penetration_beyond_the_rub_law_is_refused_before_running(tmp_path, capsys):
    from bladerub.store import presets

    # a casing 23 times stiffer in X, without friction: Eq. (20) for the rig's blade then ends near 0.24 mm
    system = tmp_path / "stiff-casing.toml"
    system.write_text(presets.read_text("test-rig")[0].replace("kx = 3.0e6", "kx = 7.0e7")
                      .replace("friction_coefficient = 0.2", "friction_coefficient = 0.0"))
    case = tmp_path / "deep.toml"
    case.write_text(f'system = "{system}"\nspeed_rpm = 986.4\ndelta0_um = 200\nrubbing_blades = [1]\n')
    assert main(["simulate", str(case), "--out", str(tmp_path / "o"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("bladerub: error: delta0_um") and "δ* = " in err[0]
