"""Where numba keeps the compiled kernels: one folder per version of their sources.

numba's cache notices a change to the file that defines a function, but not to the functions it
calls from other files: a step loop compiled against an older solver would be loaded as if it
were current, and run the old code. So the kernels' cache folder is named after a hash of all
the kernel modules' sources. The kernel modules import ``njit`` from here, which sets the folder
before the first of them is compiled. A NUMBA_CACHE_DIR set by the user wins.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from pathlib import Path

import numba
from numba.core.cpu import CPUTargetOptions

# The step loop's kernels allocate nothing (numba refuses to compile an allocation without its runtime)
# and their callers hold every array for the call, so the atomic incref and decref numba emits for each
# array taken out of a tuple or sliced only cost time: 1.2 of a 6.5 µs step (docs/performance.md).
# ``_nrt`` is numba's own, unadvertised switch for them; a numba without it compiles them counted.
NO_REFCOUNT = {"_nrt": False} if hasattr(CPUTargetOptions, "_nrt") else {}


def njit(*args, **options):
    """numba's ``njit`` with the arithmetic flags always given (``fastmath`` off and Python's error model
    unless a kernel asks otherwise).

    numba compiles a kernel that leaves a flag unset with its first caller's: a kernel that a fastmath
    step loop compiled first gets fastmath, and the cache then hands that to every later caller, the
    reference integrator's included. The rub law's bits (and so a chaotic rubbing run's history) would
    depend on which ran first on the machine. Kernels inlined into their caller (``inline="always"``)
    take the caller's flags either way.
    """
    options.setdefault("fastmath", False)
    options.setdefault("error_model", "python")
    return numba.njit(*args, **options)


KERNEL_MODULES = ("jit.py", "contact/law.py", "solvers/dense_kernels.py", "solvers/timestep/hub_solve.py",
                  "solvers/timestep/contact_solve.py", "solvers/timestep/contact_newton.py", "solvers/timestep/harmonic_residual.py",
                  "solvers/timestep/leaf_residual.py", "solvers/timestep/core_residual.py", "solvers/timestep/fast_newmark.py",
                  "solvers/timestep/decimation.py",
                  "solvers/modal/ldl_kernels.py", "solvers/modal/follow_kernels.py")


def kernel_cache_dir() -> Path:
    here = Path(__file__).parent
    digest = hashlib.sha256(b"".join((here / name).read_bytes() for name in KERNEL_MODULES)).hexdigest()[:16]
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    for folder in (base / "bladerub" / "numba" / digest, Path(tempfile.gettempdir()) / f"bladerub-numba-{digest}"):
        try:
            folder.mkdir(parents=True, exist_ok=True)
            return folder
        except OSError:
            continue
    return Path(tempfile.mkdtemp(prefix="bladerub-numba-"))


if not os.environ.get("NUMBA_CACHE_DIR"):
    numba.config.CACHE_DIR = str(kernel_cache_dir())
