"""The Campbell diagram: branches tracked by shape, and a figure whose labels can be read."""

from __future__ import annotations

import numpy as np
import pytest

from bladerub.model.assembly import build_model
from bladerub.model.system import load_system
from bladerub.post.plotting import plot_campbell
from bladerub.studies.campbell import campbell, engine_order_crossings, highlighted_orders

SPEEDS = np.arange(0.0, 6001.0, 1000.0)


@pytest.fixture(scope="module")
def frozen_rig():
    """The frozen analysis, whose family label of one 1-ND mode flips near 6000 rev/min."""
    return campbell(build_model(load_system("test-rig")), SPEEDS, count=12, method="frozen")


def test_branches_follow_shapes_where_the_family_label_flips(frozen_rig):
    ds = frozen_rig
    flipped = [k for k in range(ds.sizes["mode"]) if len(set(ds.family.values[:, k])) > 1]
    assert flipped  # the control: some label does flip along a branch
    for k in range(ds.sizes["mode"]):
        f = ds.frequency_hz.values[:, k]
        assert np.all(np.isfinite(f))
        assert np.abs(np.diff(f)).max() < 0.05 * f.min()  # no jump to another mode
    # whirl is a property of the shape: a branch keeps its direction once spinning
    for k in range(ds.sizes["mode"]):
        whirl = set(ds.whirl.values[1:, k]) - {"-"}
        assert len(whirl) <= 1


def test_highlighted_orders_are_unbalance_and_blade_passing():
    assert highlighted_orders(4, range(1, 13)) == [1, 4, 8, 12]
    assert highlighted_orders([24, 30], range(1, 61)) == [1, 24, 30, 48, 60]
    assert highlighted_orders(0, range(1, 5)) == [1]


def test_campbell_labels_do_not_overprint(frozen_rig):
    orders = np.arange(1, 31)
    crossings = engine_order_crossings(frozen_rig, orders)
    fig = plot_campbell(frozen_rig, orders=orders, crossings=crossings, max_hz=1500.0,
                        highlighted=highlighted_orders(4, orders))
    fig.canvas.draw()
    ax = fig.axes[0]
    renderer = fig.canvas.get_renderer()
    labels = [t for t in ax.texts if t.get_text().endswith("×")]
    assert {"1×", "4×", "8×", "28×"} <= {t.get_text() for t in labels}
    boxes = [t.get_window_extent(renderer) for t in labels]
    for i in range(len(boxes)):
        for j in range(i + 1, len(boxes)):
            assert not boxes[i].overlaps(boxes[j]), (labels[i].get_text(), labels[j].get_text())
    title = ax.title.get_window_extent(renderer)
    assert not any(b.overlaps(title) for b in boxes)
    # one line colour per branch, dotted where no shaft probe sees the branch (blade-only)
    branch_lines = [line for line in ax.lines if line.get_label()[:1].isdigit()]
    assert len(branch_lines) == frozen_rig.sizes["mode"]
    unseen = [k for k in range(frozen_rig.sizes["mode"]) if np.all(np.isnan(frozen_rig.stationary_hz.values[:, k]))]
    assert unseen   # the rig's 2-ND blade-only mode
    assert [line.get_linestyle() == ":" for line in branch_lines] == [k in unseen for k in range(len(branch_lines))]
    assert len({line.get_color() for line in branch_lines}) == len(branch_lines)


# ----------------------------------------------------------------------------- a diagram of many blades
@pytest.fixture(scope="module")
def tuned_24():
    """The rig with a tuned stage of 24 blades and no mass eccentricity: its blade-only modes are repeated."""
    system = load_system("test-rig").replace(**{"blades.count": 24, "disks[0].eccentricity": None})
    return campbell(system, np.linspace(0.0, 3000.0, 7), count=None, max_hz=700.0)


def test_a_repeated_frequency_is_one_branch_of_its_multiplicity(tuned_24):
    # cyclic symmetry: the nodal diameters 2 ... 12 of 24 blades on a rigid disk put no force on it, so their
    # modes are the clamped blade's, 24 - 3 = 21 at one frequency, at every speed
    ds = tuned_24
    blade_only = [k for k in range(ds.sizes["mode"]) if set(ds.family.values[:, k]) <= {"blade-blade", ""}]
    assert len(blade_only) == 1
    assert set(ds.multiplicity.values[:, blade_only[0]]) == {21}
    assert ds.sizes["mode"] < 24   # not one branch per blade mode
    assert np.all(np.isnan(ds.stationary_hz.values[:, blade_only[0]]))   # no shaft probe sees them


def test_many_lines_get_a_family_legend_inside_the_axes():
    system = load_system("two-stage")
    ds = campbell(system, np.linspace(0.0, 6000.0, 5), count=None, max_hz=3000.0)
    orders = np.arange(1, 31)
    highlighted = highlighted_orders([12, 16], orders)
    fig = plot_campbell(ds, orders=orders, crossings=engine_order_crossings(ds, orders), max_hz=3000.0,
                        highlighted=highlighted)
    fig.canvas.draw()
    ax = fig.axes[0]
    renderer = fig.canvas.get_renderer()
    legend = ax.get_legend()
    assert legend is not None
    box, axes_box = legend.get_window_extent(renderer), ax.get_window_extent(renderer)
    assert axes_box.x0 <= box.x0 and box.x1 <= axes_box.x1 and axes_box.y0 <= box.y0 and box.y1 <= axes_box.y1
    names = [t.get_text() for t in legend.get_texts()]
    assert len(names) <= 8 + 3 and "lateral" in names
    bold = {t.get_text() for t in ax.texts if t.get_text().endswith("×") and t.get_fontweight() == "bold"}
    assert {"12×", "16×", "24×"} <= bold


def test_the_crossing_table_puts_unbalance_and_blade_passing_first():
    from bladerub.studies.campbell import crossing_rank

    crossings = [{"order": n, "speed_rpm": s} for n, s in ((7, 100.0), (30, 50.0), (24, 900.0), (1, 2000.0), (48, 10.0),
                                                           (24, 300.0))]
    ranked = sorted(crossings, key=lambda c: crossing_rank(c, [24, 30]))
    assert [(c["order"], c["speed_rpm"]) for c in ranked] == [(1, 2000.0), (24, 300.0), (24, 900.0), (30, 50.0),
                                                              (48, 10.0), (7, 100.0)]


def test_a_branch_that_turns_is_labelled_by_speed_range():
    import xarray as xr

    from bladerub.post.plotting import _branch_label

    ds = xr.Dataset({"family": (("speed_rpm", "mode"), np.array([["lateral"]] * 4, dtype=object)),
                     "whirl": (("speed_rpm", "mode"), np.array([["-"], ["backward"], ["backward"], ["forward"]], dtype=object)),
                     "nodal_diameter": (("speed_rpm", "mode"), np.full((4, 1), -1))},
                    coords={"speed_rpm": [0.0, 100.0, 200.0, 300.0]})
    assert _branch_label(ds, 0) == "1 lateral bwd→fwd 300"
    assert _branch_label(ds, 0, 2) == "1 lateral bwd→fwd 300 ×2"
