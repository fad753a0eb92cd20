"""Unbalance-response speed: the whole study (speeds, peak searches) and one speed's solve against the dense Hill solve.

    python benchmarks/bench_unbalance.py [--compressor-speeds 60] [--rig-speeds 200] [--dense-speeds 2]

Two systems. The ``compressor`` preset (563 rotor DOFs: 24 + 30 blades, speed-tabled anisotropic
cross-coupled bearings, so that every speed takes the hubs' Schur complement, HubHill) over
``--compressor-speeds`` speeds from 1,000 to 15,000 rev/min at nodes 5 and 9; and the test rig without
its blades and casing (the rotating frame's static solve at every speed: isotropic bearings) over
``--rig-speeds`` speeds from 300 to 12,000 rev/min at nodes 4 and 9, and the test rig itself (its four
blades: the rotating frame too) over the same speeds. For each: the CPU seconds of
``unbalance_response`` (every speed of the curve, the peak searches and half-power points, the model
built once), how many speeds it solved, and, measured in the same run on ``--dense-speeds`` of its
speeds, the seconds of one speed by the fast path beside the dense Hill solve of the same truncation
(periodic_response on build_model(system, speed)'s equations, what the study did before) and their
ratio, with the largest difference of the two. One BLAS thread; CPU seconds are the steadier figure on
a shared machine. ROSS 2.3.0's figure for the rig (1.47 s of CPU for 200 speeds on the project's
2-core machine, measured by the lead) is quoted, not run: ROSS is no dependency.
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from bladerub.model.assembly import build_model, node_dofs  # noqa: E402
from bladerub.model.serialise import system_to_dict  # noqa: E402
from bladerub.model.system import System, load_system  # noqa: E402
from bladerub.solvers.periodic.forced_response import periodic_response  # noqa: E402
from bladerub.studies.unbalance import LinearUnbalanceResponse, unbalance_response  # noqa: E402
from machine import cpu_model  # noqa: E402

ROSS_RIG_CPU_S = 1.47   # ROSS 2.3.0, the bladeless rig over 200 speeds (quoted)


def bladeless_rig() -> System:
    data = system_to_dict(load_system("test-rig"))
    data.pop("blades"), data.pop("casing")
    return System.from_dict(data)


def dense_phasors(system: System, nodes, speed_rpm: float) -> np.ndarray:
    model = build_model(system, speed_rpm)
    speed = speed_rpm * np.pi / 30
    q = periodic_response(*model.equation_harmonics(speed), speed, 3)[1]
    position = np.full(len(model.dofs_full), -1)
    position[model.free] = np.arange(model.n_dof)
    return np.array([q[position[node_dofs(n)][:2]] for n in nodes])


def measure(name: str, system: System, speeds: np.ndarray, nodes, dense_speeds: int) -> dict:
    unbalance_response(system, speeds[:3], nodes=nodes)                # imports and first calls
    start = time.process_time()
    ds = unbalance_response(system, speeds, nodes=nodes)
    study = time.process_time() - start
    counter = LinearUnbalanceResponse(system, nodes, top_speed_rpm=float(speeds[-1]))
    picked = speeds[np.linspace(0, len(speeds) - 1, dense_speeds + 2)[1:-1].astype(int)]
    counter.phasors(float(speeds[0]))                                   # first calls
    fast, dense, worst = 0.0, 0.0, 0.0
    for s in picked:
        start = time.process_time()
        got = counter.phasors(float(s))
        fast += time.process_time() - start
        start = time.process_time()
        want = dense_phasors(system, nodes, float(s))
        dense += time.process_time() - start
        worst = max(worst, float(np.abs(got - want).max() / np.abs(want).max()))
    return {"name": name, "study_cpu_s": study, "criticals": ds.sizes["critical"], "method": ds.attrs["method"],
            "fast_per_speed_s": fast / len(picked), "dense_per_speed_s": dense / len(picked),
            "max_difference": worst}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--compressor-speeds", type=int, default=60)
    parser.add_argument("--rig-speeds", type=int, default=200)
    parser.add_argument("--dense-speeds", type=int, default=2)
    args = parser.parse_args()
    print(f"CPU: {cpu_model()}; one BLAS thread")
    runs = [measure("compressor", load_system("compressor"), np.linspace(1000.0, 15000.0, args.compressor_speeds),
                    (5, 9), args.dense_speeds),
            measure("bladeless rig", bladeless_rig(), np.linspace(300.0, 12000.0, args.rig_speeds), (4, 9),
                    args.dense_speeds),
            measure("test rig (4 blades)", load_system("test-rig"), np.linspace(300.0, 12000.0, args.rig_speeds),
                    (4, 9), args.dense_speeds)]
    for r, n in zip(runs, (args.compressor_speeds, args.rig_speeds, args.rig_speeds)):
        print(f"{r['name']}: unbalance_response over {n} speeds x 2 nodes: {r['study_cpu_s']:.2f} s CPU, "
              f"{r['criticals']} criticals ({r['method']})")
        print(f"  one speed: {r['fast_per_speed_s'] * 1e3:.2f} ms against the dense Hill solve's "
              f"{r['dense_per_speed_s'] * 1e3:.0f} ms ({r['dense_per_speed_s'] / r['fast_per_speed_s']:.0f}x), "
              f"largest difference {r['max_difference']:.1e}")
    rig = runs[1]
    if args.rig_speeds == 200:
        print(f"bladeless rig against ROSS 2.3.0 (quoted {ROSS_RIG_CPU_S} s CPU): {ROSS_RIG_CPU_S / rig['study_cpu_s']:.1f}x")


if __name__ == "__main__":
    main()
