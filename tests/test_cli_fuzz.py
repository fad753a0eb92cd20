"""Every CLI command under a fuzzer of its arguments: exit 0, 2 or 3, never a traceback.

Each example starts from a valid, quick command line and replaces or adds up to three of its
options (or its positional argument) with values drawn from a pool of the inputs that broke it
before: huge, tiny, negative, non-finite and malformed numbers, degenerate ranges, paths that are
files, under files or too long, and scheduler addresses that cannot answer. Options whose honest
use starts long work (``--yes``, ``--workers``) are not drawn, nor small positive numbers (see NUMBERS).

The commands that write a folder are also given, one by one, an --out that is a file, under a file,
too long, read-only or held by another process: each is refused in one line before any work.
"""

from __future__ import annotations

import argparse
import io
import os
import shutil
import socket
import subprocess
import sys
from contextlib import redirect_stderr, redirect_stdout

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from bladerub.cli import build_parser, main
from bladerub.model.case import BUILTIN_CASES, RunOptions
from bladerub.studies.simulate import simulate

# small positive numbers are left out: as speeds (1 rev/min: 60 s a revolution) they make valid runs of minutes
NUMBERS = ["0", "-1", "100000", "1e300", "-1e300", "1e-300", "nan", "inf", "-inf", "1e9", "abc", "",
           "0:1000:500", "3:1:1", "0:1e9:1", "1:0:0", "0x10", "4e-5", "1e-3", "-5,7"]
PATHS = ["{tmp}/afile", "{tmp}/afile/below", "{tmp}/" + "n" * 300, "{tmp}/new/deep/out", "{tmp}/out.png",
         "{tmp}/out.xyz", "{tmp}"]
INPUTS = ["case4", "case9", "test-rig", "{tmp}/afile", "{tmp}/missing.toml", "{result}", "{tmp}"]
SCHEDULERS = ["notaurl::", "tcp://127.0.0.1:{closed}", "tcp://:", "tcp://[::1", "inproc://"]
NOT_DRAWN = {"--yes", "--workers", "--help", "-h", "--version"}


BASE = {
    "modes": ["modes", "test-rig", "--count", "4"],
    "campbell": ["campbell", "test-rig", "--speeds-rpm", "0:1000:500", "--count", "6", "--out", "{tmp}/c.png"],
    "mode-shapes": ["mode-shapes", "test-rig", "--modes", "1,2", "--out", "{tmp}/m.png"],
    "simulate": ["simulate", "case1", "--duration", "0.1", "--transient", "0", "--out", "{tmp}/s", "--quiet"],
    "sweep": ["sweep", "case1", "--speeds-rpm", "900", "--duration", "0.1", "--transient", "0", "--workers", "0",
              "--out", "{tmp}/w", "--quiet"],
    "runup": ["runup", "case1", "--from-rpm", "900", "--to-rpm", "1000", "--ramp-s", "0.6", "--settle-s", "0",
              "--out", "{tmp}/r", "--quiet"],
    "features": ["features", "{result}"],
    "show": ["show", "test-rig"],
    "check": ["check", "test-rig"],
    "schema": ["schema", "system"],
    "unbalance-response": ["unbalance-response", "test-rig", "--speeds-rpm", "600:1200:300", "--out", "{tmp}/u"],
    "steady": ["steady", "case1", "--harmonics", "2", "--out", "{tmp}/st"],
    "continue": ["continue", "case1", "--from-rpm", "900", "--to-rpm", "950", "--harmonics", "2", "--max-points", "3",
                 "--no-stability", "--out", "{tmp}/co", "--quiet"],
    "bifurcation": ["bifurcation", "case1", "--speeds-rpm", "900", "--revolutions", "6", "--transient-revolutions",
                    "1", "--workers", "0", "--out", "{tmp}/bi", "--quiet"],
}


pytestmark = pytest.mark.slow   # fuzzing: left out of `make test-fast`


def _options(command: str) -> dict[str, bool]:
    """The command's options and whether each takes a value."""
    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction)).choices[command]
    out = {}
    for action in sub._actions:
        for name in action.option_strings:
            if name.startswith("--") and name not in NOT_DRAWN:
                out[name] = action.nargs != 0
    out["--no-such-option"] = True        # argparse's own refusal, for commands with no options of their own
    return out


def _pool(option: str) -> list[str]:
    if option == "--scheduler":
        return SCHEDULERS
    if option == "--out":
        return PATHS
    return NUMBERS + PATHS[:2]


@st.composite
def command_lines(draw, command: str):
    argv = list(BASE[command])
    options = _options(command)
    for _ in range(draw(st.integers(0, 3))):
        if draw(st.booleans()) and len(argv) > 1:
            argv[1] = draw(st.sampled_from(INPUTS + NUMBERS[:6]))
            continue
        name = draw(st.sampled_from(sorted(options)))
        if name in argv:
            i = argv.index(name)
            del argv[i:i + (2 if options[name] else 1)]
        argv += [name, draw(st.sampled_from(_pool(name)))] if options[name] else [name]
    return argv


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    folder = tmp_path_factory.mktemp("result")
    simulate(BUILTIN_CASES["case1"], RunOptions(duration=0.2, transient=0.0), folder=folder)
    return folder / "result.nc"


def _closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.parametrize("command", sorted(BASE))
def test_every_command_under_fuzzed_arguments_exits_0_2_or_3_without_a_traceback(command, tmp_path_factory,
                                                                                 result):
    assert set(BASE) == set(_options_commands()), "a command without a fuzzer base line"

    @settings(max_examples=10, deadline=None, derandomize=True,
              suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
    @given(command_lines(command))
    def check(argv):
        tmp = tmp_path_factory.mktemp("fuzz")
        (tmp / "afile").write_text("not a folder, not TOML: [")
        argv = [a.format(tmp=tmp, result=result, closed=_closed_port()) for a in argv]
        out, err = io.StringIO(), io.StringIO()
        with redirect_stdout(out), redirect_stderr(err):
            try:
                code = main(argv)
            except BaseException as exc:  # noqa: BLE001 - the point of the test
                pytest.fail(f"{argv}: {type(exc).__name__}: {exc}")
        text = out.getvalue() + err.getvalue()
        assert code in (0, 2, 3), (argv, code, text[-2000:])
        assert "Traceback" not in text, (argv, text[-2000:])
        if code == 2:
            errors = [line for line in err.getvalue().splitlines() if line.startswith("bladerub: error: ")]
            assert len(errors) == 1, (argv, err.getvalue()[-2000:])
        shutil.rmtree(tmp, ignore_errors=True)

    check()


def _options_commands() -> list[str]:
    return list(next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction)).choices)


# --out of the commands that write a folder: checked before any work, read-only places included
FOLDER_COMMANDS = ("simulate", "sweep", "runup", "unbalance-response", "steady", "continue", "bifurcation")
WORK = ["bladerub.studies.accuracy.check_accuracy", "bladerub.studies.simulate.simulate",
        "bladerub.studies.sweep.run_sweep", "bladerub.studies.runup.run_up",
        "bladerub.studies.unbalance.unbalance_response", "bladerub.studies.steady.steady_state",
        "bladerub.studies.branch.continue_case", "bladerub.studies.bifurcation.run_bifurcation"]
BAD_FOLDERS = {"a file": ("{tmp}/afile", "expected a folder, not a file"),
               "under a file": ("{tmp}/afile/below", "expected a folder that can be made (Not a directory)"),
               "a name too long": ("{tmp}/" + "n" * 300, "expected a folder that can be made (File name too long)")}


def _with_out(command: str, out: str) -> list[str]:
    argv = list(BASE[command])
    argv[argv.index("--out") + 1] = out
    return argv


@pytest.mark.parametrize("place", sorted(BAD_FOLDERS))
@pytest.mark.parametrize("command", FOLDER_COMMANDS)
def test_an_out_folder_that_cannot_be_written_is_refused_before_any_work(command, place, tmp_path, monkeypatch,
                                                                         capsys):
    def work(*args, **kwargs):
        raise AssertionError("work started before --out was checked")

    for name in WORK:
        monkeypatch.setattr(name, work)
    (tmp_path / "afile").write_text("a file")
    path, words = BAD_FOLDERS[place]
    assert main(_with_out(command, path.format(tmp=tmp_path))) == 2
    err = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert len(err) == 1 and err[0].startswith("bladerub: error: --out = ") and words in err[0], err


def _unprivileged(folder) -> list[str]:
    """The prefix that runs a command as one to whom a mode-555 folder is read-only.

    Tests run as root here, and root writes in any folder (CAP_DAC_OVERRIDE): as root, the command runs
    under setpriv without that capability (and CAP_DAC_READ_SEARCH); skipped where that cannot be done."""
    if os.geteuid() != 0:
        return []
    prefix = [shutil.which("setpriv") or "setpriv", "--bounding-set=-dac_override,-dac_read_search",
              "--inh-caps=-dac_override,-dac_read_search"]
    try:
        probe = subprocess.run(prefix + [sys.executable, "-c", f"import os, sys; sys.exit(os.access({str(folder)!r}, "
                                                               "os.W_OK))"], capture_output=True, timeout=60)
    except OSError:
        probe = None
    if probe is None or probe.returncode != 0:
        pytest.skip("running as root, and setpriv cannot drop CAP_DAC_OVERRIDE here: a read-only folder is "
                    "writable to root")
    return prefix


@pytest.mark.parametrize("below", [False, True], ids=["the folder", "a folder in it"])
@pytest.mark.parametrize("command", FOLDER_COMMANDS)
def test_a_read_only_out_is_refused_in_one_line(command, below, tmp_path, result):
    read_only = tmp_path / "ro"
    read_only.mkdir()
    read_only.chmod(0o555)
    out = read_only / "out" if below else read_only
    argv = [a.format(tmp=tmp_path, result=result) for a in _with_out(command, str(out))]
    try:
        done = subprocess.run(_unprivileged(read_only) + [sys.executable, "-m", "bladerub.cli"] + argv,
                              env=dict(os.environ, OPENBLAS_NUM_THREADS="1"), capture_output=True, text=True,
                              timeout=600)
    finally:
        read_only.chmod(0o755)
    err = [line for line in done.stderr.splitlines() if line.strip()]
    want = "(Permission denied)" if below else "expected a folder this user can write in"
    assert done.returncode == 2 and len(err) == 1, (done.returncode, done.stderr[-3000:])
    assert err[0].startswith("bladerub: error: --out = ") and want in err[0], err
    assert sorted(p.name for p in read_only.iterdir()) == []


@pytest.fixture(scope="module")
def held_folder(tmp_path_factory):
    """A folder another process holds (``folder_lock``), and that process's pid."""
    folder = tmp_path_factory.mktemp("held")
    holder = subprocess.Popen([sys.executable, "-c",
                               "import time\nfrom bladerub.store.lock import folder_lock\n"
                               f"with folder_lock({str(folder)!r}):\n    print('held', flush=True)\n    time.sleep(600)\n"],
                              stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        yield folder, holder.pid
    finally:
        holder.kill()
        holder.wait()


@pytest.mark.parametrize("command", FOLDER_COMMANDS)
def test_a_folder_another_run_holds_is_refused_before_any_work_and_left_as_it_was(command, held_folder, monkeypatch,
                                                                                  capsys, result):
    def work(*args, **kwargs):
        raise AssertionError("work started in a folder another process holds")

    for name in WORK:
        monkeypatch.setattr(name, work)
    folder, pid = held_folder
    before = sorted(folder.iterdir())
    assert main([a.format(result=result) for a in _with_out(command, str(folder))]) == 2
    err = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert len(err) == 1 and err[0].startswith("bladerub: error: --out = ") and f"locked by pid {pid} on " in err[0], err
    assert sorted(folder.iterdir()) == before
