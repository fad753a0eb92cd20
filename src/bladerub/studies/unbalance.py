"""Unbalance response: amplitude and phase of 1× against speed, critical speeds by the half-power method.

For the linear system (no rubbing) the periodic steady state at each speed comes from the
frequency domain (:func:`bladerub.solvers.periodic.forced_response.periodic_response`, harmonic balance of the
time-periodic equations, exact for a linear system): x(t) = Σ_k 2 Re(Q_k e^{ikΩt}), whose 1×
part is A cos(Ωt − φ), A = 2|Q_1|, φ the phase lag behind the shaft's reference mark (θ = 0), as
a key-phasor measures it.

Each peak of an amplitude curve is a critical speed N_c, located to 0.01 % by a bounded search
between its neighbours, with its half-power points N_1 < N_c < N_2 where the amplitude is
A_peak/√2 (root-finding on the response); the amplification factor is AF = N_c / (N_2 − N_1)
(API 684's half-power method). Given the operating range [N_min, N_max], the separation margin
of a critical below it is (N_min − N_c)/N_min, above it (N_c − N_max)/N_max (in %, negative
inside the range); the margin required by API 617 (7th ed., 2.6.2.10) is none for AF < 2.5,
else min(16, 17 (1 − 1/(AF − 1.5))) % below and min(26, 10 + 17 (1 − 1/(AF − 1.5))) % above.
"""

from __future__ import annotations

import json

import numpy as np
import xarray as xr
from scipy.optimize import brentq, minimize_scalar
from scipy.signal import find_peaks

from ..contact.rubbing_rotor import RubbingRotor
from ..errors import ConfigError
from ..model.assembly import build_model, node_dofs
from ..model.case import Case
from ..model.kinematics import X, Y
from ..model.system import System, load_system
from ..solvers.periodic.forced_response import periodic_response

DIRECTIONS = ("X", "Y")
HALF_POWER = 1.0 / np.sqrt(2.0)


class LinearUnbalanceResponse:
    """The 1× phasors at chosen nodes of a system's linear steady state, at any speed (memoised)."""

    def __init__(self, system: System, nodes, n_harmonics: int = 3):
        for node in nodes:
            if not 1 <= node <= system.shaft.n_nodes:
                raise ConfigError("nodes", node, f"shaft node numbers from 1 to {system.shaft.n_nodes}")
        self.system, self.nodes, self.n_harmonics = system, tuple(nodes), n_harmonics
        self.model = build_model(system)
        self._cache: dict[float, np.ndarray] = {}

    def phasors(self, speed_rpm: float) -> np.ndarray:
        """Q (nodes × X/Y), complex, with x(t) = 2 Re(Q e^{iΩt})."""
        key = float(speed_rpm)
        if key not in self._cache:
            case = Case("unbalance", "", key, 0.0, (), output_node=self.nodes[0])
            # the bearings' coefficients at this speed
            rotor = RubbingRotor(self.system, case, model=self.model.with_bearings_at(key))
            q = periodic_response(rotor.mass_h, rotor.damping_h, rotor.stiffness_h, rotor.force_h, rotor.speed,
                                  self.n_harmonics)[1]
            rows = [rotor._position[node_dofs(n)][[X, Y]] for n in self.nodes]
            self._cache[key] = np.array([[q[d] if d >= 0 else 0.0 for d in row] for row in rows])
        return self._cache[key]

    def amplitude(self, speed_rpm: float, node_index: int, direction: int) -> float:
        return float(2 * abs(self.phasors(speed_rpm)[node_index, direction]))


def required_margin_pct(af: float, below: bool) -> float:
    """API 617's required separation margin (%) for a critical with amplification factor af."""
    if not np.isfinite(af) or af < 2.5:
        return 0.0
    margin = 17.0 * (1.0 - 1.0 / (af - 1.5))
    return min(16.0, margin) if below else min(26.0, 10.0 + margin)


def critical_speeds(response: LinearUnbalanceResponse, speeds: np.ndarray, amplitudes: np.ndarray, node_index: int,
                    direction: int, operating_rpm: tuple[float, float] | None = None) -> list[dict]:
    """The peaks of one amplitude curve, refined, with their half-power band and margins."""
    out = []
    peaks, _ = find_peaks(np.r_[0.0, amplitudes, 0.0])
    for i in peaks - 1:
        if i in (0, len(speeds) - 1):
            continue                              # a peak at the range's end is no located critical
        res = minimize_scalar(lambda s: -response.amplitude(s, node_index, direction),
                              bounds=(speeds[i - 1], speeds[i + 1]), method="bounded",
                              options={"xatol": 1e-4 * speeds[i]})
        n_c, peak = float(res.x), -float(res.fun)
        level = HALF_POWER * peak

        def excess(s):
            return response.amplitude(s, node_index, direction) - level

        below = np.flatnonzero(amplitudes[:i] < level)
        above = np.flatnonzero(amplitudes[i + 1:] < level)
        n1 = brentq(excess, speeds[below[-1]], n_c, xtol=1e-6 * n_c) if below.size else np.nan
        n2 = brentq(excess, n_c, speeds[i + 1 + above[0]], xtol=1e-6 * n_c) if above.size else np.nan
        af = n_c / (n2 - n1) if np.isfinite(n1) and np.isfinite(n2) else np.nan
        entry = {"node": response.nodes[node_index], "direction": DIRECTIONS[direction], "speed_rpm": n_c,
                 "peak_amplitude": peak, "half_power_low_rpm": float(n1), "half_power_high_rpm": float(n2),
                 "amplification_factor": float(af), "separation_margin_pct": np.nan,
                 "required_margin_pct": np.nan}
        if operating_rpm is not None:
            low, high = operating_rpm
            if n_c < low:
                entry["separation_margin_pct"] = 100 * (low - n_c) / low
                entry["required_margin_pct"] = required_margin_pct(af, below=True)
            elif n_c > high:
                entry["separation_margin_pct"] = 100 * (n_c - high) / high
                entry["required_margin_pct"] = required_margin_pct(af, below=False)
            else:
                entry["separation_margin_pct"] = -100 * min(n_c - low, high - n_c) / high
                entry["required_margin_pct"] = required_margin_pct(af, below=True)
        out.append(entry)
    return out


def unbalance_response(system: str | System, speeds_rpm, nodes=(9,), operating_rpm: tuple[float, float] | None = None,
                       n_harmonics: int = 3) -> xr.Dataset:
    """Bode data of the linear system at ``nodes``: amplitude and phase lag of 1× against speed, and the criticals."""
    speeds = np.asarray(speeds_rpm, float)
    if speeds.size < 3 or np.any(speeds <= 0) or np.any(np.diff(speeds) <= 0):
        raise ConfigError("speeds_rpm", speeds.tolist(), "at least three increasing speeds above 0 rev/min")
    if operating_rpm is not None and not 0 < operating_rpm[0] <= operating_rpm[1]:
        raise ConfigError("operating_rpm", list(operating_rpm), "MIN:MAX with 0 < MIN <= MAX rev/min")
    loaded = load_system(system) if isinstance(system, str) else system
    response = LinearUnbalanceResponse(loaded, tuple(int(n) for n in nodes), n_harmonics)
    q = np.array([response.phasors(s) for s in speeds])           # speed, node, direction
    amplitude = 2 * np.abs(q)
    lag = np.degrees(np.unwrap(-np.angle(q), axis=0))
    lag -= 360.0 * np.floor(lag[:1] / 360.0)                       # the first speed's lag in [0, 360)
    criticals = []
    for n in range(len(response.nodes)):
        for d in range(len(DIRECTIONS)):
            criticals += critical_speeds(response, speeds, amplitude[:, n, d], n, d, operating_rpm)
    keys = ("speed_rpm", "peak_amplitude", "half_power_low_rpm", "half_power_high_rpm", "amplification_factor",
            "separation_margin_pct", "required_margin_pct")
    units = {"speed_rpm": "rev/min", "peak_amplitude": "m", "half_power_low_rpm": "rev/min",
             "half_power_high_rpm": "rev/min", "amplification_factor": "1", "separation_margin_pct": "%",
             "required_margin_pct": "%"}
    critical_vars = {f"critical_{k}": ("critical", np.array([c[k] for c in criticals], float), {"units": units[k]})
                     for k in keys}
    return xr.Dataset(
        {"amplitude": (("speed_rpm", "node", "direction"), amplitude,
                       {"units": "m", "long_name": "1× amplitude of the linear steady state"}),
         "phase_lag_deg": (("speed_rpm", "node", "direction"), lag,
                           {"units": "deg", "long_name": "1× phase lag behind the reference mark θ = 0"}),
         **critical_vars,
         "critical_node": ("critical", np.array([c["node"] for c in criticals], int)),
         "critical_direction": ("critical", np.array([c["direction"] for c in criticals], str))},
        coords={"speed_rpm": ("speed_rpm", speeds, {"units": "rev/min"}), "node": list(response.nodes),
                "direction": list(DIRECTIONS), "critical": np.arange(len(criticals))},
        attrs={"system": loaded.name, "method": "harmonic balance of the linear time-periodic system",
               "operating_rpm": json.dumps(None if operating_rpm is None else list(operating_rpm))},
    )
