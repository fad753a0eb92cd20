"""The fault-feature table of a simulation result: the harmonics that stand out in each sensor's
signal, the natural frequency each lies near (in the frame that sensor sees), the rub's forces per
blade, the class of the rotor's motion and its orbit's forward and backward whirl.

It builds on ``signals`` (spectra, harmonics, prominence) and ``dynamics`` (Poincaré sections,
classification, full spectra), neither of which imports it.
"""

from __future__ import annotations

import json

import numpy as np
import xarray as xr

from .dynamics import classify_result, full_harmonics
from .signals import FEATURE_SIGNALS, harmonic_phasors, outstanding_harmonics, signal


def rubbing_blade_numbers(ds: xr.Dataset) -> list[int]:
    """The blades of a result that may rub (numbers from 1, stage by stage)."""
    if "blade_may_rub" in ds.coords:
        return [int(b) for b in ds.blade.values[ds.blade_may_rub.values.astype(bool)]]
    return [int(b) for b in json.loads(ds.attrs.get("rubbing_blades", "[]"))]


def shown_blade(ds: xr.Dataset) -> int:
    """The blade whose signals a result's summary shows: the first that may rub, else blade 1."""
    rubbing = rubbing_blade_numbers(ds)
    return rubbing[0] if rubbing else 1


def signal_blades(ds: xr.Dataset) -> list[int]:
    """The blades whose bending the feature table analyses: one per stage, its first that may rub, else its first."""
    if not ds.sizes.get("blade", 0):
        return []
    if "blade_stage" not in ds.coords:
        return [shown_blade(ds)]
    rubbing = set(rubbing_blade_numbers(ds))
    out = []
    for k in np.unique(ds.blade_stage.values):
        blades = [int(b) for b in ds.blade.values[ds.blade_stage.values == k]]
        out.append(next((b for b in blades if b in rubbing), blades[0]))
    return out


def _blade_place(ds: xr.Dataset, blade: int) -> dict:
    """A blade's stage and number within it, and whether it may rub."""
    if "blade_stage" not in ds.coords:
        return {"stage": 1, "stage_blade": blade, "may_rub": blade in rubbing_blade_numbers(ds)}
    at = ds.sel(blade=blade)
    return {"stage": int(at.blade_stage), "stage_blade": int(at.stage_blade) if "stage_blade" in at.coords else blade,
            "may_rub": blade in rubbing_blade_numbers(ds)}


def _stages(ds: xr.Dataset, passing: list[int]) -> list[dict]:
    """Per stage: its blades, those that may rub, its δ0 and casing offset, the peak force on its blades."""
    if "stage" not in ds.coords or "blade_stage" not in ds.coords:
        return []
    rubbing = set(rubbing_blade_numbers(ds))
    out = []
    for i, k in enumerate(int(k) for k in ds.stage.values):
        blades = [int(b) for b in ds.blade.values[ds.blade_stage.values == k]]
        entry = {"stage": k, "blades": blades, "rubbing_blades": [b for b in blades if b in rubbing],
                 "blade_passing_order": passing[i] if i < len(passing) else 0,
                 "delta0_um": None, "casing_offset_um": None, "peak_normal_force_n": None}
        if "stage_delta0_um" in ds:
            delta0 = float(ds.stage_delta0_um.sel(stage=k))
            entry["delta0_um"] = delta0 if np.isfinite(delta0) else None
            entry["casing_offset_um"] = float(ds.casing_offset.sel(stage=k)) * 1e6
        if "normal_force" in ds and blades:
            entry["peak_normal_force_n"] = float(ds.normal_force.sel(blade=blades).values.max())
        out.append(entry)
    return out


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
    # the shaft's and the casing's sensors, and one blade's gauge per stage (its first blade that may rub, else its first)
    names = [name for name in FEATURE_SIGNALS if not name.startswith("blade")] + \
        [f"blade{b}_bending" for b in signal_blades(ds)]
    for name in names:
        if FEATURE_SIGNALS.get(name, ("blade_bending",))[0] not in ds:
            continue  # no casing (a plain rotor)
        phasors = harmonic_phasors(signal(ds, name), dt, revolutions, n_max, t0=float(ds.time.values[0]))
        amps = np.abs(phasors)
        # a blade's gauge turns with the blades, the other sensors stand still
        candidates = rotating if name.startswith("blade") else fixed
        peaks = []
        for order, prominence in outstanding_harmonics(amps, tuple(passing)):
            f = order * f_r
            # the nearest natural frequency, from a list that reaches above f (else the nearest may be one not listed)
            near = float(candidates[np.argmin(np.abs(candidates - f))]) if candidates.size and \
                candidates.max() >= f else None
            peaks.append({"order": order, "frequency_hz": f, "amplitude": float(amps[order - 1]),
                          "phase_deg": float(np.degrees(np.angle(phasors[order - 1]))),
                          "prominence": prominence, "near_natural_hz": near,
                          "bpf_multiple": any(order % n == 0 for n in passing)})
        signals[name] = {"units": ds[FEATURE_SIGNALS.get(name, ("blade_bending", 0))[0]].attrs.get("units", ""),
                         "harmonics": [float(a) for a in amps],
                         "phases_deg": [float(p) for p in np.degrees(np.angle(phasors))], "peaks": peaks}
        if name.startswith("blade"):
            signals[name] = {"blade": int(name[5:-8]), **_blade_place(ds, int(name[5:-8])), **signals[name]}
        elif name.startswith("casing"):
            signals[name] = {"stage": casing_stage, **signals[name]}
    blades = []
    for b in (ds.blade.values if "normal_force" in ds else ()):
        fn = ds.normal_force.sel(blade=b).values
        blades.append({"blade": int(b), **_blade_place(ds, int(b)),
                       "peak_normal_force_n": float(fn.max()), "mean_normal_force_n": float(fn.mean()),
                       "contact_fraction": float(np.mean(fn > 0.0)),
                       "peak_penetration_um": float(ds.penetration.sel(blade=b).values.max() * 1e6)})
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
            "casing_stage": casing_stage, "blade_signal": f"blade{shown_blade(ds)}_bending" if n_blades else None,
            "stages": _stages(ds, passing),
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
    stages = features.get("stages", [])
    if len(stages) > 1:
        lines.append("\nstages:")
        for s in stages:
            if not s["rubbing_blades"]:
                rub = "none may rub (casing concentric)" if s["casing_offset_um"] == 0.0 else "none may rub"
            else:
                rub = (f"{len(s['rubbing_blades'])} may rub" + (f", δ0 = {s['delta0_um']:g} µm, casing offset "
                                                                f"{s['casing_offset_um']:.1f} µm" if s["delta0_um"]
                                                                is not None else "")
                       + (f", peak F_n {s['peak_normal_force_n']:.2f} N" if s["peak_normal_force_n"] is not None else ""))
            lines.append(f"  stage {s['stage']}: {len(s['blades'])} blades, {rub}")
    for name, sig in features["signals"].items():
        where = ""
        if "stage_blade" in sig and len(stages) > 1:
            where = f", stage {sig['stage']}'s blade {sig['stage_blade']}"
        elif "stage" in sig and len(stages) > 1:
            where = f", stage {sig['stage']}"
        rub = "" if "may_rub" not in sig or sig["may_rub"] else ", may not rub"
        lines.append(f"\n{name} ({sig['units']}{where}{rub}): harmonics standing out from their neighbours")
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
        where = f" (stage {b['stage']}'s {b['stage_blade']})" if "stage" in b and len(stages) > 1 else ""
        depth = (f"peak penetration {b['peak_penetration_um']:7.2f} µm" if b.get("may_rub", True) else
                 f"may not rub, {-b['peak_penetration_um']:.2f} µm clear at the closest"
                 if b["peak_penetration_um"] < 0 else f"may not rub, {b['peak_penetration_um']:.2f} µm past the casing")
        lines.append(f"  blade {b['blade']}{where}: peak {b['peak_normal_force_n']:8.2f} N, "
                     f"mean {b['mean_normal_force_n']:7.3f} N, in contact {100 * b['contact_fraction']:5.2f} %, {depth}")
    return "\n".join(lines)
