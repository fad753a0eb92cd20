"""Time integration speed: the compiled integrator against the dense reference and its flop ceiling.

    python benchmarks/bench_simulate.py [--steps 100000] [--reference-steps 3000] [--pairs 3] [--dt 1e-5]
                                        [--two-stage-steps 50000] [--two-stage-reference-steps 300]
                                        [--shaft-steps 50000] [--shaft-reference-steps 600]
                                        [--stiff-steps 50000] [--stiff-reference-steps 1500]
                                        [--memory-duration 10] [--json]
    python benchmarks/bench_simulate.py --memory [--durations 3,30] [--memory-dt 4e-5] [--json]

Case 4 (four blades rubbing) on the test-rig preset at its full model size; beside it the two-stage
rub case (examples/two-stage-rub.toml: the two-stage preset, 28 blades, stage 2 rubbing; two 6-DOF
hubs in the compiled solver), case 4 against a stiff contact (``stiff_contact``: the casing's
contact_stiffness 1000 times its mount's, at dt = 4e-5 s, where the contact iteration needs
Newton's step), and case 4 on the rig with its shaft cut into 10, 20 and 40 elements
(each element split in equal parts, the parts on the same nodes as before), to show how the cost
grows with the shaft. Both integrators start from the same static state and record every 5th step,
band-limited (each step's row through the recording's filter from the first step on, as a run's
record after its transient; the ceiling counts that work too).

Speeds are CPU time (``time.process_time``, one BLAS thread, kernels compiled or loaded first) of
``--pairs`` alternating pairs of runs, compiled then reference, each from the start: ``steps_per_s``
and ``reference_steps_per_s`` are the median of the pairs, ``speedup`` the median of each pair's
ratio, so that a load that comes and goes affects both sides of a pair alike.

``ceiling_steps_per_s`` is how fast the step would run if each of its flops ran at the speed this
machine reaches on a compiled dense matrix-vector product of the length of the loop that flop is in
(``matvec_gflops_by_size``, measured here on square size × size products, the best of several
interleaved rounds): the flops (``flops_per_step``) counted from the structures the kernels traverse
by :mod:`bladerub.solvers.timestep.step_cost`, with the contact work the loop counted in these runs.
``ceiling_gflops`` is the rate that implies; ``fraction_of_ceiling`` is steps_per_s over the ceiling.
A step's products are not square: most are a few rows of a long loop. ``chained_ceiling_steps_per_s``
runs that same kernel on the step's own shapes (each loop length's flops as rows of that length, every
shape on its own matrix, all of them one after another, as a step does; the best of rounds spread over
the run): what a step made of nothing but the ceiling's products would reach; ``fraction_of_chained_ceiling``
is steps_per_s over it. ``max_rel_diff`` compares the two integrators over the reference's steps,
channel by channel (largest difference over the channel's largest value).
``cpu`` names the CPU (/proc/cpuinfo's model name): the ratios differ between CPUs (README, Performance).
``peak_rss_mb`` is the peak memory of a separate process running ``simulate`` on case 4 for
``--memory-duration`` seconds of physical time with the compiled integrator.

``--memory`` measures only how memory grows with a run's length: ``bladerub simulate case4`` (the
command as a user runs it: rows streamed to disk, result.nc, features, figure), once per duration,
each in its own process, and prints each one's peak RSS and its ratio to the shortest run's.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time
import tomllib
from dataclasses import replace
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from numba import njit  # noqa: E402

from bladerub.model.system import System, load_system, refined_shaft  # noqa: E402
from bladerub.store import presets  # noqa: E402
from bladerub.solvers.dense_kernels import FAST, dense_matvec  # noqa: E402
from bladerub.solvers.timestep.newmark import initial_state  # noqa: E402
from bladerub.solvers.timestep.step_cost import step_cost  # noqa: E402
from bladerub.model.case import BUILTIN_CASES, RunOptions, load_case  # noqa: E402
from bladerub.contact.rubbing_rotor import RubbingRotor  # noqa: E402
from bladerub.studies.simulate import CHUNK_STEPS, compiled_stepper, integrate_recorded  # noqa: E402
from bladerub.studies.result import recorded_channels, recording_start  # noqa: E402
from machine import cpu_model  # noqa: E402

RECORD_EVERY = 5
# case 4 against a casing whose contact is this many times its mount's stiffness, at the case's own
# step: the fixed-point contact iteration alone does not converge there (Newton's step does)
STIFF_CONTACT, STIFF_DT = 1000.0, 4e-5
TWO_STAGE_CASE = Path(__file__).resolve().parent.parent / "examples" / "two-stage-rub.toml"
SHAFT_ELEMENTS = (10, 20, 40)


@njit(cache=False, fastmath=FAST)
def _matvec_repeated(a, x, y, repeats):
    """The step loop's own dense product (inlined), repeated: the rate its ceiling is charged at."""
    n, m = a.shape
    for _ in range(repeats):
        dense_matvec(a, x, y, n, m)
        x[0] += 1e-300 * y[0]      # a dependence, so that the compiler cannot drop repeats


RATES: dict[int, float] = {}
# a load on this shared machine only ever slows a product, in spells of a second or more: each size is
# timed in several rounds, every round over all the sizes a ceiling needs, and its best round kept
RATE_ROUNDS, RATE_ROUND_SECONDS = 7, 0.02


def _timed_repeats(a, x, y, seconds: float) -> int:
    """How many products take at least ``seconds`` of CPU time (compiling the kernel first)."""
    repeats = 64
    _matvec_repeated(a, x, y, 10)
    while True:
        start = time.process_time()
        _matvec_repeated(a, x, y, repeats)
        if time.process_time() - start >= seconds:
            return repeats
        repeats *= 2


def measure_matvec_rates(sizes, rounds: int = RATE_ROUNDS, seconds: float = RATE_ROUND_SECONDS) -> dict[int, float]:
    """The GFLOP/s of a compiled dense size × size matrix-vector product for each size, operands in cache (CPU
    time): the best of ``rounds`` interleaved rounds of about ``seconds`` each."""
    rng = np.random.default_rng(0)
    operands = {size: (rng.standard_normal((size, size)), rng.standard_normal(size), np.zeros(size))
                for size in sizes}
    repeats = {size: _timed_repeats(*operands[size], seconds) for size in sizes}
    best = dict.fromkeys(sizes, 0.0)
    for _ in range(rounds):
        for size in sizes:
            start = time.process_time()
            _matvec_repeated(*operands[size], repeats[size])
            spent = time.process_time() - start
            best[size] = max(best[size], 2.0 * size * size * repeats[size] / spent / 1e9)
    return best


def ceiling_seconds(lengths) -> float:
    """A step's time with each (flops, loop length) pair at the dense matrix-vector rate of that length."""
    sized = [(flops, int(min(max(round(length), 2), 512))) for flops, length in lengths]
    missing = sorted({size for _, size in sized} - RATES.keys())
    RATES.update(measure_matvec_rates(missing))
    return sum(flops / (RATES[size] * 1e9) for flops, size in sized)


@njit(cache=False, fastmath=FAST)
def _chained_products(values, offsets, rows, cols, x, y, steps):
    """A step made of nothing but the ceiling's own dense products, one after another, each on its own matrix."""
    for _ in range(steps):
        for k in range(rows.size):
            r, c = rows[k], cols[k]
            dense_matvec(values[offsets[k]:offsets[k] + r * c].reshape((r, c)), x, y, r, c)
        x[0] += 1e-300 * y[0]


def chained_step(lengths, steps: int = 20_000):
    """A timer of a step made of each (flops, loop length) pair as a dense product of rows of that length (as many
    rows as its flops need), all of them one after another: the ceiling's own kernel on the step's shapes, its
    matrices as large as the step's. Each call times ``steps`` such steps (CPU time) and returns a step's time."""
    sized = [(flops, int(min(max(round(length), 2), 512))) for flops, length in lengths if flops > 0]
    cols = np.array([size for _, size in sized], dtype=np.int64)
    rows = np.array([max(1, round(flops / (2 * size))) for flops, size in sized], dtype=np.int64)
    offsets = np.concatenate([[0], np.cumsum(rows * cols)[:-1]]).astype(np.int64)
    rng = np.random.default_rng(0)
    values, x, y = rng.standard_normal(int((rows * cols).sum())), rng.standard_normal(cols.max()), np.zeros(rows.max())
    _chained_products(values, offsets, rows, cols, x, y, 10)

    def step_seconds() -> float:
        start = time.process_time()
        _chained_products(values, offsets, rows, cols, x, y, steps)
        return (time.process_time() - start) / steps
    return step_seconds


def stiff_contact_system(factor: float) -> System:
    """The test rig with its casing's contact_stiffness ``factor`` times the mount's kx."""
    table = tomllib.loads(presets.read_text("test-rig")[0])
    table["casing"]["contact_stiffness"] = factor * table["casing"]["kx"]
    return System.from_dict(table)


def compiled_run(rotor: RubbingRotor, dt: float, n_steps: int):
    """CPU seconds, recorded rows and the loop's counters of n_steps compiled steps from the static state."""
    run = RunOptions(dt=dt)
    channels = recorded_channels(rotor)
    rows = np.zeros((n_steps // RECORD_EVERY, channels.row_width))
    recording = channels.recording(0, RECORD_EVERY)
    stepper = compiled_stepper(rotor, run)
    state = initial_state(rotor, 0.0, *rotor.static_state())
    q, v, a = state.q.copy(), state.v.copy(), state.a.copy()
    clock, step = np.array([0.0]), np.array([0], dtype=np.int64)
    pending = recording_start(rotor, recording, state)
    start = time.process_time()
    while step[0] < n_steps:
        status = stepper.advance(q, v, a, clock, step, min(CHUNK_STEPS, n_steps - int(step[0])), recording, rows,
                                 pending=pending)
        if status != 0:
            raise SystemExit(f"the compiled run stopped at step {int(step[0])} (status {status})")
    return time.process_time() - start, rows, stepper, recording


def reference_run(rotor: RubbingRotor, dt: float, n_steps: int) -> tuple[float, np.ndarray]:
    """CPU seconds and the rows complete after n_steps reference steps (the last ones' filter reads past the end)."""
    run = RunOptions(dt=dt, integrator="reference")
    channels = recorded_channels(rotor)
    rows = np.zeros((n_steps // RECORD_EVERY, channels.row_width))
    recording = channels.recording(0, RECORD_EVERY)
    state = initial_state(rotor, 0.0, *rotor.static_state())
    start = time.process_time()
    integrate_recorded(rotor, run, state, n_steps, recording, rows)
    return time.process_time() - start, rows[:recording.rows_by(n_steps)]


def measured(rotor: RubbingRotor, dt: float, steps: int, reference_steps: int, pairs: int) -> dict:
    """Paired, alternating CPU-time runs of both integrators, the step's flop count and its ceiling."""
    compiled_run(rotor, dt, 1000)            # compile (or load the cache) first
    fast, slow, chained, chained_best = [], [], None, np.inf
    for _ in range(pairs):
        fast_s, fast_rows, stepper, recording = compiled_run(rotor, dt, steps)
        ref_s, ref_rows = reference_run(rotor, dt, reference_steps)
        fast.append(fast_s / steps)
        slow.append(ref_s / reference_steps)
        # a round of the chained step after each pair and more after the last, the best kept: the rounds
        # spread over the run, so that one slow spell of the machine does not set it
        chained = chained or chained_step(step_cost(stepper, stepper.stats, recording)["lengths"])
        chained_best = min(chained_best, chained())
    cost = step_cost(stepper, stepper.stats, recording)
    steps_per_s = 1.0 / float(np.median(fast))
    lengths = cost.pop("lengths")
    ceiling = 1.0 / ceiling_seconds(lengths)
    chained_ceiling = 1.0 / min(chained_best, *(chained() for _ in range(RATE_ROUNDS)))
    return {
        "dt_s": dt,
        "n_dof": rotor.n_dof,
        "stages": len(rotor.stage_disk_nodes),
        "blades": len(rotor.blade_slices),
        "shaft_elements": len(rotor.system.shaft.element_lengths),
        "steps": steps,
        "reference_steps": reference_steps,
        "pairs": pairs,
        "steps_per_s": steps_per_s,
        "reference_steps_per_s": 1.0 / float(np.median(slow)),
        "us_per_step": 1e6 / steps_per_s,
        "sim_s_per_wall_s": steps_per_s * dt,
        "speedup": float(np.median(np.array(slow) / np.array(fast))),
        "ceiling_steps_per_s": ceiling,
        "fraction_of_ceiling": steps_per_s / ceiling,
        "ceiling_gflops": ceiling * cost["flops_per_step"] / 1e9,
        "chained_ceiling_steps_per_s": chained_ceiling,
        "fraction_of_chained_ceiling": steps_per_s / chained_ceiling,
        "gflops": steps_per_s * cost["flops_per_step"] / 1e9,
        **cost,
        "max_rel_diff": max_relative_difference(fast_rows[:len(ref_rows)], ref_rows),
    }


def max_relative_difference(rows: np.ndarray, reference: np.ndarray) -> float:
    scale = np.abs(reference).max(axis=0)
    diff = np.abs(rows - reference).max(axis=0)
    return float(np.max(np.where(scale > 0, diff / np.where(scale > 0, scale, 1.0), diff)))


def memory_of_long_run(duration: float, dt: float) -> float:
    code = (
        "import resource, sys\n"
        "from bladerub import BUILTIN_CASES, RunOptions, simulate\n"
        f"simulate(BUILTIN_CASES['case4'], RunOptions(duration={duration}, transient=0.0, dt={dt}))\n"
        "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True)
    return int(out.stdout.split()[-1]) / 1024.0


def peak_rss_of_cli_run(duration: float, dt: float, folder: str) -> float:
    """Peak RSS (MB) of one ``bladerub simulate`` process, from its own rusage (os.wait4)."""
    cmd = [sys.executable, "-c", "import sys; from bladerub.cli import main; sys.exit(main())", "simulate", "case4",
           "--out", folder, "--duration", str(duration), "--dt", str(dt), "--quiet", "--overwrite"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        raise SystemExit(f"simulate --duration {duration} failed: {proc.stderr.read().decode()}")
    return usage.ru_maxrss / 1024.0


def memory_main(args) -> int:
    import tempfile

    durations = [float(d) for d in args.durations.split(",")]
    with tempfile.TemporaryDirectory() as tmp:
        peak_rss_of_cli_run(min(durations), args.memory_dt, f"{tmp}/warm")   # compile or load the cache first
        peaks = {d: peak_rss_of_cli_run(d, args.memory_dt, f"{tmp}/run-{d:g}") for d in durations}
    base = peaks[min(durations)]
    result = {"cpu": cpu_model(), "dt_s": args.memory_dt, "peak_rss_mb": {f"{d:g}": mb for d, mb in peaks.items()},
              "ratio_to_shortest": {f"{d:g}": mb / base for d, mb in peaks.items()}}
    if args.json:
        print(json.dumps(result))
        return 0
    print(f"bladerub simulate case4, dt = {args.memory_dt:g} s: peak RSS by recorded duration")
    for d, mb in peaks.items():
        print(f"  {d:8g} s: {mb:7.0f} MB   ({mb / base:.3f} x the {min(durations):g} s run)")
    return 0


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--memory", action="store_true", help="only the peak memory of CLI runs of several durations")
    p.add_argument("--durations", default="3,30", help="with --memory: recorded durations (s)")
    p.add_argument("--memory-dt", type=float, default=4e-5, help="with --memory: the time step (s)")
    p.add_argument("--steps", type=int, default=100_000, help="steps of the compiled integrator, case 4")
    p.add_argument("--reference-steps", type=int, default=3_000, help="steps of the reference integrator, case 4")
    p.add_argument("--pairs", type=int, default=3, help="alternating pairs of runs (compiled, reference)")
    p.add_argument("--dt", type=float, default=1e-5)
    p.add_argument("--two-stage-steps", type=int, default=50_000, help="steps of the compiled integrator, two stages")
    p.add_argument("--two-stage-reference-steps", type=int, default=300,
                   help="steps of the reference integrator, two stages (about 25 ms each)")
    p.add_argument("--shaft-steps", type=int, default=50_000, help="compiled steps of each shaft variant")
    p.add_argument("--shaft-reference-steps", type=int, default=600,
                   help="reference steps of the 10-element shaft (fewer for the longer ones, ∝ 1/elements)")
    p.add_argument("--stiff-steps", type=int, default=50_000,
                   help=f"compiled steps of case 4, contact {STIFF_CONTACT:g} times as stiff (dt = {STIFF_DT:g} s)")
    p.add_argument("--stiff-reference-steps", type=int, default=1_500, help="reference steps of that case")
    p.add_argument("--memory-duration", type=float, default=10.0,
                   help="physical seconds of the memory run (0 to skip)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    args = p.parse_args(argv)
    if args.memory:
        return memory_main(args)
    if args.reference_steps > args.steps or args.two_stage_reference_steps > args.two_stage_steps:
        p.error("the reference steps must not exceed the compiled ones")

    result = {"cpu": cpu_model(), "load_average": os.getloadavg()[0], "dt_s": args.dt}
    case4, two_stage = BUILTIN_CASES["case4"], load_case(str(TWO_STAGE_CASE))
    runs = (("case4", case4, args.steps, args.reference_steps),
            ("two_stage", two_stage, args.two_stage_steps, args.two_stage_reference_steps))
    for key, case, steps, reference_steps in runs:
        rotor = RubbingRotor(load_system(case.system), case)
        result[key] = {"case": case.name, **measured(rotor, args.dt, steps, reference_steps, args.pairs)}
    rig = load_system(case4.system)
    stiff = stiff_contact_system(STIFF_CONTACT)
    result["stiff_contact"] = {"case": case4.name, "contact_stiffness_over_kx": STIFF_CONTACT,
                               **measured(RubbingRotor(stiff, replace(case4, system=stiff)), STIFF_DT,
                                          args.stiff_steps, args.stiff_reference_steps, args.pairs)}
    result["shaft_elements"] = {}
    for elements in SHAFT_ELEMENTS:
        parts = elements // len(rig.shaft.element_lengths)
        system = refined_shaft(rig, parts)
        case = replace(case4, system=system, output_node=(case4.output_node - 1) * parts + 1)
        reference_steps = max(RECORD_EVERY * 10, args.shaft_reference_steps // parts)
        result["shaft_elements"][str(elements)] = measured(RubbingRotor(system, case), args.dt, args.shaft_steps,
                                                           reference_steps, args.pairs)
    by_elements = result["shaft_elements"]
    result["cost_40_over_10_elements"] = by_elements["10"]["steps_per_s"] / by_elements["40"]["steps_per_s"]
    result["two_stage_over_case4_steps_per_s"] = result["two_stage"]["steps_per_s"] / result["case4"]["steps_per_s"]
    result["matvec_gflops_by_size"] = {str(k): RATES[k] for k in sorted(RATES)}
    result["benchmark_peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    result["memory_duration_s"] = args.memory_duration
    result["peak_rss_mb"] = memory_of_long_run(args.memory_duration, args.dt) if args.memory_duration > 0 else None
    if args.json:
        print(json.dumps(result))
        return 0
    print(f"CPU: {result['cpu']}; one BLAS thread; load average {result['load_average']:.2f}")
    print("dense matrix-vector rates on this machine (GFLOP/s by size): "
          + ", ".join(f"{k}: {v:.1f}" for k, v in result["matvec_gflops_by_size"].items()))
    shafts = [(f"shaft of {n} elements, case 4", by_elements[str(n)]) for n in SHAFT_ELEMENTS]
    stiff_title = f"case 4, contact {STIFF_CONTACT:g} x the casing mount's stiffness"
    for title, r in [("case 4 on the test rig", result["case4"]), ("two-stage rub case", result["two_stage"]),
                     (stiff_title, result["stiff_contact"]), *shafts]:
        print(f"{title}: {r['n_dof']} DOF, {r['blades']} blades on {r['stages']} stage(s), dt = {r['dt_s']:g} s")
        print(f"  compiled : {r['steps_per_s']:10,.0f} steps/s ({r['us_per_step']:.1f} µs per step, CPU time, "
              f"median of {r['pairs']} runs of {r['steps']:,} steps)")
        print(f"  reference: {r['reference_steps_per_s']:10,.0f} steps/s over {r['reference_steps']:,} steps")
        print(f"  speed-up : {r['speedup']:.1f}x (median of the pairs)")
        print(f"  work     : {r['flops_per_step']:,.0f} flops, {r['bytes_per_step']:,.0f} bytes per step; "
              f"{r['contact_step_fraction']:.0%} of steps in contact, {r['iterations_per_contact_step']:.2f} "
              f"iterations each ({r['newton_step_fraction']:.1%} of steps by Newton's step); "
              f"{r['solves_per_step']:.2f} solves per step")
        print(f"  ceiling  : {r['ceiling_steps_per_s']:10,.0f} steps/s ({r['ceiling_gflops']:.1f} GFLOP/s); the loop "
              f"runs at {r['fraction_of_ceiling']:.0%} of it ({r['gflops']:.1f} GFLOP/s)")
        print(f"  chained  : {r['chained_ceiling_steps_per_s']:10,.0f} steps/s, the ceiling's own products on the step's "
              f"shapes one after another; the loop runs at {r['fraction_of_chained_ceiling']:.0%} of it")
        print(f"  largest relative difference over {r['reference_steps']:,} steps: {r['max_rel_diff']:.2e}")
    print(f"40-element shaft over 10-element, cost per step: {result['cost_40_over_10_elements']:.2f}")
    print(f"two-stage steps/s over case 4's: {result['two_stage_over_case4_steps_per_s']:.2f}")
    if result["peak_rss_mb"] is not None:
        print(f"  peak memory of a {args.memory_duration:g} s run: {result['peak_rss_mb']:.0f} MB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
