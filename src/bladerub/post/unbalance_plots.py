"""Unbalance-response figures: Bode (amplitude and phase lag of 1× against speed) and polar plots.

They draw a Dataset of bladerub.studies.unbalance (the linear steady state) and, where given,
a run-up's order track of 1× (the nonlinear response, bladerub.studies.runup) on the same axes.
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import xarray as xr  # noqa: E402


def _curves(ds: xr.Dataset):
    for node in ds.node.values:
        for direction in ds.direction.values:
            yield int(node), str(direction), ds.sel(node=node, direction=direction)


def plot_bode(ds: xr.Dataset, runup: xr.Dataset | None = None, runup_signal: str = "rotor_x"):
    """Amplitude (µm, log scale) and phase lag (deg) of 1× against speed, per node and direction.

    Each critical speed is marked (dotted, gid "critical_<i>") with its half-power band shaded and
    its amplification factor written. A run-up result adds its 1× order track of ``runup_signal``
    (gid "runup"), dashed black.
    """
    for name in ("amplitude", "phase_lag_deg"):
        if name not in ds:
            raise ValueError(f"plot_bode needs the variable {name} (an unbalance-response Dataset)")
    fig, (ax_a, ax_p) = plt.subplots(2, 1, figsize=(10, 7.5), sharex=True, constrained_layout=True,
                                     gridspec_kw={"height_ratios": [3, 2]})
    speeds = ds.speed_rpm.values
    for node, direction, sub in _curves(ds):
        label = f"node {node} {direction} (linear, frequency domain)"
        (line,) = ax_a.plot(speeds, sub.amplitude.values * 1e6, lw=1.3, label=label, gid=f"bode_{node}{direction}")
        ax_p.plot(speeds, sub.phase_lag_deg.values, lw=1.3, color=line.get_color())
    for i in ds.critical.values:
        c = ds.sel(critical=i)
        n_c = float(c.critical_speed_rpm)
        ax_a.axvline(n_c, color="0.4", ls=":", lw=0.9, gid=f"critical_{i}")
        low, high = float(c.critical_half_power_low_rpm), float(c.critical_half_power_high_rpm)
        if np.isfinite(low) and np.isfinite(high):
            ax_a.axvspan(low, high, color="0.85", alpha=0.5, lw=0)
        af, peak = float(c.critical_amplification_factor), float(c.critical_peak_amplitude)
        text = f"{n_c:.0f} rev/min" + (f"\nAF {af:.1f}" if np.isfinite(af) else "\nundamped" if af > 0 else "")
        if not np.isfinite(peak):   # an undamped peak, unbounded: written at the curve's largest sample
            peak = float(ds.amplitude.sel(node=int(c.critical_node), direction=str(c.critical_direction.values)).max())
        ax_a.annotate(text, (n_c, peak * 1e6), xytext=(4, 0), textcoords="offset points", fontsize=8, va="center")
    if runup is not None:
        if "order_phase_lag_deg" not in runup:
            raise ValueError("the run-up Dataset needs order_phase_lag_deg (a run-up written by this version)")
        track = runup.sel(signal=runup_signal, order=1)
        label = f"node {runup.attrs.get('output_node')} {runup_signal} 1× (run-up, nonlinear)"
        ax_a.plot(track.speed_bin_rpm.values, track.order_amplitude.values * 1e6, "k--", lw=1.1, label=label,
                  gid="runup")
        lag = np.degrees(np.unwrap(np.radians(track.order_phase_lag_deg.values)))
        ax_p.plot(track.speed_bin_rpm.values, lag - 360 * np.floor(lag[0] / 360), "k--", lw=1.1)
    ax_a.set_yscale("log")
    ax_a.set_ylabel("1× amplitude (µm)")
    ax_a.grid(alpha=0.3, which="both")
    ax_a.legend(fontsize=8, loc="best")
    ax_p.set_ylabel("phase lag (deg)")
    ax_p.set_xlabel("rotating speed (rev/min)")
    ax_p.grid(alpha=0.3)
    ax_a.set_title(f"{ds.attrs.get('system', '')}: unbalance response, Bode plot "
                   "(shaded: half-power bands, API 684)", fontsize=10)
    return fig


def plot_polar(ds: xr.Dataset, labels: int = 6):
    """The 1× phasor A e^{−iφ} (µm) in the plane as the speed rises, per node and direction, with speed labels."""
    if "amplitude" not in ds:
        raise ValueError("plot_polar needs the variable amplitude (an unbalance-response Dataset)")
    fig, ax = plt.subplots(figsize=(7, 7), constrained_layout=True)
    speeds = ds.speed_rpm.values
    marks = np.unique(np.linspace(0, len(speeds) - 1, labels).round().astype(int))
    for node, direction, sub in _curves(ds):
        z = sub.amplitude.values * 1e6 * np.exp(-1j * np.radians(sub.phase_lag_deg.values))
        (line,) = ax.plot(z.real, z.imag, lw=1.2, label=f"node {node} {direction}", gid=f"polar_{node}{direction}")
        for i in marks:
            ax.plot(z.real[i], z.imag[i], "o", ms=3, color=line.get_color())
            ax.annotate(f"{speeds[i]:.0f}", (z.real[i], z.imag[i]), fontsize=7, xytext=(3, 3),
                        textcoords="offset points")
    ax.axhline(0, color="0.6", lw=0.5)
    ax.axvline(0, color="0.6", lw=0.5)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("in phase with the reference mark (µm)")
    ax.set_ylabel("quadrature (µm), lag downwards")
    ax.set_title(f"{ds.attrs.get('system', '')}: 1× polar plot (labels: rev/min)", fontsize=10)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return fig
