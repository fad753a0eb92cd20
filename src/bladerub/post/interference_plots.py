"""The interference (SAFE, ZZENF) diagram (studies.interference): frequency against nodal diameter."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import xarray as xr  # noqa: E402

from .figure_kit import _require  # noqa: E402


def plot_interference(ds: xr.Dataset):
    """Each blade-family line (frequency in the rotating frame against ND), the engine orders' excitation
    points joined in order (the zigzag), the coincidences circled and the note on the flat ND >= 2 lines."""
    _require(ds, ["frequency_hz", "blade_family", "order_nodal_diameter", "order_frequency_hz", "coincidence_order"],
             "plot_interference")
    fig, ax = plt.subplots(figsize=(7.5, 5.5))
    nd = ds.nodal_diameter.values
    table, family = ds.frequency_hz.values, ds.blade_family.values
    top = np.nanmax(ds.order_frequency_hz.values)
    for a in range(1, int(family.max()) + 1):
        mine = np.where(family == a, table, np.nan)
        if np.nanmin(mine) > 1.05 * top:      # a family above the highest order's frequency: off the figure
            continue
        colour = f"C{(a - 1) % 10}"
        lowest = np.min(np.where(np.isnan(mine), np.inf, mine), axis=1)   # the line joins each ND's lowest
        ax.plot(nd, np.where(np.isinf(lowest), np.nan, lowest), "-", color=colour, lw=1.4)
        rows, _ = np.nonzero(family == a)
        ax.plot(nd[rows], mine[family == a], "o", color=colour, ms=4, label=f"blade family {a}")
    ax.plot(ds.order_nodal_diameter.values, ds.order_frequency_hz.values, ".--", color="0.5", lw=0.6, ms=4,
            label="engine orders k·Ω (at the ND k excites)")
    ax.plot(ds.coincidence_nodal_diameter.values, ds.coincidence_frequency_hz.values, "o", mfc="none",
            mec="k", ms=14, mew=1.5, label=f"coincidence (within {100 * ds.attrs['tolerance']:g} %)")
    for k, n, f in zip(ds.coincidence_order.values, ds.coincidence_nodal_diameter.values,
                       ds.coincidence_frequency_hz.values):
        ax.annotate(f"{int(k)}×", (n, f), textcoords="offset points", xytext=(8, 6), fontsize=8)
    ax.set_ylim(0, 1.05 * top)
    ax.set_xticks(nd)
    ax.set_xlabel("nodal diameter")
    ax.set_ylabel("frequency, rotating frame (Hz)")
    ax.set_title(f"{ds.attrs['system']}: stage {ds.attrs['stage']} ({ds.attrs['n_blades']} blades), "
                 f"interference diagram at {ds.attrs['speed_rpm']:g} rev/min", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    fig.text(0.5, 0.01, ds.attrs["note"], ha="center", va="bottom", fontsize=8)   # below the axes: never hidden
    fig.tight_layout(rect=(0, 0.04, 1, 1))
    return fig
