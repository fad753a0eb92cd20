"""The fault-feature table of a simulation result: the harmonics that stand out in each sensor's
signal, the natural frequency each lies near (in the frame that sensor sees), the rub's forces per
blade, the class of the rotor's motion and its orbit's forward and backward whirl.

It builds on ``signals`` (spectra, harmonics, prominence) and ``dynamics`` (Poincaré sections,
classification, full spectra), neither of which imports it.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from .dynamics import classify_result, full_harmonics
from .signals import FEATURE_SIGNALS, contact_share, harmonic_phasors, largest, outstanding_harmonics, signal


def fault_features(ds: xr.Dataset, n_max: int = 40) -> dict:
    """The fault-feature table of a result (see the README for its keys)."""
    dt = float(ds.time.values[1] - ds.time.values[0])
    f_r = float(ds.attrs["f_r_hz"])
    n_blades = int(ds.attrs["n_blades"])
    # each stage passes its own blades: its blade-passing order is its blade count
    if "blade_stage" in ds.coords and n_blades:
        stage_of_blade = ds.blade_stage.values
        passing = [int(np.count_nonzero(stage_of_blade == k)) for k in np.unique(stage_of_blade)]
    else:
        passing = [n_blades] if n_blades else []
    casing_stage = int(ds.attrs.get("casing_stage", 1))
    revolutions = int(ds.attrs["revolutions"])
    casing = ds.casing_frequency_hz.values.ravel() if "casing_frequency_hz" in ds else np.zeros(0)
    casing = casing[np.isfinite(casing)]   # a stage without a casing has none
    natural = np.concatenate([ds.natural_frequency_hz.values, casing])
    fixed, rotating = natural_frequencies_seen(ds)
    signals = {}
    names = list(FEATURE_SIGNALS) + [f"blade{b}_bending" for b in range(2, n_blades + 1)]
    for name in names:
        if (name.startswith("blade") and n_blades == 0) or FEATURE_SIGNALS.get(name, (name,))[0] not in ds:
            continue  # no blades, or no casing (a plain rotor)
        phasors = harmonic_phasors(signal(ds, name), dt, revolutions, n_max, t0=float(ds.time.values[0]))
        amps = np.abs(phasors)
        # a blade's gauge turns with the blades, the other sensors stand still
        candidates = rotating if name.startswith("blade") else fixed
        peaks = []
        for order, prominence in outstanding_harmonics(amps, tuple(passing)):
            f = order * f_r
            near = float(candidates[np.argmin(np.abs(candidates - f))]) if candidates.size else None
            peaks.append({"order": order, "frequency_hz": f, "amplitude": float(amps[order - 1]),
                          "phase_deg": float(np.degrees(np.angle(phasors[order - 1]))),
                          "prominence": prominence, "near_natural_hz": near,
                          "bpf_multiple": any(order % n == 0 for n in passing)})
        signals[name] = {"units": ds[FEATURE_SIGNALS.get(name, ("blade_bending", 0))[0]].attrs.get("units", ""),
                         "harmonics": [float(a) for a in amps],
                         "phases_deg": [float(p) for p in np.degrees(np.angle(phasors))], "peaks": peaks}
    blades = []
    # the peaks and the contact from the steps themselves (the band-limited force rings around each impulse);
    # the mean from the band-limited force, whose filter keeps it
    for b in (ds.blade.values if "normal_force" in ds else ()):
        blades.append({"blade": int(b), "peak_normal_force_n": float(largest(ds, "normal_force").sel(blade=b).max()),
                       "mean_normal_force_n": float(ds.normal_force.sel(blade=b).values.mean()),
                       "contact_fraction": float(contact_share(ds).sel(blade=b).mean()),
                       "peak_penetration_um": float(largest(ds, "penetration").sel(blade=b).max() * 1e6)})
    forward, backward = full_harmonics(ds.rotor_x.values, ds.rotor_y.values, dt, revolutions, n_max)
    response = classify_result(ds)
    node_orbits = {}
    for node in (ds.node.values if "node_x" in ds and "node_y" in ds else ()):
        f_node, b_node = full_harmonics(ds.node_x.sel(node=node).values, ds.node_y.sel(node=node).values, dt,
                                        revolutions, n_max)
        node_orbits[str(int(node))] = {"forward_harmonics": [float(a) for a in f_node],
                                       "backward_harmonics": [float(a) for a in b_node]}
    return {"case": ds.attrs.get("case"), "speed_rpm": float(ds.attrs["speed_rpm"]), "f_r_hz": f_r,
            "blade_passing_order": passing[casing_stage - 1] if passing else 0, "blade_passing_orders": passing,
            "natural_frequencies_hz": [float(f) for f in natural],
            "stationary_frequencies_hz": [float(f) for f in fixed], "rotating_frequencies_hz": [float(f) for f in rotating],
            "response": {k: (None if isinstance(v, float) and not np.isfinite(v) else v) for k, v in response.items()},
            "rotor_orbit": {"units": ds.rotor_x.attrs.get("units", ""), "forward_harmonics": [float(a) for a in forward],
                            "backward_harmonics": [float(a) for a in backward]},
            "node_orbits": node_orbits, "signals": signals, "blades": blades}


def natural_frequencies_seen(ds: xr.Dataset) -> tuple[np.ndarray, np.ndarray]:
    """The natural frequencies a fixed sensor (shaft, casing) and a blade's sensor can show, sorted.

    Fixed: each mode's frequencies in the fixed frame (f_b ∓ f_r for a one-nodal-diameter blade
    mode) and the casing's; rotating: each mode's frequency in the frame spinning with the blades.
    A result written before these were recorded has only natural_frequency_hz, used for both.
    """
    casing = ds.casing_frequency_hz.values.ravel() if "casing_frequency_hz" in ds else np.zeros(0)
    casing = casing[np.isfinite(casing)]   # a stage without a casing has none
    if "natural_stationary_hz" not in ds:
        both = np.sort(np.concatenate([ds.natural_frequency_hz.values, casing]))
        return both, both
    seen = ds.natural_stationary_hz.values.ravel()
    fixed = np.concatenate([seen[np.isfinite(seen)], casing])
    return np.sort(fixed), np.sort(ds.natural_rotating_hz.values)


def format_features(features: dict, max_peaks: int = 12) -> str:
    """The feature table as text."""
    passing = features.get("blade_passing_orders", [features["blade_passing_order"]])
    bpf = ("none (no blades)" if not passing else f"{passing[0]} f_r" if len(passing) == 1 else
           f"{', '.join(map(str, passing))} f_r (stages {', '.join(str(k) for k in range(1, len(passing) + 1))})")
    lines = [f"case {features['case']}: {features['speed_rpm']:g} rev/min, f_r = {features['f_r_hz']:.3f} Hz, "
             f"BPF = {bpf}"]
    for name, sig in features["signals"].items():
        lines.append(f"\n{name} ({sig['units']}): harmonics standing out from their neighbours")
        lines.append(f"  {'order':>5}  {'Hz':>8}  {'amplitude':>11}  {'phase (°)':>9}  {'prominence':>11}  "
                     f"{'near natural (Hz)':>17}  BPF")
        ranked = sorted(sig["peaks"], key=lambda p: -p["amplitude"])[:max_peaks]
        for p in sorted(ranked, key=lambda p: p["order"]):
            near = "" if p["near_natural_hz"] is None else f"{p['near_natural_hz']:.1f}"
            lines.append(f"  {p['order']:>5}  {p['frequency_hz']:8.2f}  {p['amplitude']:11.4g}  {p['phase_deg']:9.1f}  "
                         f"{p['prominence']:11.2f}  {near:>17}  {'yes' if p['bpf_multiple'] else ''}")
    r = features.get("response")
    if r:
        extra = f" (asynchronous line at {r['frequency_hz']:.2f} Hz)" if r.get("frequency_hz") else ""
        lines.append(f"\nrotor X, Y once per revolution: {r['kind']}{extra}")
    lines.append("\nblades: peak and mean normal force, contact fraction of the record")
    for b in features["blades"]:
        lines.append(f"  blade {b['blade']}: peak {b['peak_normal_force_n']:8.2f} N, mean {b['mean_normal_force_n']:7.3f} N, "
                     f"in contact {100 * b['contact_fraction']:5.2f} %, peak penetration {b['peak_penetration_um']:7.2f} µm")
    return "\n".join(lines)
