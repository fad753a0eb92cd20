"""Start-up time of the command line: how long each command takes before it does any work.

    python benchmarks/bench_startup.py [--repeat 5] [--json]
    python benchmarks/bench_startup.py --cold [--json]

For each command, the wall and CPU time of ``python -c "import bladerub.cli; ..."`` up to the point
where the command has imported what it needs, measured in a fresh process (the median of --repeat
runs), beside a bare ``python -c pass`` measured in the same run: the ratio is what carries
across machines, and CPU seconds are the steadier figure on a busy one. Also which of the heavy
packages (numba, Dask, matplotlib, SciPy, xarray) each loads. ``check`` and ``show`` should stay
near the bare interpreter plus NumPy.

``--cold``: a fresh install's first runs, whole commands in fresh processes with numba's cache in an
empty folder (NUMBA_CACHE_DIR): ``simulate case4 --duration 0.2`` cold (it compiles the step loop), then
warm (it loads it); ``compile`` cold then ``simulate`` after it (``make demo``'s order); ``modes test-rig``
cold and warm. For each, its CPU seconds, those spent compiling, and the kernels compiled with their CPU
seconds (``bladerub.jit.COMPILED``: a kernel's time includes the kernels it compiled). About five minutes
of CPU.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from machine import cpu_model

# what each command imports before it computes (the lazy imports inside the cli's commands)
COMMANDS = {
    "bare python": "pass",
    "import numpy": "import numpy",
    "check": "from bladerub.cli import main; main(['check', 'test-rig'])",
    "show": "import contextlib, io\nfrom bladerub.cli import main\n"
            "with contextlib.redirect_stdout(io.StringIO()): main(['show', 'test-rig'])",
    "modes (imports)": "import bladerub.cli, bladerub.studies.modes",
    "simulate (imports)": "import bladerub.cli, bladerub.studies.simulate, bladerub.post.plotting",
    "sweep (imports)": "import bladerub.cli, bladerub.studies.sweep, bladerub.post.study_plots, dask.distributed",
}


# a whole command, then what it compiled (bladerub.jit.COMPILED) as JSON into the file named by argv[1]
COLD_CHILD = """import json, sys
from bladerub.cli import main
code = main(sys.argv[2:])
jit = sys.modules.get("bladerub.jit")
json.dump({"exit": code, "compiled": jit.COMPILED if jit else []}, open(sys.argv[1], "w"))
"""


def timed(code: str, repeat: int) -> tuple[float, float]:
    """Median wall and CPU (user + system) seconds of a fresh process running ``code``."""
    walls, cpus = [], []
    for _ in range(repeat):
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        start = time.perf_counter()
        subprocess.run([sys.executable, "-c", code], check=True, capture_output=True)
        walls.append(time.perf_counter() - start)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpus.append(after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime)
    return statistics.median(walls), statistics.median(cpus)


def imported(code: str, prefixes=("numba", "dask", "matplotlib", "scipy", "xarray")) -> list[str]:
    """Which of the heavy packages a command loads."""
    probe = f"{code}\nimport sys\nprint('loaded:', *(p for p in {prefixes!r} if p in sys.modules))"
    out = subprocess.run([sys.executable, "-c", probe], check=True, capture_output=True, text=True).stdout
    return out.splitlines()[-1].split()[1:]


def cold_command(argv: list[str], cache: Path) -> dict:
    """CPU seconds of a whole command in a fresh process on numba cache folder ``cache``, and what it compiled."""
    report = cache.parent / "compiled.json"
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache), OPENBLAS_NUM_THREADS="1")
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    subprocess.run([sys.executable, "-c", COLD_CHILD, str(report), *argv], check=True, capture_output=True, env=env)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    compiled = json.loads(report.read_text())["compiled"]
    return {"cpu_s": after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime, "wall_s": wall,
            "compile_cpu_s": sum(seconds for _, seconds, depth in compiled if depth == 0),
            "kernels": [{"name": name, "cpu_s": seconds, "depth": depth} for name, seconds, depth in compiled]}


def cold_start() -> dict:
    """The first runs of a fresh install (see the module's docstring), each sequence on its own empty cache."""
    sequences = {
        "simulate": [("simulate cold", ["simulate", "case4", "--duration", "0.2", "--quiet"]),
                     ("simulate warm", ["simulate", "case4", "--duration", "0.2", "--quiet"])],
        "compile first": [("compile cold", ["compile"]),
                          ("simulate after compile", ["simulate", "case4", "--duration", "0.2", "--quiet"])],
        "modes": [("modes cold", ["modes", "test-rig"]), ("modes warm", ["modes", "test-rig"])],
    }
    measured = {}
    for steps in sequences.values():
        with tempfile.TemporaryDirectory(prefix="bladerub-cold-") as folder:
            for name, argv in steps:
                if argv[0] == "simulate":
                    argv = [*argv, "--out", str(Path(folder) / "run"), "--overwrite"]
                measured[name] = cold_command(argv, Path(folder) / "numba")
    return measured


def print_cold(measured: dict) -> None:
    for name, m in measured.items():
        print(f"{name:24s} {m['cpu_s']:7.1f} s CPU ({m['wall_s']:5.1f} s wall), {m['compile_cpu_s']:6.1f} s of it "
              f"compiling {len(m['kernels'])} kernels")
    kernels = [k for m in measured.values() for k in m["kernels"]]
    if kernels:
        print("\nkernels compiled (CPU s, a kernel's own and those it compiled; indented: compiled by the one below)")
        for name, m in measured.items():
            for k in m["kernels"]:
                if k["cpu_s"] >= 0.1:
                    print(f"  {name:24s} {k['cpu_s']:6.1f}  {'  ' * k['depth']}{k['name']}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--cold", action="store_true", help="a fresh install's first runs, numba's cache empty")
    args = parser.parse_args()
    if args.cold:
        measured = cold_start()
        if args.json:
            print(json.dumps({"cold_start": measured, "cpu": cpu_model(), "load_average": os.getloadavg()[0]}))
        else:
            print(f"{cpu_model()}, load average {os.getloadavg()[0]:.2f}")
            print_cold(measured)
        return
    measured = {name: timed(code, args.repeat) for name, code in COMMANDS.items()}
    seconds = {name: wall for name, (wall, _) in measured.items()}
    cpu = {name: c for name, (_, c) in measured.items()}
    loads = {name: imported(code) for name, code in COMMANDS.items()}
    bare = seconds["bare python"]
    if args.json:
        print(json.dumps({"seconds": seconds, "cpu_s": cpu, "ratio_to_bare_python": {k: v / bare for k, v in seconds.items()},
                          "imports": loads, "load_average": os.getloadavg()[0]}))
        return
    print(f"load average {os.getloadavg()[0]:.2f} (wall figures grow with it; CPU ones much less)")
    for name, s in seconds.items():
        print(f"{name:22s} {s * 1e3:7.0f} ms wall {cpu[name] * 1e3:7.0f} ms CPU  {s / bare:5.1f} × bare python"
              f"   {' '.join(loads[name])}")


if __name__ == "__main__":
    main()
