"""The undamped critical speed map (studies.critical_map): log-log, critical speed against bearing stiffness."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import xarray as xr  # noqa: E402

from .figure_kit import _require  # noqa: E402


def plot_critical_map(ds: xr.Dataset):
    """Each mode's critical speed (rev/min) against the bearings' stiffness kxx = kyy (N/m), log-log; each
    bearing's own kxx and kyy against speed drawn over it (dashed, dotted); the crossings marked."""
    _require(ds, ["critical_speed_rpm", "bearing_stiffness", "crossing_speed_rpm"], "plot_critical_map")
    fig, ax = plt.subplots(figsize=(7.5, 5.5))
    k = ds.stiffness.values
    for m in ds.mode.values:
        ax.loglog(k, ds.critical_speed_rpm.sel(mode=m).values, ".-", lw=1.6, ms=5, label=f"mode {int(m)}")
    speeds = ds.bearing_speed.values
    low, high = k[0], k[-1]
    for n, b in enumerate(ds.bearing.values):
        colour = f"C{(ds.sizes['mode'] + n) % 10}"
        for direction, style in zip(ds.direction.values, ("--", ":")):
            curve = ds.bearing_stiffness.sel(bearing=b, direction=direction).values
            shown = (curve >= low) & (curve <= high) & (speeds > 0)
            if shown.any():
                ax.loglog(curve[shown], speeds[shown], style, color=colour, lw=1.2,
                          label=f"bearing {int(b)} (node {int(ds.bearing_node.sel(bearing=b))}) {direction}")
    if ds.sizes["crossing"]:
        ax.loglog(ds.crossing_stiffness.values, ds.crossing_speed_rpm.values, "o", mfc="none", mec="k", ms=8,
                  label="crossings")
    ax.set_xlim(low, high)
    ax.set_xlabel("bearing stiffness kxx = kyy (N/m)")
    ax.set_ylabel("undamped critical speed (rev/min)")
    ax.set_title(f"{ds.attrs.get('system', '')}: undamped critical speed map")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    return fig
