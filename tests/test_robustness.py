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


def _interrupted_after_first_checkpoint(monkeypatch):
    """RunStore.checkpoint that stops the run (as a kill would) once it has written one checkpoint."""
    from bladerub.store.runstore import RunStore

    real = RunStore.checkpoint

    def checkpoint_then_stop(self, *args):
        real(self, *args)
        raise KeyboardInterrupt("killed after a checkpoint")

    monkeypatch.setattr(RunStore, "checkpoint", checkpoint_then_stop)
    return real


def test_a_moved_project_resumed_from_another_directory_continues_its_run(tmp_path, monkeypatch):
    from bladerub.store import presets
    from bladerub.store.runstore import RunStore

    project = tmp_path / "here" / "project"
    project.mkdir(parents=True)
    # the system as the user wrote it: comments, integers where the preset has floats
    (project / "rig.toml").write_text("# my copy of the rig\n" + presets.read_text("test-rig")[0]
                                      .replace("density = 7800.0", "density = 7800"))
    (project / "case.toml").write_text('system = "rig.toml"\nspeed_rpm = 986.4\ndelta0_um = 50\n'
                                       'rubbing_blades = [1, 2, 3, 4]\n')
    args = ["--duration", "0.06", "--transient", "0.02", "--checkpoint-every", "500", "--quiet"]
    monkeypatch.chdir(tmp_path / "here")
    real = _interrupted_after_first_checkpoint(monkeypatch)
    assert main(["simulate", "project/case.toml", "--out", "project/run"] + args) == 130
    assert (project / "run" / "checkpoint.npz").exists() and not (project / "run" / "result.nc").exists()
    monkeypatch.setattr(RunStore, "checkpoint", real)

    moved = tmp_path / "elsewhere" / "renamed"
    moved.parent.mkdir()
    project.rename(moved)
    monkeypatch.chdir(moved)
    assert main(["simulate", "case.toml", "--out", "run", "--resume"] + args) == 0
    got = xr.load_dataset(moved / "run" / "result.nc", engine="h5netcdf")
    want = simulate(BUILTIN_CASES["case4"], RunOptions(duration=0.06, transient=0.02))
    assert got.attrs["inputs_sha256"] == want.attrs["inputs_sha256"]   # the preset and its copy: the same inputs
    for name in SIGNALS + ("time",):
        assert np.array_equal(got[name].values, want[name].values), name


def test_the_inputs_digest_is_of_contents_not_of_paths_or_names(tmp_path):
    from bladerub.model.case import load_case
    from bladerub.store import presets
    from bladerub.studies.simulate import inputs_digest

    rig = load_system("test-rig")
    text = presets.read_text("test-rig")[0]
    (tmp_path / "a").mkdir()
    (tmp_path / "a" / "rig.toml").write_text(text)
    (tmp_path / "b.toml").write_text("# reordered, commented, renamed\n" + text.replace('name = "test-rig"',
                                                                                         'name = "mine"'))
    run = RunOptions(duration=0.1)
    case = BUILTIN_CASES["case4"]
    digests = {inputs_digest(replace(case, system=s, name=n), run)
               for s, n in ((rig, "case4"), ("test-rig", "x"), (str(tmp_path / "a" / "rig.toml"), "case4"),
                            (str(tmp_path / "b.toml"), "y"))}
    assert len(digests) == 1
    (tmp_path / "case.toml").write_text('system = "a/rig.toml"\nspeed_rpm = 986.4\ndelta0_um = 50\n'
                                        'rubbing_blades = [1, 2, 3, 4]\noutput_node = 9\n')
    assert inputs_digest(load_case(str(tmp_path / "case.toml")), run) in digests
    # what does change the numbers changes the digest
    assert inputs_digest(replace(case, system=rig.replace("casing.kx", 3.1e6)), run) not in digests
    assert inputs_digest(replace(case, speed_rpm=986.5), run) not in digests
    assert inputs_digest(case, replace(run, dt=3e-5)) not in digests
    assert inputs_digest(case, replace(run, checkpoint_every=10)) in digests
