"""Harmonic balance against time integration: accuracy, the time to one steady state, continuation speed.

    python benchmarks/bench_steady.py [--cases case2,case4] [--harmonics 30,40,60] [--json]
    python benchmarks/bench_steady.py --continuation [--harmonics 16]

The accuracy table compares `steady` (H harmonics) with `simulate` on its default transient and
record: rotor X at 1×, 4×, 8×, 16×, casing X acceleration at 4×…24×, blade 1's 22×, each blade's
peak normal force; each ratio is steady / simulate. The time to the same accuracy: the shortest
transient after which `simulate` is within 1 % of its own long run on
the same quantities (two revolutions recorded), against the time `steady` takes (one process, one core, both measured in
this run; both are warmed up first so that no compilation is counted), and their ratio. The
continuation of case 2 over 950–1050 rev/min at H = 16 (no stability) follows, in points per
second; ``--continuation`` times only that.
"""

from __future__ import annotations

import argparse
import json
import os
import time
import warnings

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


from bladerub.model.case import BUILTIN_CASES, RunOptions  # noqa: E402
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


def fastest_simulate_within(case, reference: dict, tolerance: float = 0.01) -> tuple[float, float]:
    """(transient, seconds) of the shortest run, two revolutions recorded, within tolerance of the reference."""
    rev = 60.0 / case.speed_rpm
    for transient in (0.05, 0.1, 0.15, 0.2, 0.3, 0.4):
        start = time.perf_counter()
        f = fault_features(simulate(case, RunOptions(transient=transient, duration=2 * rev)))
        seconds = time.perf_counter() - start
        # two revolutions put harmonic k on bin 2k, clear of its neighbours' Hann leakage (bins 2k ± 1)
        if all(abs(r - 1) <= tolerance for r in ratios(measured(f), reference).values()):
            return transient, seconds
    return float("nan"), float("nan")


def accuracy(cases, harmonics) -> list[dict]:
    rows = []
    for name in cases:
        case = BUILTIN_CASES[name]
        simulate(case, RunOptions(duration=0.1, transient=0.0))   # compile and warm up
        with warnings.catch_warnings(record=True):
            warnings.simplefilter("always")
            for h in harmonics:     # as simulate: warmed up on the same problem, so no first-call cost is counted
                steady_state(case, n_harmonics=h)
        start = time.perf_counter()
        reference = measured(fault_features(simulate(case)))
        t_sim = time.perf_counter() - start
        transient, t_fast = fastest_simulate_within(case, reference)
        for h in harmonics:
            start = time.perf_counter()
            with warnings.catch_warnings(record=True):
                warnings.simplefilter("always")
                ds = steady_state(case, n_harmonics=h)
            t_hb = time.perf_counter() - start
            r = ratios(measured(fault_features(ds)), reference)
            rows.append({"case": name, "harmonics": h, "time_samples": ds.attrs["time_samples"],
                         "newton_iterations": ds.attrs["newton_iterations"],
                         "top_energy_fraction": ds.attrs["top_energy_fraction"], "steady_s": t_hb,
                         "simulate_default_s": t_sim, "simulate_1pct_transient_s": transient,
                         "simulate_1pct_s": t_fast, "speedup_vs_1pct_simulate": t_fast / t_hb,
                         "worst_ratio": max(r.items(), key=lambda kv: abs(kv[1] - 1)), "ratios": r})
    return rows


def continuation_speed(harmonics: int) -> dict:
    from bladerub.studies.branch import continue_case

    case = BUILTIN_CASES["case2"]
    start = time.perf_counter()
    with warnings.catch_warnings(record=True):
        warnings.simplefilter("always")
        br = continue_case(case, "speed", 950.0, 1050.0, n_harmonics=harmonics, step=0.2, stability=False)
    seconds = time.perf_counter() - start
    return {"case": "case2", "harmonics": harmonics, "points": br.sizes["point"], "seconds": seconds,
            "points_per_second": br.sizes["point"] / seconds}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--cases", default="case2,case4")
    p.add_argument("--harmonics", default="30,40,60")
    p.add_argument("--continuation", action="store_true", help="time only the continuation")
    p.add_argument("--json", action="store_true")
    args = p.parse_args()
    harmonics = [int(h) for h in args.harmonics.split(",")]
    if args.continuation:
        result = continuation_speed(harmonics[0])
        print(json.dumps(result) if args.json else
              f"continuation, {result['case']}, H = {result['harmonics']}: {result['points']} points in "
              f"{result['seconds']:.1f} s, {result['points_per_second']:.3f} points/s")
        return
    rows = accuracy(args.cases.split(","), harmonics)
    speed = continuation_speed(16)
    if args.json:
        print(json.dumps({"steady": rows, "continuation": speed}, indent=1))
        return
    for r in rows:
        print(f"\n{r['case']}  H = {r['harmonics']} ({r['time_samples']} samples, {r['newton_iterations']} Newton "
              f"steps, top-3 energy {r['top_energy_fraction']:.2g}): steady {r['steady_s']:.2f} s; simulate "
              f"default {r['simulate_default_s']:.2f} s, within 1 % after a {r['simulate_1pct_transient_s']} s "
              f"transient in {r['simulate_1pct_s']:.2f} s; speed-up {r['speedup_vs_1pct_simulate']:.3f}")
        for k, v in r["ratios"].items():
            print(f"    {k:22s} {v:.5f}")
    print(f"\ncontinuation, {speed['case']}, H = {speed['harmonics']}: {speed['points']} points in "
          f"{speed['seconds']:.1f} s, {speed['points_per_second']:.3f} points/s")


if __name__ == "__main__":
    main()
