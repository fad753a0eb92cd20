"""Sweep throughput: points per second on 1 and 2 Dask workers, the parallel efficiency, and a 1000-point forecast.

    python benchmarks/bench_sweep.py [--points 6] [--duration 1.0] [--json]

Each point is a rub simulation of case 4 (all four blades rubbing, δ0 = 50 µm) at its own speed
near 986 rev/min, ``--duration`` seconds recorded after a 0.2 s transient, saved to its point file
by the worker (``sweep.run_point``, the unit of work ``run_sweep`` hands a worker). For 1 and 2
workers: the local Dask cluster ``run_sweep`` starts (``sweep.local_cluster``) is started and warmed (one
point each, so that imports and the compiled kernels are loaded, as a long sweep's first point
would), then ``--points`` points are timed from submission to the last completion. The parallel
efficiency is (rate on 2)/(2 × rate on 1). The CPU seconds the workers spent per point, the
cluster's start-up and the load average (before and after) are printed beside: the machine is
shared, and an efficiency measured while other work runs is a lower bound. The forecast for a
1000-point sweep on N workers is 1000 points / (N × the 1-worker rate × the 2-worker efficiency),
plus one start-up: it assumes the efficiency measured on 2 workers holds on N idle cores.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from bladerub.model.case import BUILTIN_CASES, RunOptions  # noqa: E402
from bladerub.studies.sweep import local_cluster, run_point  # noqa: E402

SPEED_RPM = 986.4
FORECAST_POINTS = 1000


def point_cases(count: int, duration: float, offset: int) -> list:
    """``count`` case-4 points at distinct speeds (offset keeps the warm-up points apart)."""
    run = RunOptions(duration=duration, transient=0.2)
    base = dataclasses.replace(BUILTIN_CASES["case4"], run=run)
    return [dataclasses.replace(base, name=f"bench-{offset + i}", speed_rpm=SPEED_RPM + 2.0 * (offset + i))
            for i in range(count)]


def process_seconds() -> float:
    return time.process_time()


def timed_workers(workers: int, count: int, duration: float, folder: Path) -> dict:
    from dask.distributed import Client, wait

    start = time.perf_counter()
    cluster = local_cluster(workers)
    client = Client(cluster)
    try:
        warm = point_cases(workers, duration, 1000 * workers)
        futures = [client.submit(run_point, case, str(folder / f"{case.name}.nc"), workers=[address], pure=False)
                   for case, address in zip(warm, client.scheduler_info()["workers"])]
        wait(futures)
        for f in futures:
            f.result()
        startup = time.perf_counter() - start
        cpu_before = client.run(process_seconds)
        cases = point_cases(count, duration, 100 * workers)
        start = time.perf_counter()
        futures = client.map(run_point, cases, [str(folder / f"{c.name}.nc") for c in cases], pure=False)
        for f in futures:
            f.result()
        seconds = time.perf_counter() - start
        cpu_after = client.run(process_seconds)
    finally:
        client.close()
        cluster.close()
    cpu = sum(cpu_after[w] - cpu_before[w] for w in cpu_after)
    return {"workers": workers, "points": count, "seconds": seconds, "points_per_s": count / seconds,
            "worker_cpu_s_per_point": cpu / count, "startup_s": startup}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--points", type=int, default=6)
    p.add_argument("--duration", type=float, default=1.0, help="seconds recorded per point")
    p.add_argument("--json", action="store_true")
    args = p.parse_args(argv)
    load_before = os.getloadavg()
    with tempfile.TemporaryDirectory(prefix="bench-sweep-") as tmp:
        runs = {n: timed_workers(n, args.points, args.duration, Path(tmp)) for n in (1, 2)}
    load_after = os.getloadavg()
    one, two = runs[1], runs[2]
    efficiency = two["points_per_s"] / (2.0 * one["points_per_s"])
    forecast = {str(n): FORECAST_POINTS / (n * one["points_per_s"] * (efficiency if n > 1 else 1.0)) + one["startup_s"]
                for n in (1, 2, 4, 8, 16)}
    result = {"points": args.points, "duration_s": args.duration, "cores": os.cpu_count(),
              "load_average_before": load_before[0], "load_average_after": load_after[0],
              "one_worker": one, "two_workers": two, "parallel_efficiency": efficiency,
              "cpu_efficiency": one["worker_cpu_s_per_point"] / two["worker_cpu_s_per_point"],
              "forecast_1000_points_s": forecast}
    if args.json:
        print(json.dumps(result))
        return 0
    print(f"{args.points} points of case 4, {args.duration:g} s recorded each, on {os.cpu_count()} cores "
          f"(load average {load_before[0]:.2f} before, {load_after[0]:.2f} after):")
    for entry in (one, two):
        print(f"  {entry['workers']} worker(s): {entry['points_per_s']:.3f} points/s ({entry['seconds']:.1f} s), "
              f"{entry['worker_cpu_s_per_point']:.2f} CPU s per point, cluster start-up {entry['startup_s']:.1f} s")
    print(f"  parallel efficiency on 2 workers: {efficiency:.2f} (CPU per point, 1 over 2 workers: "
          f"{result['cpu_efficiency']:.2f}); a lower bound where the machine is busy")
    print("  forecast, 1000 points: " + ", ".join(f"{n} workers {s / 60:.1f} min" for n, s in forecast.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
