"""The undamped critical speed map: the critical speeds against the bearings' stiffness.

Every bearing's direct stiffness is set to kxx = kyy = k (cross terms and every damping off, the Rayleigh
damping too), for k over a log range, and at each k the critical speeds are found: the speeds Ω where a
forward-whirl natural frequency seen from the fixed frame equals Ω (synchronous forward whirl). The
gyroscopic terms are kept: each mode's forward frequency is solved at the speed itself (studies.modes.modes_at,
the exact method the equations allow), the crossing f_i(Ω) = Ω found by the secant method from the frequency at
rest. The bearings' own stiffness against speed (kxx and kyy of their speed tables, a constant where they have
none) is drawn over the map; where a bearing's curve meets a mode's line is a critical speed of the rotor on
that bearing (the crossings).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import xarray as xr

from ..errors import ConfigError
from ..model.parts import Bearing, Damping
from ..model.system import System, load_system
from .modes import modes_at

TOLERANCE = 1e-7          # relative change of a critical speed between secant steps where it is taken as found
MAX_STEPS = 30
MAX_COUNT = 50            # critical speeds a map follows: each costs a secant iteration at every stiffness
START_RPM = 1.0           # the forward and backward branches are told apart just above rest


def undamped_on_springs(system: System, k: float) -> System:
    """The system with every bearing's kxx = kyy = k (N/m), its cross terms and damping zero (kz kept, at rest's
    value), and no Rayleigh damping: the rotor of the undamped critical speed map at one stiffness."""
    bearings = tuple(Bearing(node=b.node, kxx=k, kyy=k, kz=b.coefficients_at(0.0)["kz"]) for b in system.bearings)
    return replace(system, bearings=bearings, damping=Damping(0.0, 0.0))


def forward_frequencies_hz(system: System, speed_rpm: float, count: int, method: str) -> np.ndarray:
    """The ``count`` lowest forward-whirl frequencies (Hz, fixed frame) of lateral modes at this speed, ascending:
    4 count + 8 modes solved first, more where blade modes crowd the lateral ones out of them (then all)."""
    for solved in (4 * count + 8, 16 * count + 32, None):
        modes = modes_at(system, speed_rpm, count=solved, method=method)
        forward = (modes.whirl == "forward") & np.array(["lateral" in str(f) for f in modes.family])
        found = np.sort(modes.frequency_hz[forward])[:count]
        if len(found) == count or solved is None or len(modes) < solved:
            break
    return np.concatenate([found, np.full(count - len(found), np.nan)])


def critical_speeds_rpm(system: System, count: int, method: str = "auto") -> np.ndarray:
    """The ``count`` lowest undamped critical speeds (rev/min) of this system as it stands: for the i-th forward
    mode, the root of g(Ω) = 60 f_i(Ω) - Ω (rev/min) by the secant method from Ω0 = 60 f_i(at rest). NaN where
    the mode has no crossing (its forward frequency rising at least as fast as the speed)."""
    start = 60.0 * forward_frequencies_hz(system, START_RPM, count, method)
    out = np.full(count, np.nan)
    for i, guess in enumerate(start):
        if not np.isfinite(guess):
            continue
        a, ga = guess, 60.0 * forward_frequencies_hz(system, guess, count, method)[i] - guess
        b = a + ga
        for _ in range(MAX_STEPS):
            gb = 60.0 * forward_frequencies_hz(system, b, count, method)[i] - b
            if not np.isfinite(gb) or gb == ga:
                break
            a, b, ga = b, b - gb * (b - a) / (gb - ga), gb
            if b <= 0:
                break
            if abs(b - a) <= TOLERANCE * b:
                out[i] = b
                break
    return out


def stiffness_range(k_min: float, k_max: float, points: int) -> np.ndarray:
    """``points`` stiffnesses (N/m) evenly spaced in log from k_min to k_max, checked."""
    if not (np.isfinite(k_min) and k_min > 0):
        raise ConfigError("--k-min", k_min, "a positive stiffness (N/m)")
    if not (np.isfinite(k_max) and k_max > k_min):
        raise ConfigError("--k-max", k_max, f"a stiffness (N/m) above --k-min ({k_min:g})")
    if not 2 <= points <= 400:
        raise ConfigError("--points", points, "from 2 to 400 stiffnesses")
    return np.geomspace(k_min, k_max, points)


def bearing_curves(system: System, top_rpm: float, samples: int = 201) -> xr.Dataset:
    """Each bearing's kxx and kyy (N/m) at ``samples`` speeds from rest to ``top_rpm`` (its table interpolated,
    held beyond its ends; a constant where it has none)."""
    speeds = np.linspace(0.0, top_rpm, samples)
    k = np.array([[[b.coefficients_at(s)[key] for s in speeds] for key in ("kxx", "kyy")] for b in system.bearings])
    return xr.Dataset(
        {"bearing_stiffness": (("bearing", "direction", "bearing_speed"), k, {"units": "N/m"}),
         "bearing_node": ("bearing", np.array([b.node for b in system.bearings]))},
        coords={"bearing": np.arange(1, len(system.bearings) + 1), "direction": ["kxx", "kyy"],
                "bearing_speed": ("bearing_speed", speeds, {"units": "rev/min"})})


def line_at(log_k: np.ndarray, line: np.ndarray, log_at: np.ndarray) -> np.ndarray:
    """A mode's critical speed line (``line`` at ``log_k``) at ``log_at``, linear in log k between the two samples
    around each point; NaN outside the range or where either sample is NaN (no crossing found there)."""
    j = np.clip(np.searchsorted(log_k, log_at), 1, len(log_k) - 1)
    t = (log_at - log_k[j - 1]) / (log_k[j] - log_k[j - 1])
    value = line[j - 1] + t * (line[j] - line[j - 1])
    return np.where((log_at >= log_k[0]) & (log_at <= log_k[-1]), value, np.nan)


def map_crossings(ds: xr.Dataset) -> list[dict]:
    """Where each bearing's curve (kxx, and kyy where it differs) meets each mode's critical speed line, the line
    read linearly in log k: h(N) = crit_i(k_b(N)) - N changes sign between two of the curve's speeds (linear in
    between)."""
    log_k = np.log(ds.stiffness.values)
    speeds = ds.bearing_speed.values
    out = []
    for b in ds.bearing.values:
        curves = ds.bearing_stiffness.sel(bearing=b)
        for direction in ds.direction.values:
            curve = curves.sel(direction=direction).values
            if direction != "kxx" and np.array_equal(curve, curves.sel(direction="kxx").values):
                continue     # an isotropic bearing: its kyy crossings are its kxx ones
            for m in ds.mode.values:
                h = line_at(log_k, ds.critical_speed_rpm.sel(mode=m).values, np.log(np.clip(curve, 1e-300, None))) - speeds
                for j in np.flatnonzero((h[:-1] * h[1:] <= 0) & (h[1:] != 0)):   # a root on a sample counted once
                    t = h[j] / (h[j] - h[j + 1])
                    out.append({"bearing": int(b), "direction": str(direction), "mode": int(m),
                                "speed_rpm": float(speeds[j] + t * (speeds[j + 1] - speeds[j])),
                                "stiffness": float(curve[j] + t * (curve[j + 1] - curve[j]))})
    return sorted(out, key=lambda c: (c["speed_rpm"], c["bearing"], c["direction"]))


def critical_map(system: System | str, stiffness: np.ndarray, count: int = 4, method: str = "auto",
                 progress: bool = False) -> xr.Dataset:
    """The undamped critical speed map: ``critical_speed_rpm`` (stiffness, mode) for every bearing's kxx = kyy
    = stiffness (N/m), the ``count`` lowest forward modes; the bearings' own curves (bearing_curves, up to 1.2
    times the highest critical speed or the bearings' tables' top speed); the crossings (map_crossings) as the
    variables crossing_bearing, crossing_direction, crossing_mode, crossing_speed_rpm, crossing_stiffness."""
    system = load_system(system)
    if not 1 <= count <= MAX_COUNT:
        raise ConfigError("--count", count, f"from 1 to {MAX_COUNT} critical speeds")
    stiffness = np.asarray(stiffness, dtype=float)
    rows = range(len(stiffness))
    if progress:
        from tqdm import tqdm

        rows = tqdm(rows, desc=f"{system.name}: critical speed map", unit="stiffness")
    speeds = np.array([critical_speeds_rpm(undamped_on_springs(system, stiffness[i]), count, method) for i in rows])
    table_top = max((max(b.speeds_rpm) for b in system.bearings if b.speeds_rpm), default=0.0)
    top = max(1.2 * float(np.nanmax(speeds, initial=0.0)), table_top, 1.0)
    ds = xr.Dataset(
        {"critical_speed_rpm": (("stiffness", "mode"), speeds,
                                {"units": "rev/min", "long_name": "undamped critical speed (synchronous forward whirl)"})},
        coords={"stiffness": ("stiffness", stiffness, {"units": "N/m", "long_name": "bearing stiffness kxx = kyy"}),
                "mode": np.arange(1, count + 1)},
        attrs={"system": system.name, "method": method,
               "what": "every bearing's kxx = kyy = stiffness, cross terms and damping off; gyroscopic terms kept"})
    ds = ds.merge(bearing_curves(system, top))
    crossings = map_crossings(ds)
    units = {"speed_rpm": {"units": "rev/min"}, "stiffness": {"units": "N/m"}}
    return ds.assign({f"crossing_{key}": ("crossing", np.array([c[key] for c in crossings], dtype=dtype),
                                          units.get(key, {}))
                      for key, dtype in (("bearing", int), ("direction", str), ("mode", int), ("speed_rpm", float),
                                         ("stiffness", float))})
