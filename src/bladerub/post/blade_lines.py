"""The blades of a figure with many: their numbers in ranges, and a style each (colour, width, legend entry).

A stage of 30 blades in a title, or on one colour map, says nothing: the title gives ranges by stage
("stage 2's 30 blades may rub") and the time plots draw the few blades rubbing hardest in colour over
the rest in grey.
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import xarray as xr  # noqa: E402


# up to this many blades that may rub, each has its own colour and legend entry; beyond it, the
# HIGHLIGHTED_BLADES rubbing hardest (largest peak normal force) are drawn in colour over the others in grey
MAX_LEGEND_BLADES = 6
HIGHLIGHTED_BLADES = 3


def _number_ranges(numbers) -> str:
    """[1, 2, 3, 5, 7, 8] as "1-3, 5, 7-8"."""
    runs: list[list[int]] = []
    for n in sorted(numbers):
        if runs and n == runs[-1][1] + 1:
            runs[-1][1] = n
        else:
            runs.append([n, n])
    return ", ".join(f"{a}" if a == b else f"{a}-{b}" for a, b in runs)


def where_in_stage(ds: xr.Dataset, blade: int) -> str:
    """" (stage 2's 7)" for a blade of a result of several stages, "" for one stage."""
    if ds.sizes.get("stage", 1) > 1 and "stage_blade" in ds.coords:
        return f" (stage {int(ds.blade_stage.sel(blade=blade))}'s {int(ds.stage_blade.sel(blade=blade))})"
    return ""


def may_rub_text(ds: xr.Dataset, blades: list[int]) -> str:
    """The title's blades that may rub, by stage and in ranges: "blades 1-4 may rub", "stage 2's 30 blades may rub"."""
    if not blades:
        return "no blade may rub"
    if ds.sizes.get("stage", 1) == 1 or "stage_blade" not in ds.coords:
        return f"blade{'s' if len(blades) > 1 else ''} {_number_ranges(blades)} may rub"
    parts = []
    for k in ds.stage.values:
        in_stage = ds.blade_stage.values == k
        mine = [int(n) for b, n in zip(ds.blade.values[in_stage], ds.stage_blade.values[in_stage]) if int(b) in blades]
        if mine:
            parts.append(f"stage {int(k)}'s {len(mine)} blades" if len(mine) == int(in_stage.sum()) and len(mine) > 1
                         else f"stage {int(k)}'s blade{'s' if len(mine) > 1 else ''} {_number_ranges(mine)}")
    return "; ".join(parts) + " may rub"


def blade_styles(ds: xr.Dataset, blades: list[int]) -> dict[int, tuple]:
    """Per blade that may rub: (colour, line width, legend label or None: one of the grey rest), the
    highlighted first, the hardest rubbing first among them."""
    if len(blades) <= MAX_LEGEND_BLADES:
        colours = plt.get_cmap("tab10").colors
        return {b: (colours[i % 10], 0.8, f"blade {b}{where_in_stage(ds, b)}") for i, b in enumerate(blades)}
    peak = ({b: float(np.max(ds.normal_force.sel(blade=b).values)) for b in blades} if "normal_force" in ds
            else {b: 0.0 for b in blades})
    hardest = sorted(blades, key=lambda b: -peak[b])[:HIGHLIGHTED_BLADES]
    colours = ("tab:red", "tab:blue", "tab:orange")
    styles = {b: (colour, 1.1, f"blade {b}{where_in_stage(ds, b)}" + (f", peak {peak[b]:.4g} N" if "normal_force" in ds
                                                                      else "")) for colour, b in zip(colours, hardest)}
    return styles | {b: ("0.72", 0.4, None) for b in blades if b not in styles}
