"""numba's compiles are never silent: bladerub.jit.CompileNotice, and ``bladerub compile`` doing them up front."""

from __future__ import annotations

import io

import numpy as np
import pytest
from numba.core import event

from bladerub import jit


@pytest.fixture
def notice():
    """A CompileNotice that announces at once, writing into a string, registered for the test only."""
    listener = jit.CompileNotice(quiet_cpu_s=0.0, stream=io.StringIO())
    event.register("numba:compile", listener)
    yield listener
    event.unregister("numba:compile", listener)


def fresh_kernels():
    """Two kernels, the outer calling the inner, defined anew (never in numba's cache) for each test."""
    @jit.njit
    def inner(x):
        return 2.0 * x

    @jit.njit
    def outer(x):
        return inner(x) + 1.0

    return inner, outer


def test_a_compile_is_announced_and_timed_with_the_kernels_it_compiled(notice):
    inner, outer = fresh_kernels()
    assert outer(1.5) == 4.0
    text = notice.stream.getvalue()
    assert "bladerub: compiling" in text and "fresh_kernels.<locals>.outer" in text
    assert "compiled 2 kernels in" in text and jit.cache_folder() in text
    names = [(name.rsplit(".", 1)[-1], depth) for name, _, depth in notice.compiled]
    assert names == [("inner", 1), ("outer", 0)]          # the callee finishes first, inside its caller
    assert all(seconds >= 0.0 for _, seconds, _ in notice.compiled)


def test_a_second_call_compiles_nothing_and_a_short_compile_stays_silent(notice):
    inner, outer = fresh_kernels()
    outer(1.0)
    before = len(notice.compiled)
    outer(2.0)                         # the same types: the overload is there
    assert len(notice.compiled) == before
    quiet = jit.CompileNotice(stream=io.StringIO())       # the default threshold: 5 s of CPU
    event.register("numba:compile", quiet)
    try:
        inner(np.float32(1.0))         # a new signature, compiled in well under a second
    finally:
        event.unregister("numba:compile", quiet)
    assert [name.rsplit(".", 1)[-1] for name, _, _ in quiet.compiled] == ["inner"]
    assert quiet.stream.getvalue() == ""


def test_compile_command_leaves_nothing_for_a_simulate_to_compile(capsys):
    """After ``bladerub compile``, a simulate of another case with the step loop compiles no kernel: the command
    compiled the signatures every run uses (or found them in the cache)."""
    from dataclasses import replace

    from bladerub.cli import main
    from bladerub.model.case import load_case
    from bladerub.studies.simulate import simulate

    assert main(["compile"]) == 0
    assert "the step loop is compiled" in capsys.readouterr().out
    before = len(jit.COMPILED)
    case = load_case("case3")
    simulate(case, replace(case.run, duration=60.0 / case.speed_rpm, transient=0.01))
    assert [name for name, _, _ in jit.COMPILED[before:] if "timestep" in name] == []
