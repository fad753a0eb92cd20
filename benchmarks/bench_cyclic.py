"""Cyclic split of tuned stages: modes at a speed and Campbell diagrams against Floquet, CPU seconds on one core.

    python benchmarks/bench_cyclic.py [--rpm 10500] [--speeds 30] [--count 20] [--repeat 1]
                                      [--floquet-campbell] [--skip-four-stage] [--json]

Systems, built here from the two-stage preset (its shaft, disks, blades and casings) with fluid-film-like
bearings (stiffness and damping tables over speed, kyy twice kxx, cross-coupled kxy > 0 > kyx):
- ``two-stage 24+30``: 24 and 30 identical blades (the preset's mistuned one made like the rest), 539 DOF,
  its disks concentric (method ``cyclic``: the hub problem constant in multi-blade coordinates);
- ``... eccentric``: the preset's disk eccentricities (50 and 30 µm), which the fixed frame does not make
  constant: method ``cyclic-floquet`` (the hub problem by Floquet in multi-blade coordinates);
- ``four-stage 200``: 40 + 46 + 54 + 60 blades on a 1.4 m shaft, 1,889 DOF, concentric (unless
  ``--skip-four-stage``).

For each: ``modes_at`` at ``--rpm`` (the ``--count`` lowest, what ``bladerub modes`` asks), by the automatic
method and by Floquet (``method="floquet"``, the whole model: the reference, measured in the same run),
their CPU times, ratio and largest relative frequency difference; a Campbell diagram over ``--speeds``
speeds from 0 to ``--rpm`` with the ``--count`` lowest modes and with every mode below 30 engine orders at the
top speed (the CLI's default), by the automatic method; with ``--floquet-campbell`` the count diagram of
the two-stage systems by Floquet too (about 3 s a speed; frequencies compared at the speeds above 0). Goals (issue 26): modes at a speed 2 s, a
30-speed Campbell 15 s on the 24 + 30 blade machine, the 200-blade one within 5× of those. Best of
``--repeat`` by CPU time; the CPU is named from /proc/cpuinfo.
"""

from __future__ import annotations

import argparse
import copy
import json
import os
import sys
import time

os.environ["OPENBLAS_NUM_THREADS"] = "1"
os.environ["OMP_NUM_THREADS"] = "1"

import numpy as np  # noqa: E402

from bladerub.model.assembly import build_model  # noqa: E402
from bladerub.model.serialise import system_to_dict  # noqa: E402
from bladerub.model.system import System, load_system  # noqa: E402
from bladerub.studies.campbell import campbell  # noqa: E402
from bladerub.studies.modes import modes_at  # noqa: E402
from machine import cpu_model  # noqa: E402

TABLE_RPM = [0.0, 3000.0, 6000.0, 9000.0, 12000.0]
FLUID_FILM = {"kxx": [3.0e7, 3.4e7, 4.0e7, 4.8e7, 5.6e7], "kyy": [6.0e7, 6.8e7, 8.0e7, 9.6e7, 1.12e8],
              "kxy": [0.0, 4.0e6, 9.0e6, 1.5e7, 2.2e7], "kyx": [0.0, -6.0e6, -1.3e7, -2.1e7, -3.0e7],
              "cxx": [2.0e4, 1.8e4, 1.6e4, 1.5e4, 1.4e4], "cyy": [3.0e4, 2.7e4, 2.4e4, 2.2e4, 2.0e4],
              "cxy": [0.0, 1.0e3, 2.0e3, 3.0e3, 4.0e3], "cyx": [0.0, 1.0e3, 2.0e3, 3.0e3, 4.0e3]}
ORDERS = 30


def with_fluid_film(data: dict) -> System:
    for bearing in data["bearings"]:
        bearing.update({"speeds_rpm": TABLE_RPM, **FLUID_FILM})
        for old in ("kx", "ky", "cx", "cy"):
            bearing.pop(old, None)
    return System.from_dict(data)


def two_stage(eccentric: bool) -> System:
    data = system_to_dict(load_system("two-stage"))
    data["name"] = "two-stage 24+30" + (" eccentric" if eccentric else "")
    for disk, count in zip(data["disks"], (24, 30)):
        disk["blades"]["count"] = count
        disk["blades"].pop("overrides", None)
        if not eccentric:
            disk["eccentricity"] = 0.0
    return with_fluid_film(data)


def four_stage() -> System:
    data = system_to_dict(load_system("two-stage"))
    data["name"] = "four-stage 200"
    data["shaft"].update(element_lengths=[0.1] * 14, outer_diameters=[0.07] * 14, inner_diameters=[0.0] * 14)
    data["bearings"][1]["node"] = 15
    first, second = data["disks"]
    disks = []
    for node, count, template in ((4, 40, first), (6, 46, first), (9, 54, second), (11, 60, second)):
        disk = copy.deepcopy(template)
        disk.update(node=node, eccentricity=0.0)
        disk["blades"]["count"] = count
        disk["blades"].pop("overrides", None)
        disks.append(disk)
    data["disks"] = disks
    return with_fluid_film(data)


def cpu_timed(repeat: int, call):
    best, out = np.inf, None
    for _ in range(repeat):
        start = time.process_time()
        out = call()
        best = min(best, time.process_time() - start)
    return best, out


def measure(system: System, args, floquet_campbell: bool) -> dict:
    model = build_model(system)
    speeds = np.linspace(0.0, args.rpm, args.speeds)
    max_hz = ORDERS * args.rpm / 60.0
    modes_at(model, args.rpm, count=args.count)   # warm imports and caches
    fast_s, fast = cpu_timed(args.repeat, lambda: modes_at(model, args.rpm, count=args.count))
    floquet_s, floquet = cpu_timed(1, lambda: modes_at(model, args.rpm, count=args.count, method="floquet"))
    count_s, diagram = cpu_timed(args.repeat, lambda: campbell(model, speeds, count=args.count))
    all_s, every = cpu_timed(args.repeat, lambda: campbell(model, speeds, max_hz=max_hz, count=None))
    out = {"system": system.name, "dof": model.n_dof, "blades": len(model.blade_models), "method": fast.method,
           "modes_cpu_s": fast_s, "floquet_modes_cpu_s": floquet_s, "modes_speedup": floquet_s / fast_s,
           "max_frequency_difference": float(np.max(np.abs(fast.frequency_hz / floquet.frequency_hz - 1))),
           "campbell_count_cpu_s": count_s, "campbell_all_cpu_s": all_s, "campbell_all_branches": every.sizes["mode"],
           "campbell_methods": sorted(set(diagram.method.values) | set(every.method.values))}
    if floquet_campbell:
        reference_s, reference = cpu_timed(1, lambda: campbell(model, speeds, count=args.count, method="floquet"))
        # at rest Floquet's diagram holds the frozen solve by ARPACK, which can miss copies of a many-fold blade
        # frequency (12 of the 24 + 30 blade machine's 21 below a hub mode the dense solve puts after 13)
        at_speed = speeds > 0
        out |= {"floquet_campbell_count_cpu_s": reference_s, "campbell_speedup": reference_s / count_s,
                "campbell_max_frequency_difference": float(np.nanmax(np.abs(
                    np.sort(diagram.frequency_hz.values[at_speed], axis=1)
                    / np.sort(reference.frequency_hz.values[at_speed], axis=1) - 1)))}
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--rpm", type=float, default=10500.0)
    p.add_argument("--speeds", type=int, default=30)
    p.add_argument("--count", type=int, default=20)
    p.add_argument("--repeat", type=int, default=1)
    p.add_argument("--floquet-campbell", action="store_true")
    p.add_argument("--skip-four-stage", action="store_true")
    p.add_argument("--json", action="store_true")
    args = p.parse_args(argv)
    systems = [(two_stage(False), args.floquet_campbell), (two_stage(True), args.floquet_campbell)]
    if not args.skip_four_stage:
        systems.append((four_stage(), False))
    result = {"cpu": cpu_model(), "load_average": os.getloadavg()[0], "rpm": args.rpm, "speeds": args.speeds,
              "count": args.count, "systems": [measure(s, args, f) for s, f in systems]}
    if args.json:
        print(json.dumps(result))
        return 0
    print(f"{result['cpu']}, one core (load average {result['load_average']:.2f}); modes at {args.rpm:g} rev/min, "
          f"the {args.count} lowest; Campbell diagrams of {args.speeds} speeds to {args.rpm:g} rev/min, CPU s")
    for e in result["systems"]:
        print(f"  {e['system']:<26} {e['dof']:5d} DOF  {e['method']:<14} modes {e['modes_cpu_s']:6.2f} s, Floquet "
              f"{e['floquet_modes_cpu_s']:6.2f} s ({e['modes_speedup']:5.1f}x; frequencies within "
              f"{e['max_frequency_difference']:.1e})")
        line = (f"  {'':<26} Campbell: {args.count} modes {e['campbell_count_cpu_s']:6.2f} s, every mode below "
                f"{ORDERS} orders ({e['campbell_all_branches']} branches) {e['campbell_all_cpu_s']:6.2f} s")
        if "floquet_campbell_count_cpu_s" in e:
            line += (f"; Floquet {e['floquet_campbell_count_cpu_s']:6.1f} s ({e['campbell_speedup']:5.1f}x, within "
                     f"{e['campbell_max_frequency_difference']:.1e})")
        print(line)
    return 0


if __name__ == "__main__":
    sys.exit(main())
