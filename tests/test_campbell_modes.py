"""A Campbell diagram taken whole (studies/modes/diagram.py) against the assembly and against the per-speed path.

References: the rotating-frame matrices assembled at each speed (floquet.rotating_frame_matrices of
the model's θ-harmonics, which the polynomial in Ω must reproduce at speeds it was not built from),
and the per-speed path of modes.modes_at (each speed assembled, solved, turned and described on
its own), which must give every field of the diagram.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from bladerub.model.assembly import build_model
from bladerub.model.system import load_system
from bladerub.solvers.modal.rotating_frame import rotating_frame_matrices
from bladerub.studies import campbell as campbell_module
from bladerub.studies.campbell import branch_order, campbell
from bladerub.studies.modes.diagram import speed_polynomial
from bladerub.studies.modes.solve import lateral_pairs
from bladerub.units import RPM

TOP_RPM = 3000.0


@pytest.fixture(scope="module")
def rig():
    return build_model(load_system("test-rig"))


def test_the_speed_polynomial_gives_the_assembled_rotating_frame_matrices_at_other_speeds(rig):
    poly = speed_polynomial(rig, TOP_RPM * RPM)
    assert poly is not None
    pairs = lateral_pairs(rig)
    for share in (0.0, 0.137, 0.5, 1.0, 1.7):   # beyond the top speed too: the polynomial is exact
        speed = share * TOP_RPM * RPM
        assembled = rotating_frame_matrices(*rig.equation_harmonics(speed)[:3], speed, pairs, 0.0)
        for got, want in zip(poly.at(speed), assembled):
            assert np.abs(got.toarray() - want).max() <= 1e-12 * np.abs(want).max()


def test_no_speed_polynomial_where_the_rotating_frame_leaves_the_equations_varying():
    rig = load_system("test-rig")
    anisotropic = dataclasses.replace(rig, bearings=tuple(dataclasses.replace(b, kyy=0.6 * b.kxx) for b in rig.bearings))
    assert speed_polynomial(build_model(anisotropic), TOP_RPM * RPM) is None


@pytest.mark.parametrize("solver", ["sparse", "reduced"])
def test_the_whole_diagram_gives_every_field_of_the_per_speed_path(rig, solver, monkeypatch):
    speeds = np.linspace(0.0, TOP_RPM, 7)
    whole = campbell(rig, speeds, count=12, solver=solver)
    monkeypatch.setattr(campbell_module, "speed_polynomial", lambda model, top: None)
    per_speed = campbell(rig, speeds, count=12, solver=solver)
    assert list(whole.method.values) == list(per_speed.method.values) == ["frozen"] + ["rotating-frame"] * 6
    for name, values in per_speed.data_vars.items():
        if values.dtype == object or values.dtype == bool or np.issubdtype(values.dtype, np.integer):
            np.testing.assert_array_equal(whole[name].values, values.values, err_msg=name)
        else:   # the same eigenproblems from matrices summed differently: equal to round-off
            np.testing.assert_allclose(whole[name].values, values.values, rtol=1e-9, atol=1e-9, err_msg=name)


def test_branches_with_a_repeated_first_frequency_are_numbered_by_the_next_speed():
    frequency = np.array([[100.0, 50.0, 100.0 * (1 + 1e-9), np.nan],
                          [101.0, 51.0, 99.0, 30.0],
                          [102.0, 52.0, 98.0, 31.0]])
    # the branch starting at the second speed comes first by its frequency there (30 Hz)
    assert list(branch_order(frequency)) == [3, 1, 2, 0]
