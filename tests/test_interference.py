"""The interference (SAFE) diagram (studies/interference.py) against references it does not make.

- The folding rule n ≡ ±k (mod N), 0 ≤ n ≤ N/2, on worked examples (N = 24, k = 30 -> ND 6; k = N -> 0;
  k = N/2 -> N/2; negative and large k) and by brute force: the ND whose travelling wave the blades'
  phases 2πkj/N make (the discrete Fourier transform of cos(2πkj/N) over the blades).
- On a tuned stage of 10 blades on the rigid disk, the ND ≥ 2 frequencies are the clamped rotating blade's,
  built from blade.py alone at the same speed (tests/test_cyclic.clamped_blade_modes), at every ND ≥ 2.
- The coincidences: exactly the (order, blade frequency) pairs at the folded ND within the tolerance,
  found here by a loop over the diagram's own table.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from bladerub.cli import main
from bladerub.errors import ConfigError
from bladerub.model.assembly import build_model
from bladerub.model.generated import generated_machine
from bladerub.model.system import load_system
from bladerub.studies.interference import engine_order_nodal_diameter, interference

from test_cyclic import clamped_blade_modes  # tests/ is on sys.path

SPEED_RPM = 6000.0


@pytest.mark.parametrize("order, n_blades, nd", [(30, 24, 6), (24, 24, 0), (12, 24, 12), (48, 24, 0),
                                                  (1, 24, 1), (23, 24, 1), (25, 24, 1), (-30, 24, 6),
                                                  (-1, 24, 1), (1000, 24, 8), (0, 24, 0), (5, 9, 4),
                                                  (9, 9, 0), (13, 9, 4)])
def test_engine_order_folds_onto_its_nodal_diameter(order, n_blades, nd):
    assert engine_order_nodal_diameter(order, n_blades) == nd


@pytest.mark.parametrize("n_blades", [3, 8, 9, 24])
def test_folding_is_the_nodal_diameter_of_the_blades_phases(n_blades):
    j = np.arange(n_blades)
    for k in range(-3 * n_blades, 3 * n_blades + 1):
        spectrum = np.abs(np.fft.fft(np.cos(2 * np.pi * k * j / n_blades)))
        strongest = int(np.argmax(spectrum[:n_blades // 2 + 1]))
        assert engine_order_nodal_diameter(k, n_blades) == strongest


@pytest.fixture(scope="module")
def tuned_stage():
    system = load_system("test-rig").replace(**{"blades.count": 10, "disks[0].eccentricity": None})
    return system, interference(system, SPEED_RPM, orders=range(1, 61), tolerance=0.05)


def test_nodal_diameters_two_and_up_are_the_clamped_blades_frequencies(tuned_stage):
    system, ds = tuned_stage
    # the natural frequencies |λ|/2π of the damped clamped blade, as the ModeSet's rotating_hz
    reference = np.sort(np.abs(clamped_blade_modes(system, build_model(system, SPEED_RPM), SPEED_RPM))) / (2 * np.pi)
    assert list(ds.nodal_diameter.values) == list(range(6))
    for nd in range(2, 6):
        row = ds.frequency_hz.sel(nodal_diameter=nd).values
        np.testing.assert_allclose(row[np.isfinite(row)], reference, rtol=1e-9)
    # ND 0 and 1 differ: the blades move the shaft there
    assert not np.allclose(ds.frequency_hz.sel(nodal_diameter=1).values[:len(reference)], reference, rtol=1e-6)


def test_coincidences_are_the_orders_within_tolerance_at_their_nodal_diameter(tuned_stage):
    system, ds = tuned_stage
    f_run = SPEED_RPM / 60.0
    expected = set()
    for k in range(1, 61):
        n = engine_order_nodal_diameter(k, 10)
        for f in ds.frequency_hz.sel(nodal_diameter=n).values:
            if np.isfinite(f) and abs(f - k * f_run) <= 0.05 * k * f_run:
                expected.add((k, n, round(float(f), 6)))
    found = {(int(k), int(n), round(float(f), 6)) for k, n, f in zip(
        ds.coincidence_order.values, ds.coincidence_nodal_diameter.values, ds.coincidence_frequency_hz.values)}
    assert found == expected and expected
    np.testing.assert_allclose(ds.order_frequency_hz.values, ds.order.values * f_run)
    detuning = ds.coincidence_detuning.values
    assert np.all(np.abs(detuning) <= 0.05)


def test_cli_json_and_figure(tmp_path, capsys):
    assert main(["interference", "test-rig", "--speed-rpm", "6000", "--orders", "20:26:1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["orders"] == {str(k): engine_order_nodal_diameter(k, 4) for k in range(20, 27)}
    assert out["coincidences"] and all(abs(c["detuning"]) <= 0.05 for c in out["coincidences"])
    assert main(["interference", "test-rig", "--speed-rpm", "6000", "--out", str(tmp_path / "i.png")]) == 0
    assert (tmp_path / "i.png").stat().st_size > 0 and (tmp_path / "i.nc").exists()


def test_bad_input_is_a_config_error():
    with pytest.raises(ConfigError):
        interference("test-rig", 0.0)
    with pytest.raises(ConfigError):
        interference("test-rig", 3000.0, stage=2)
    with pytest.raises(ConfigError):
        interference("test-rig", 3000.0, tolerance=float("nan"))
    mistuned = load_system("test-rig").replace(**{"blades.count": 6, "blades.overrides": [{"blade": 3, "length": 0.12}]})
    with pytest.raises(ConfigError, match="tuned stage"):
        interference(mistuned, 3000.0)
    two = generated_machine(stages=2, blades=(8, 10), elements=8, anisotropic=False, mistuned=True)
    with pytest.raises(ConfigError, match="tuned stage"):     # stage 1 tuned, stage 2 not
        interference(two, 3000.0, stage=2)
