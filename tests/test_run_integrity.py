"""A run's files are trusted only when they verify; one folder, one run; a full disk or SIGTERM loses nothing.

The unfinished runs here are made in-process: a crash is an exception raised right after the
n-th checkpoint, which leaves the folder as a SIGKILL at that moment would (rows past the
checkpoint included). The reference each resumed run is checked against is the same case run
uninterrupted, without a folder (rows in memory, no store).
"""

from __future__ import annotations

import errno
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import xarray as xr

from bladerub.cli import main
from bladerub.model.case import BUILTIN_CASES, RunOptions
from bladerub.store import runstore
from bladerub.studies.simulate import simulate

OPTIONS = dict(duration=0.3, transient=0.02, checkpoint_every=1000)   # 8100 steps, 8 checkpoints
ARGS = ["simulate", "case4", "--duration", "0.3", "--transient", "0.02", "--checkpoint-every", "1000", "--quiet"]
SIGNALS = ("rotor_x", "casing_x_acc", "blade_bending", "normal_force", "time")


pytestmark = pytest.mark.slow   # killed, resumed and damaged runs: left out of `make test-fast`


class Crash(BaseException):
    """Stands for a kill: nothing below catches it, no clean-up runs."""


@pytest.fixture(scope="module")
def uninterrupted():
    return simulate(BUILTIN_CASES["case4"], RunOptions(**OPTIONS))


def crash_after(monkeypatch, n_checkpoints: int) -> None:
    original = runstore.RunStore.checkpoint
    count = {"n": 0}

    def checkpoint(self, *state):
        original(self, *state)
        count["n"] += 1
        if count["n"] == n_checkpoints:
            raise Crash

    monkeypatch.setattr(runstore.RunStore, "checkpoint", checkpoint)


def unfinished_run(folder: Path, monkeypatch, n_checkpoints: int = 4) -> None:
    with monkeypatch.context() as m:
        crash_after(m, n_checkpoints)
        with pytest.raises(Crash):
            main(ARGS + ["--out", str(folder)])
    assert (folder / "checkpoint.npz").is_file() and not (folder / "result.nc").exists()


def _row_width() -> int:
    from bladerub.contact.rubbing_rotor import RubbingRotor
    from bladerub.model.system import load_system
    from bladerub.studies.result import recorded_channels

    case = BUILTIN_CASES["case4"]
    return recorded_channels(RubbingRotor(load_system(case.system), case)).row_width


def flip(path: Path, at: int, n: int = 3) -> None:
    raw = bytearray(path.read_bytes())
    for i in range(at, at + n):
        raw[i] ^= 0xFF
    path.write_bytes(bytes(raw))


def one_error_line(capsys) -> str:
    lines = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("bladerub: error: "), lines
    return lines[0]


def assert_same(path: Path, want: xr.Dataset) -> None:
    got = xr.load_dataset(path, engine="h5netcdf")
    assert got.attrs["status"] == "complete"
    for name in SIGNALS:
        assert np.array_equal(got[name].values, want[name].values), name


def test_resume_verifies_and_ends_bit_identical(tmp_path, monkeypatch, uninterrupted):
    out = tmp_path / "run"
    unfinished_run(out, monkeypatch)
    assert main(ARGS + ["--out", str(out), "--resume"]) == 0
    assert_same(out / "result.nc", uninterrupted)
    assert sorted(p.name for p in out.iterdir()) == [".lock", "features.json", "response.png", "result.nc"]


def test_flipped_bytes_in_the_rows_are_refused_then_recomputed_from_the_last_verified_point(
        tmp_path, monkeypatch, capsys, uninterrupted):
    out = tmp_path / "run"
    unfinished_run(out, monkeypatch)
    ends = [c.rows for c in runstore.read_checkpoint(out / "checkpoint.npz")[1]]
    width = uninterrupted.attrs.get("row_width") or _row_width()
    flip(out / "rows.f64", (ends[0] + ends[1]) // 2 * width * 8 + 5)      # inside the second block
    assert main(ARGS + ["--out", str(out), "--resume"]) == 2
    line = one_error_line(capsys)
    assert f"rows {ends[0]} to {ends[1]} do not match their checksum" in line and "--from-verified" in line
    assert main(ARGS + ["--out", str(out), "--resume", "--from-verified"]) == 0
    err = capsys.readouterr().err
    assert (f"bladerub: warning: resume: rows.f64 rows {ends[0]} to {ends[1]} do not match their checksum: "
            "going on from t = ") in err
    assert_same(out / "result.nc", uninterrupted)


@pytest.mark.parametrize("damage", ["flip", "truncate", "garbage"])
def test_a_damaged_checkpoint_is_one_line_and_its_predecessor_stands_in_where_asked(
        tmp_path, monkeypatch, capsys, uninterrupted, damage):
    out = tmp_path / "run"
    unfinished_run(out, monkeypatch)
    path = out / "checkpoint.npz"
    if damage == "flip":
        flip(path, path.stat().st_size // 2)
    elif damage == "truncate":
        path.write_bytes(path.read_bytes()[:300])
    else:
        path.write_bytes(b"PK\x03\x04" + bytes(range(256)) * 4)
    assert main(ARGS + ["--out", str(out), "--resume"]) == 2
    line = one_error_line(capsys)
    assert "checkpoint.npz" in line and "--from-verified" in line, line
    assert main(ARGS + ["--out", str(out), "--resume", "--from-verified"]) == 0
    assert "going on from checkpoint-previous.npz" in capsys.readouterr().err
    assert_same(out / "result.nc", uninterrupted)


def test_missing_rows_are_refused_and_from_verified_starts_again(tmp_path, monkeypatch, capsys, uninterrupted):
    out = tmp_path / "run"
    unfinished_run(out, monkeypatch)
    (out / "rows.f64").unlink()
    assert main(ARGS + ["--out", str(out), "--resume"]) == 2
    assert "rows.f64 is missing" in one_error_line(capsys)
    assert main(ARGS + ["--out", str(out), "--resume", "--from-verified"]) == 0
    assert_same(out / "result.nc", uninterrupted)


def test_a_rerun_without_resume_keeps_the_checkpoint_unless_overwrite(tmp_path, monkeypatch, capsys, uninterrupted):
    out = tmp_path / "run"
    unfinished_run(out, monkeypatch)
    before = (out / "checkpoint.npz").read_bytes()
    assert main(ARGS + ["--out", str(out)]) == 2
    line = one_error_line(capsys)
    assert "--resume" in line and "--overwrite" in line
    assert (out / "checkpoint.npz").read_bytes() == before
    assert main(ARGS + ["--out", str(out), "--overwrite"]) == 0
    assert_same(out / "result.nc", uninterrupted)


def test_a_second_run_in_a_locked_folder_is_refused_naming_the_holder(tmp_path, capsys):
    out = tmp_path / "run"
    holder = subprocess.Popen([sys.executable, "-c",
                               "import sys, time\nfrom bladerub.store.lock import folder_lock\n"
                               f"with folder_lock({str(out)!r}):\n    print('held', flush=True)\n    time.sleep(60)\n"],
                              stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        assert main(ARGS + ["--out", str(out)]) == 2
        line = one_error_line(capsys)
        assert f"locked by pid {holder.pid} on " in line and " since " in line, line
        assert not (out / "rows.f64").exists()
    finally:
        holder.kill()
        holder.wait()
    # the kill left the lock file behind; the kernel dropped its lock, so it is stale and taken over
    assert json.loads((out / ".lock").read_text())["pid"] == holder.pid
    assert main(ARGS + ["--out", str(out)]) == 0


def test_sigterm_checkpoints_says_so_and_resumes_bit_identical(tmp_path):
    out = tmp_path / "term"
    options = dict(duration=3.0, transient=0.1, dt=1e-5)
    cmd = [sys.executable, "-m", "bladerub.cli", "simulate", "case4", "--out", str(out), "--quiet",
           "--duration", "3", "--transient", "0.1", "--dt", "1e-5", "--checkpoint-every", "1000000"]
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1")
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while not (out / "rows.f64").exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.01)
    time.sleep(0.3)
    proc.send_signal(signal.SIGTERM)
    err = proc.communicate(timeout=60)[1]
    assert proc.returncode == 128 + signal.SIGTERM, err
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("bladerub: stopped by SIGTERM at t = ") and "--resume" in lines[0]
    assert (out / "checkpoint.npz").exists() and not (out / "result.nc").exists()
    resumed = subprocess.run(cmd + ["--resume"], env=env, capture_output=True, text=True)
    assert resumed.returncode == 0, resumed.stderr
    assert_same(out / "result.nc", simulate(BUILTIN_CASES["case4"], RunOptions(**options)))


def test_a_failed_run_leaves_no_stale_features_and_features_says_it_failed(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["simulate", "case1", "--out", str(out), "--duration", "0.1", "--transient", "0", "--quiet"]) == 0
    assert (out / "features.json").exists() and (out / "response.png").exists()
    assert main(["simulate", "case1", "--out", str(out), "--beta", "0.1", "--transient", "0", "--quiet"]) == 3
    assert sorted(p.name for p in out.iterdir()) == [".lock", "result.nc"]
    capsys.readouterr()
    code = main(["features", str(out / "result.nc")])
    out_text, err = capsys.readouterr()
    assert code == 3 or (code == 2 and "bladerub: error: result" in err), (code, err)   # too short for a table
    assert err.startswith("bladerub: warning: a partial result: the run failed (failed: the solution diverged")
    assert "rows recorded" in err.splitlines()[0]


def test_a_refused_resume_of_a_finished_run_leaves_its_folder_as_it_was(tmp_path, capsys):
    out = tmp_path / "run"
    args = ["simulate", "case1", "--out", str(out), "--duration", "0.1", "--transient", "0", "--quiet"]
    assert main(args) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    assert {"result.nc", "features.json", "response.png"} <= set(before)
    capsys.readouterr()
    for extra in (["--resume"], ["--resume", "--from-verified"]):
        assert main(args + extra) == 2
        assert "expected a folder holding the checkpoint of an unfinished run" in one_error_line(capsys)
        assert {p.name: p.read_bytes() for p in out.iterdir()} == before, extra


def _full_disk_after(monkeypatch, n_appends: int):
    """Writes to rows.f64 fail with ENOSPC after ``n_appends`` appends, as on a disk that fills up."""
    real_open = open
    count = {"n": 0}

    def fake_open(path, mode="r", *args, **kwargs):
        if mode == "ab" and str(path).endswith("rows.f64") and count["n"] >= n_appends:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        if mode == "ab" and str(path).endswith("rows.f64"):
            count["n"] += 1
        return real_open(path, mode, *args, **kwargs)

    monkeypatch.setattr(runstore, "open", fake_open, raising=False)


def test_a_full_disk_while_rows_are_written_ends_with_one_line_and_keeps_the_checkpoint(
        tmp_path, monkeypatch, capsys, uninterrupted):
    out = tmp_path / "run"
    with monkeypatch.context() as m:
        _full_disk_after(m, 5)
        assert main(ARGS + ["--out", str(out)]) == 4
    line = one_error_line(capsys)
    assert "No space left on device" in line and "intact" in line and "--resume" in line, line
    assert main(ARGS + ["--out", str(out), "--resume"]) == 0
    assert_same(out / "result.nc", uninterrupted)


def test_no_room_for_the_result_is_refused_before_hdf5_writes_and_a_resume_just_writes_it(
        tmp_path, monkeypatch, capsys, uninterrupted):
    out = tmp_path / "run"
    with monkeypatch.context() as m:
        m.setattr(runstore.shutil, "disk_usage", lambda folder: SimpleNamespace(free=1000))
        assert main(ARGS + ["--out", str(out)]) == 4
    line = one_error_line(capsys)
    assert "not enough space" in line and "--resume" in line, line
    assert not (out / "result.nc").exists() and not list(out.glob("*.part"))
    assert main(ARGS + ["--out", str(out), "--resume"]) == 0
    assert_same(out / "result.nc", uninterrupted)


def test_a_full_disk_while_the_figure_is_written_keeps_the_result(tmp_path, monkeypatch, capsys):
    import matplotlib.figure

    out = tmp_path / "run"

    def no_space(*args, **kwargs):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", no_space)
    assert main(ARGS + ["--out", str(out)]) == 4
    assert "response.png" in one_error_line(capsys)
    assert xr.load_dataset(out / "result.nc", engine="h5netcdf").attrs["status"] == "complete"
    assert not list(out.glob("*.part"))


def _forge(path: Path, change) -> None:
    """Rewrite a checkpoint file with ``change(arrays)`` applied and its checksum made right again (it has no key)."""
    with np.load(path) as f:
        arrays = {k: f[k] for k in f.files}
    arrays.pop("sha256")
    change(arrays)
    arrays["sha256"] = np.array(runstore._content_hash(arrays))
    with open(path, "wb") as f:
        np.savez(f, **arrays)


def _set(key, make):
    return lambda arrays: arrays.__setitem__(key, make(arrays[key]))


FORGERIES = {   # each with a right checksum; the first crashed the compiled integrator (SIGSEGV, free(): invalid pointer)
    "10 DOFs": (lambda arrays: [arrays.__setitem__(k, arrays[k][:, :10].copy()) for k in "qva"],
                "checkpoint.npz holds states of 10 DOFs; the model has "),
    "v of other DOFs": (_set("v", lambda v: v[:, :10].copy()), "checkpoint.npz holds v as <f8 of shape ("),
    "float32 state": (_set("q", lambda q: q.astype(np.float32)), "checkpoint.npz holds q as <f4 of shape ("),
    "big-endian state": (_set("a", lambda a: a.astype(">f8")), "checkpoint.npz holds a as >f8 of shape ("),
    "step past the end": (_set("step", lambda s: s + 10**9), "outside this run's steps"),
    "rows of another step": (_set("rows", lambda r: r + 7), "rows at step"),
    "not finite": (_set("q", lambda q: np.where(np.arange(q.shape[1]) == 3, np.nan, q)), "not finite at step"),
    "an array short": (lambda arrays: arrays.pop("a"), "not a checkpoint's"),
    # the recording filter's rows in the making, which the compiled loop writes into as it steps
    "filter rows of another width": (_set("pending", lambda p: p[:, :, :-3].copy()), "the recording filter's rows as"),
    "filter rows NaN": (_set("pending", lambda p: np.where(np.arange(p.shape[2]) == 1, np.nan, p)), "not finite at step"),
}


@pytest.mark.parametrize("forgery", sorted(FORGERIES))
def test_a_checkpoint_of_the_wrong_layout_with_a_right_checksum_is_refused_before_the_integrator_sees_it(
        tmp_path, monkeypatch, capsys, uninterrupted, forgery):
    change, words = FORGERIES[forgery]
    out = tmp_path / "run"
    unfinished_run(out, monkeypatch)
    _forge(out / "checkpoint.npz", change)
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    # in a process of its own: before the check, the compiled code took the state and crashed the process
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1")
    refused = subprocess.run([sys.executable, "-m", "bladerub.cli"] + ARGS + ["--out", str(out), "--resume"],
                             env=env, capture_output=True, text=True, timeout=600)
    lines = [line for line in refused.stderr.splitlines() if line.strip()]
    assert refused.returncode == 2 and len(lines) == 1, (refused.returncode, refused.stderr[-3000:])
    assert lines[0].startswith("bladerub: error: --resume") and words in lines[0] and "--from-verified" in lines[0]
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before      # nothing cut, nothing removed
    assert main(ARGS + ["--out", str(out), "--resume", "--from-verified"]) == 0
    assert "going on from checkpoint-previous.npz" in capsys.readouterr().err
    assert_same(out / "result.nc", uninterrupted)


@pytest.fixture
def held_by_another_thread(tmp_path):
    """A folder that another thread of this process holds while the test runs."""
    import threading

    from bladerub.store.lock import folder_lock

    folder, holding, done = tmp_path / "run", threading.Event(), threading.Event()

    def hold():
        with folder_lock(folder):
            holding.set()
            done.wait(60)

    thread = threading.Thread(target=hold)
    thread.start()
    assert holding.wait(60)
    yield folder
    done.set()
    thread.join()


def test_a_folder_another_thread_holds_is_refused_as_another_process_would_be(held_by_another_thread):
    from bladerub.errors import ConfigError
    from bladerub.store.lock import folder_lock

    with pytest.raises(ConfigError, match=rf"locked by pid {os.getpid()} on .* \(another thread of this process\)"):
        with folder_lock(held_by_another_thread):
            pass
    # before: the hold was the process's, re-entered by any thread, and both runs wrote one rows.f64
    with pytest.raises(ConfigError, match="another thread of this process"):
        simulate(BUILTIN_CASES["case4"], RunOptions(**OPTIONS), folder=held_by_another_thread)
    assert sorted(p.name for p in held_by_another_thread.iterdir()) == [".lock"]


@pytest.mark.parametrize("study", ["sweep", "bifurcation"])
def test_the_studies_hold_their_folder_from_python_too(held_by_another_thread, monkeypatch, study):
    from bladerub.errors import ConfigError
    from bladerub.studies import bifurcation, sweep

    def work(*args, **kwargs):
        raise AssertionError("points computed in a folder another thread holds")

    monkeypatch.setattr(sweep, "run_points", work)
    monkeypatch.setattr(bifurcation, "run_points", work)
    run = RunOptions(duration=0.1, transient=0.02)
    with pytest.raises(ConfigError, match="another thread of this process"):
        if study == "sweep":
            sweep.run_sweep(BUILTIN_CASES["case4"], sweep.SweepGrid((900.0,), (50.0,)), run, held_by_another_thread,
                            workers=0, progress=False)
        else:
            bifurcation.run_bifurcation(BUILTIN_CASES["case4"], bifurcation.BifurcationStudy("speed_rpm", (900.0,)),
                                        run, held_by_another_thread, workers=0, progress=False)
    assert not (held_by_another_thread / "points").exists()
