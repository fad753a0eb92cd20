"""Harmonic balance against time integration: accuracy, the time to one steady state, continuation speed.

    python benchmarks/bench_steady.py [--cases case2,case4,compressor] [--harmonics 30,40,60] [--converged] [--repeat 3] [--json]
    python benchmarks/bench_steady.py --continuation [--harmonics 16]
    python benchmarks/bench_steady.py --compressor [--compressor-harmonics 40] [--compressor-blades "1;1,2,3,25"]
    python benchmarks/bench_steady.py --whole-compressor [--compressor-harmonics 40]
    python benchmarks/bench_steady.py --branch --harmonics 24 [--branch-case case2] [--branch-speeds 900,1100]
        [--branch-points 100] [--branch-runs 100] [--branch-step 0.01]

The accuracy table compares `steady` (H harmonics) with `simulate` on its default transient and
record: rotor X at 1×, 4×, 8×, 16×, casing X acceleration at 4×…24×, blade 1's 22×, each blade's
peak normal force; each ratio is steady / simulate. The time to the same accuracy: the shortest
transient after which `simulate` is within 1 % of its own long run on
the same quantities (two revolutions recorded), against the time `steady` takes to the same record of two
revolutions (one process, one core, CPU seconds, both measured in this run, each the least of ``--repeat`` runs;
both are warmed up first so that no compilation is counted), and their ratio. ``compressor`` among the cases: the compressor preset at 10,500 rev/min,
δ0 = 50 µm, blade 1 rubbing. ``--converged``: the quantities of both also against `simulate` at a quarter of the
default time step, where the default run's own time-step error shows. The
continuation of case 2 over 950–1050 rev/min at H = 16 (no stability) follows, in points per
second; ``--continuation`` times only that.

Main's dense path against the structured one (``SteadyProblem(dense=True)``: the dense θ-harmonics rebuilt
at the speed and A_OO factorised whole per harmonic; the default: RotorAtSpeed's entries and HubHill's
per-harmonic block solves with the hubs' Schur complement), in the same run, CPU seconds
(``time.process_time``, the machine being shared), one BLAS thread, the CPU named from /proc/cpuinfo:
the continuation above, and (``--compressor``, or the default run) one steady state of the ``compressor``
preset (567 DOF, 24 + 30 blades) at 10,500 rev/min, δ0 = 50 µm, with each set of rubbing blades of
``--compressor-blades`` (sets separated by ";"): the linear part's condensation, Newton's solve, and the
largest difference of the two states, relative to the state's largest coefficient.

``--whole-compressor``: the whole ``steady_state`` of that case with blade 1 rubbing (from the case to the
Dataset, warmed up on a small problem first so that no compilation is counted), in CPU seconds, and the
modes its result carries (``result_modes`` at the speed) timed alone. Run it with another checkout's
``PYTHONPATH`` for a before/after.

``--branch``: a speed branch of ``--branch-points`` points (``continue_case``, H the first of ``--harmonics``,
no stability, steps of at most ``--branch-step``) against ``simulate`` at its points' speeds, each run the
shortest within 1 % of that speed's default run on the quantities above (``--branch-runs`` of them timed,
evenly spread, the mean scaled to all points); CPU seconds, and the branch's worst ratio to the default runs.
"""

from __future__ import annotations

import argparse
import json
import os
import time
import warnings

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402


from machine import cpu_model  # noqa: E402
from bladerub.model.case import BUILTIN_CASES, Case, RunOptions  # noqa: E402
from bladerub.post.features import fault_features  # noqa: E402
from bladerub.studies.simulate import simulate  # noqa: E402
from bladerub.studies.steady import steady_state  # noqa: E402

QUANTITIES = ([("rotor_x", k) for k in (1, 4, 8, 16)] + [("casing_x_acc", k) for k in (4, 8, 12, 16, 20, 24)]
              + [("blade1_bending", 22)])


def measured(features: dict) -> dict:
    out = {f"{name} {k}x": features["signals"][name]["harmonics"][k - 1] for name, k in QUANTITIES}
    for b in features["blades"]:
        if b["peak_normal_force_n"] > 0:
            out[f"peak Fn blade {b['blade']}"] = b["peak_normal_force_n"]
    return out


def ratios(a: dict, b: dict) -> dict:
    return {k: a[k] / b[k] for k in b}


def fastest_simulate_within(case, reference: dict, tolerance: float = 0.01,
                            clock=time.perf_counter) -> tuple[float, float]:
    """(transient, seconds) of the shortest run, two revolutions recorded, within tolerance of the reference."""
    rev = 60.0 / case.speed_rpm
    for transient in (0.05, 0.1, 0.15, 0.2, 0.3, 0.4):
        start = clock()
        f = fault_features(simulate(case, RunOptions(transient=transient, duration=2 * rev)))
        seconds = clock() - start
        # two revolutions put harmonic k on bin 2k, clear of its neighbours' Hann leakage (bins 2k ± 1)
        if all(abs(r - 1) <= tolerance for r in ratios(measured(f), reference).values()):
            return transient, seconds
    return float("nan"), float("nan")


COMPRESSOR_CASE = Case("compressor", "compressor", 10500.0, 50.0, (1,))   # ``--cases compressor``


def named_case(name: str) -> Case:
    return COMPRESSOR_CASE if name == "compressor" else BUILTIN_CASES[name]


def worst(r: dict) -> tuple[str, float]:
    return max(r.items(), key=lambda kv: abs(kv[1] - 1))


def features_of(ds):
    return ds, fault_features(ds)


def least_time(repeat: int, run, clock=time.process_time):
    """(the least of ``repeat`` timings of run(), its last result): one core's speed here drifts by 10-20 %."""
    times = []
    for _ in range(repeat):
        start = clock()
        out = run()
        times.append(clock() - start)
    return min(times), out


def accuracy(cases, harmonics, converged: bool = False, repeat: int = 1) -> list[dict]:
    """Per case and H: steady against the shortest simulate within 1 % of simulate's default run, both recording
    the same two revolutions, CPU seconds, each the least of ``repeat`` timings. ``converged``: each also against
    simulate at a quarter of the default time step (the default run's own time-step error shows there)."""
    rows = []
    clock = time.process_time
    for name in cases:
        case = named_case(name)
        rev = 60.0 / case.speed_rpm
        record = RunOptions(duration=2 * rev)
        simulate(case, RunOptions(duration=0.1, transient=0.0))   # compile and warm up
        with warnings.catch_warnings(record=True):
            warnings.simplefilter("always")
            for h in harmonics:     # as simulate: warmed up on the same problem, so no first-call cost is counted
                steady_state(case, n_harmonics=h, run=record)
        start = clock()
        reference = measured(fault_features(simulate(case)))
        t_sim = clock() - start
        transient, t_fast = fastest_simulate_within(case, reference, clock=clock)
        if repeat > 1 and transient == transient:
            t_fast = min(t_fast, least_time(repeat - 1, lambda: fault_features(simulate(
                case, RunOptions(transient=transient, duration=2 * rev))))[0])
        fine = (measured(fault_features(simulate(case, RunOptions(dt=RunOptions().dt / 4)))) if converged else None)
        for h in harmonics:
            with warnings.catch_warnings(record=True):
                warnings.simplefilter("always")
                # the features inside the timing, as in simulate's (fastest_simulate_within)
                t_hb, (ds, features) = least_time(repeat, lambda: features_of(steady_state(case, n_harmonics=h,
                                                                                           run=record)))
            found = measured(features)
            r = ratios(found, reference)
            row = {"case": name, "harmonics": h, "time_samples": ds.attrs["time_samples"],
                   "newton_iterations": ds.attrs["newton_iterations"],
                   "top_energy_fraction": ds.attrs["top_energy_fraction"], "steady_cpu_s": t_hb,
                   "simulate_default_cpu_s": t_sim, "simulate_1pct_transient_s": transient,
                   "simulate_1pct_cpu_s": t_fast, "speedup_vs_1pct_simulate": t_fast / t_hb,
                   "worst_ratio": worst(r), "ratios": r}
            if fine is not None:
                row["ratios_to_quarter_step"] = {"steady": ratios(found, fine), "simulate default": ratios(reference, fine)}
            rows.append(row)
    return rows


def continuation_speed(harmonics: int) -> dict:
    """The case 2 branch by the structured path and by main's dense one (CPU seconds), the same points."""
    from bladerub.studies import branch

    case = BUILTIN_CASES["case2"]
    structured = branch.SteadyProblem
    out = {"case": "case2", "harmonics": harmonics}
    for name in ("dense", "structured"):
        # the dense reference through the same continuation: continue_case makes its SteadyProblem by name
        branch.SteadyProblem = ((lambda *a, **k: structured(*a, **k, dense=True)) if name == "dense" else structured)
        try:
            start = time.process_time()
            with warnings.catch_warnings(record=True):
                warnings.simplefilter("always")
                br = branch.continue_case(case, "speed", 950.0, 1050.0, n_harmonics=harmonics, step=0.2,
                                          stability=False)
            seconds = time.process_time() - start
        finally:
            branch.SteadyProblem = structured
        out[name] = {"points": br.sizes["point"], "cpu_s": seconds, "points_per_second": br.sizes["point"] / seconds,
                     "state": br["state"].values, "speed_rpm": br["speed_rpm"].values}
    a, b = out["dense"].pop("state"), out["structured"].pop("state")
    lam_a, lam_b = out["dense"].pop("speed_rpm"), out["structured"].pop("speed_rpm")
    out["points"], out["seconds"] = out["structured"]["points"], out["structured"]["cpu_s"]
    out["points_per_second"] = out["structured"]["points_per_second"]
    out["speedup"] = out["dense"]["cpu_s"] / out["structured"]["cpu_s"]
    # the points' places follow the step control (a finite-difference tangent), so they differ a little too
    same = a.shape == b.shape
    out["largest_state_difference"] = float(np.abs(a - b).max() / np.abs(a).max()) if same else "different point counts"
    out["largest_speed_difference_rpm"] = float(np.abs(lam_a - lam_b).max()) if same else "different point counts"
    return out


def branch_against_simulate(case_name: str, start_rpm: float, end_rpm: float, harmonics: int, n_points: int,
                            n_runs: int, step: float) -> dict:
    """A speed branch of n_points points (continue_case, no stability) against ``simulate`` at its points' speeds,
    each the shortest run within 1 % of its own default run on QUANTITIES; CPU seconds. ``simulate`` is timed at
    n_runs of the points, evenly spread, and scaled to n_points; the branch's quantities are compared with the
    default runs at those points (the same ratios as the accuracy table)."""
    from dataclasses import replace

    from bladerub.studies import branch

    case = BUILTIN_CASES[case_name]
    if "max_step" in branch.continue_case.__code__.co_varnames:
        def continue_case(*a, max_step, **k):
            return branch.continue_case(*a, max_step=max_step, **k)
    else:   # a checkout from before continue_case took max_step (a before/after run): its cap set instead
        def continue_case(*a, max_step, **k):
            cap, branch.MAX_STEP = branch.MAX_STEP, max_step
            try:
                return branch.continue_case(*a, **k)
            finally:
                branch.MAX_STEP = cap
    simulate(case, RunOptions(duration=0.1, transient=0.0))   # compile and warm up
    with warnings.catch_warnings(record=True):
        warnings.simplefilter("always")
        continue_case(case, "speed", start_rpm, start_rpm + 0.02 * (end_rpm - start_rpm), n_harmonics=harmonics,
                      step=0.2, max_step=0.05, stability=False)
        begin = time.process_time()
        br = continue_case(case, "speed", start_rpm, end_rpm, n_harmonics=harmonics, step=step, max_step=step,
                           stability=False, max_points=n_points)
        t_branch = time.process_time() - begin
    speeds = br["speed_rpm"].values
    picked = np.unique(np.linspace(0, speeds.size - 1, min(n_runs, speeds.size)).round().astype(int))
    t_runs, worst_branch, transients = [], (None, 1.0), []
    for i in picked:
        at = replace(case, speed_rpm=float(speeds[i]))
        reference = measured(fault_features(simulate(at)))
        transient, seconds = fastest_simulate_within(at, reference, clock=time.process_time)
        t_runs.append(seconds)
        transients.append(transient)
        point = {f"{name} {k}x": float(br["order_amplitude"].sel(channel=name, order=k)[i]) for name, k in QUANTITIES}
        point.update({key: float(br["peak_normal_force"].sel(blade=int(key.split()[-1]))[i])
                      for key in reference if key.startswith("peak Fn")})
        for key, r in ratios(point, reference).items():
            if abs(r - 1) > abs(worst_branch[1] - 1):
                worst_branch = (f"{key} at {speeds[i]:.1f} rev/min", r)
    t_simulate = float(np.mean(t_runs)) * speeds.size
    return {"case": case_name, "harmonics": harmonics, "speed_rpm": [float(speeds[0]), float(speeds[-1])],
            "points": int(speeds.size), "branch_cpu_s": t_branch, "points_per_second": speeds.size / t_branch,
            "simulate_runs_timed": int(picked.size), "simulate_1pct_transients_s": sorted(set(transients)),
            "simulate_1pct_cpu_s_per_run": float(np.mean(t_runs)), "simulate_cpu_s_for_all_points": t_simulate,
            "speedup": t_simulate / t_branch, "worst_branch_ratio": worst_branch,
            "newton_iterations": br["newton_iterations"].values.tolist()}


def print_branch_against_simulate(b: dict) -> None:
    print(f"\n{b['case']} branch {b['speed_rpm'][0]:.0f}-{b['speed_rpm'][1]:.1f} rev/min, H = {b['harmonics']}: "
          f"{b['points']} points in {b['branch_cpu_s']:.2f} s ({b['points_per_second']:.1f} points/s); simulate within "
          f"1 % ({b['simulate_runs_timed']} runs timed, transients {b['simulate_1pct_transients_s']} s) "
          f"{b['simulate_1pct_cpu_s_per_run']:.3f} s a run, {b['simulate_cpu_s_for_all_points']:.2f} s for the "
          f"{b['points']} speeds; speed-up {b['speedup']:.2f}x; the branch's worst ratio to the default runs "
          f"{b['worst_branch_ratio'][1]:.5f} ({b['worst_branch_ratio'][0]})")


def compressor_steady(harmonics: int, blade_sets: list[tuple[int, ...]]) -> list[dict]:
    """One steady state of the compressor preset at 10,500 rev/min by main's dense path and the structured one."""
    from bladerub.studies.steady import SteadyProblem

    rows = []
    for blades in blade_sets:
        case = Case("compressor", "compressor", 10500.0, 50.0, blades)
        row = {"blades": list(blades), "harmonics": harmonics}
        states = {}
        for name in ("dense", "structured"):
            start = time.process_time()
            problem = SteadyProblem(case, harmonics, dense=name == "dense")
            setup = time.process_time()
            hb = problem.at()
            condensed = time.process_time()
            with warnings.catch_warnings(record=True):
                warnings.simplefilter("always")
                z, iterations = hb.solve()
            done = time.process_time()
            states[name] = z
            row[name] = {"setup_cpu_s": setup - start, "condense_cpu_s": condensed - setup,
                         "newton_cpu_s": done - condensed, "newton_iterations": iterations,
                         "total_cpu_s": done - start}
            row["contact_coordinates"] = problem.coupling.shape[0]
        row["speedup"] = row["dense"]["total_cpu_s"] / row["structured"]["total_cpu_s"]
        row["condense_speedup"] = row["dense"]["condense_cpu_s"] / row["structured"]["condense_cpu_s"]
        row["largest_state_difference"] = float(np.abs(states["dense"] - states["structured"]).max()
                                                / np.abs(states["dense"]).max())
        rows.append(row)
    return rows


def whole_compressor(harmonics: int) -> dict:
    """CPU seconds of one whole steady_state of the compressor at 10,500 rev/min (blade 1 rubbing), and of the
    natural modes its result carries, alone."""
    import bladerub
    from bladerub.studies.modes.solve import model_at_speed
    from bladerub.studies.result import result_modes
    from bladerub.studies.steady import SteadyProblem

    case = Case("compressor", "compressor", 10500.0, 50.0, (1,))
    with warnings.catch_warnings(record=True):
        warnings.simplefilter("always")
        SteadyProblem(case, 4).solve()     # compile the rub kernels
        start = time.process_time()
        ds = steady_state(case, n_harmonics=harmonics)
        whole = time.process_time() - start
    model = model_at_speed("compressor", case.speed_rpm)
    start = time.process_time()
    modes = result_modes(model, case.speed_rpm)
    alone = time.process_time() - start
    return {"bladerub": bladerub.__file__, "harmonics": harmonics, "steady_cpu_s": whole, "result_modes_cpu_s": alone,
            "modes": len(modes), "method": modes.method, "highest_mode_hz": float(modes.frequency_hz.max()),
            "natural_frequency_hz": ds["natural_frequency_hz"].values.tolist()}


def print_compressor(rows: list[dict]) -> None:
    for r in rows:
        print(f"\ncompressor at 10,500 rev/min, H = {r['harmonics']}, blades {r['blades']} rubbing "
              f"({r['contact_coordinates']} contact coordinates): states differ by {r['largest_state_difference']:.2g}")
        for name in ("dense", "structured"):
            t = r[name]
            print(f"    {name:10s} setup {t['setup_cpu_s']:6.2f} s, condensation {t['condense_cpu_s']:6.2f} s, "
                  f"Newton {t['newton_cpu_s']:6.2f} s ({t['newton_iterations']} steps): {t['total_cpu_s']:6.2f} s")
        print(f"    speed-up {r['speedup']:.2f}x (condensation {r['condense_speedup']:.1f}x)")


def print_continuation(speed: dict) -> None:
    print(f"\ncontinuation, {speed['case']}, H = {speed['harmonics']}: dense {speed['dense']['points']} points in "
          f"{speed['dense']['cpu_s']:.1f} s, structured {speed['structured']['points']} points in "
          f"{speed['structured']['cpu_s']:.1f} s ({speed['points_per_second']:.3f} points/s), speed-up "
          f"{speed['speedup']:.2f}x; the points differ by {speed['largest_speed_difference_rpm']:.2g} rev/min, "
          f"the states by {speed['largest_state_difference']:.2g} of the largest")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--cases", default="case2,case4")
    p.add_argument("--harmonics", default="30,40,60")
    p.add_argument("--continuation", action="store_true", help="time only the continuation")
    p.add_argument("--compressor", action="store_true", help="time only the compressor's steady states")
    p.add_argument("--whole-compressor", action="store_true",
                   help="time only the compressor's whole steady_state and its result's modes")
    p.add_argument("--compressor-harmonics", type=int, default=40)
    p.add_argument("--compressor-blades", default="1;1,2,3,25",
                   help="sets of rubbing blades of the compressor, separated by ';'")
    p.add_argument("--branch", action="store_true",
                   help="time only a speed branch of --branch-points points against simulate at its speeds")
    p.add_argument("--branch-case", default="case2")
    p.add_argument("--branch-speeds", default="900,1100", help="first and last speed of the branch, rev/min")
    p.add_argument("--branch-points", type=int, default=100)
    p.add_argument("--branch-runs", type=int, default=100, help="simulate runs timed (evenly over the points)")
    p.add_argument("--branch-step", type=float, default=0.01, help="the branch's arclength step (scaled)")
    p.add_argument("--converged", action="store_true",
                   help="the accuracy table also against simulate at a quarter of the default time step")
    p.add_argument("--repeat", type=int, default=3,
                   help="the accuracy table's times: the least of this many runs of each (steady, the simulate found)")
    p.add_argument("--json", action="store_true")
    args = p.parse_args()
    harmonics = [int(h) for h in args.harmonics.split(",")]
    blade_sets = [tuple(int(b) for b in part.split(",")) for part in args.compressor_blades.split(";")]
    if not args.json:
        print(f"CPU: {cpu_model()}, OPENBLAS_NUM_THREADS={os.environ['OPENBLAS_NUM_THREADS']}, CPU seconds")
    if args.whole_compressor:
        result = {"cpu": cpu_model(), "whole_compressor": whole_compressor(args.compressor_harmonics)}
        if args.json:
            print(json.dumps(result, indent=1))
            return
        w = result["whole_compressor"]
        print(f"compressor at 10,500 rev/min, blade 1, H = {w['harmonics']} ({w['bladerub']}): steady_state "
              f"{w['steady_cpu_s']:.2f} s; its result's modes alone {w['result_modes_cpu_s']:.2f} s "
              f"({w['modes']} modes, {w['method']}, up to {w['highest_mode_hz']:.1f} Hz)")
        return
    if args.branch:
        lo, hi = (float(v) for v in args.branch_speeds.split(","))
        result = {"cpu": cpu_model(), "load_average_before": os.getloadavg(),
                  "branch": branch_against_simulate(args.branch_case, lo, hi, harmonics[0], args.branch_points,
                                                    args.branch_runs, args.branch_step),
                  "load_average_after": os.getloadavg()}
        if args.json:
            print(json.dumps(result, indent=1))
        else:
            print_branch_against_simulate(result["branch"])
            print(f"load average before {result['load_average_before']}, after {result['load_average_after']}")
        return
    if args.continuation or args.compressor:
        result = {"cpu": cpu_model()}
        if args.continuation:
            result["continuation"] = continuation_speed(harmonics[0])
        if args.compressor:
            result["compressor"] = compressor_steady(args.compressor_harmonics, blade_sets)
        if args.json:
            print(json.dumps(result, indent=1))
            return
        if args.continuation:
            print_continuation(result["continuation"])
        if args.compressor:
            print_compressor(result["compressor"])
        return
    rows = accuracy(args.cases.split(","), harmonics, args.converged, args.repeat)
    speed = continuation_speed(16)
    compressor = compressor_steady(args.compressor_harmonics, blade_sets)
    if args.json:
        print(json.dumps({"cpu": cpu_model(), "steady": rows, "continuation": speed, "compressor": compressor}, indent=1))
        return
    for r in rows:
        print(f"\n{r['case']}  H = {r['harmonics']} ({r['time_samples']} samples, {r['newton_iterations']} Newton "
              f"steps, top-3 energy {r['top_energy_fraction']:.2g}): steady {r['steady_cpu_s']:.2f} s; simulate "
              f"default {r['simulate_default_cpu_s']:.2f} s, within 1 % after a {r['simulate_1pct_transient_s']} s "
              f"transient in {r['simulate_1pct_cpu_s']:.2f} s; speed-up {r['speedup_vs_1pct_simulate']:.3f} "
              f"(CPU s, both recording two revolutions)")
        converged = r.get("ratios_to_quarter_step")
        if converged:
            print(f"    {'':22s} {'to default':>10s} {'steady/dt/4':>11s} {'default/dt/4':>12s}")
        for k, v in r["ratios"].items():
            tail = (f" {converged['steady'][k]:11.5f} {converged['simulate default'][k]:12.5f}" if converged else "")
            print(f"    {k:22s} {v:10.5f}{tail}")
    print_continuation(speed)
    print_compressor(compressor)


if __name__ == "__main__":
    main()
