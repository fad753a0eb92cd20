"""simulate's response.png at 54 blades: a title that fits, and the blades rubbing hardest drawn over the rest.

Drawn from a synthetic result of two stages (24 + 30 blades, stage 2's may rub but its blade 7) whose
force on each blade is given, so the blades the figure must single out are known beforehand.
"""

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
import xarray as xr  # noqa: E402
from matplotlib.colors import to_rgb  # noqa: E402

from bladerub.post.blade_lines import may_rub_text  # noqa: E402
from bladerub.post.plotting import plot_response  # noqa: E402

F_R = 175.0
# stage 2's blades (25-54) may rub but blade 31 (its 7th); the peak force of blade b is 100 + b N, so the
# hardest three are 54, 53, 52; 49 gets 1000 N: the hardest of all
PEAKS = {b: 1000.0 if b == 49 else 100.0 + b for b in range(25, 55) if b != 31}


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


def two_stage_result(may_rub=tuple(PEAKS)) -> xr.Dataset:
    t = np.arange(0, 20 / F_R, 1 / (256 * F_R))
    blades = np.arange(1, 55)
    stage = np.where(blades <= 24, 1, 2)
    pulse = np.clip(np.cos(2 * np.pi * F_R * t), 0, None)
    force = np.array([PEAKS.get(int(b), 0.0) * pulse for b in blades]).T
    whirl = 1e-5 * np.cos(2 * np.pi * F_R * t)
    ds = xr.Dataset(
        {"rotor_x": ("time", whirl), "rotor_y": ("time", 1e-5 * np.sin(2 * np.pi * F_R * t)),
         "rotor_theta_z": ("time", 1e-5 * whirl), "casing_x_acc": ("time", whirl * 1e6),
         "normal_force": (("time", "blade"), force), "tangential_force": (("time", "blade"), 0.2 * force),
         "blade_bending": (("time", "blade"), 1e-8 * force), "stage_delta0_um": ("stage", [np.nan, 40.0])},
        coords={"time": t, "blade": blades, "stage": [1, 2], "blade_stage": ("blade", stage),
                "stage_blade": ("blade", np.where(stage == 1, blades, blades - 24)),
                "blade_may_rub": ("blade", np.isin(blades, may_rub))},
        attrs={"f_r_hz": F_R, "speed_rpm": 60 * F_R, "case": "compressor-like", "output_node": 5, "casing_stage": 2})
    return ds


def test_the_title_gives_the_blades_that_may_rub_in_ranges_by_stage():
    fig = plot_response(two_stage_result())
    title = fig.get_suptitle()
    assert title.endswith("δ0 = 40 µm at stage 2, stage 2's blades 1-6, 8-30 may rub"), title
    assert len(title) < 110      # the old title listed 29 blade numbers: about 200 characters
    whole = may_rub_text(two_stage_result(range(25, 55)), list(range(25, 55)))
    assert whole == "stage 2's 30 blades may rub"
    assert may_rub_text(two_stage_result((25,)), [25]) == "stage 2's blade 1 may rub"


def test_the_hardest_rubbing_blades_are_drawn_in_colour_over_the_rest_in_grey():
    fig = plot_response(two_stage_result())
    ax = next(a for a in fig.axes if a.get_ylabel().startswith("(f) normal rub force"))
    lines = {line.get_gid(): line for line in ax.get_lines()}
    assert set(lines) == {f"blade{b}" for b in PEAKS}     # the blades that may rub, each once
    grey = to_rgb("0.72")
    coloured = [gid for gid, line in lines.items() if to_rgb(line.get_color()) != grey]
    assert sorted(coloured) == sorted(["blade49", "blade54", "blade53"])
    drawn = [line.get_gid() for line in ax.get_lines()]
    assert all(drawn.index(gid) > drawn.index("blade25") for gid in coloured)     # on top of the grey
    texts = [t.get_text() for t in ax.get_legend().get_texts()]
    assert texts == ["blade 49 (stage 2's 25), peak 1000 N", "blade 54 (stage 2's 30), peak 154 N",
                     "blade 53 (stage 2's 29), peak 153 N", "the 26 other blades that may rub"]
