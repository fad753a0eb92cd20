"""The one description of a set of modes (studies/modes: ``modes_at`` -> ModeSet) against references it did not make.

- Multiplicity at rest against the repeated frequencies of the paper's Table 4 (×2 for the conical,
  disk-swing and rotor-lateral + blade bending pairs, single otherwise), on the rig without its
  disk's 1 mm mass eccentricity: the eccentric mass centre splits the conical pair by 9e-5 and the
  disk-swing pair by 2e-5 (132.879 / 132.891 Hz, 266.331 / 266.337 Hz undamped), which are then two
  single modes, as the physics says.
- Multiplicity of a tuned stage's blade-only modes against cyclic symmetry: on N identical, evenly
  spaced blades on a rigid disk, the nodal diameters n = 2 … N/2 put no force on the disk, so their
  modes are the clamped blade's, N − 3 of them at one frequency; the subspace they span holds the
  waves ±n twice for 2 ≤ n < N/2 and n = N/2 once (its projections' traces, whatever mixture the
  solver returns).
- The Dataset of ``natural_modes`` and the ModeSet of ``modes_at`` are one description (the Dataset is
  built from the ModeSet): the same numbers, field by field.
"""

import numpy as np
import pytest

from bladerub.model.assembly import build_model
from bladerub.model.system import load_system
from bladerub.studies.modes import ModeSet, modes_at, natural_modes

TABLE4_REPEATS = [1, 2, 2, 1, 2, 2, 1, 2, 2, 1]   # 78.6, 132.9 ×2, 156.6, 266.3 ×2, 364.7, 365.4 ×2, 371.3


@pytest.fixture(scope="module")
def rig():
    return load_system("test-rig")


def test_multiplicity_at_rest_is_table_4s(rig):
    modes = modes_at(rig.replace("disks[0].eccentricity", None), 0.0, count=10)
    assert isinstance(modes, ModeSet)
    assert list(modes.multiplicity) == TABLE4_REPEATS


def test_the_eccentric_disk_splits_the_pairs(rig):
    modes = modes_at(rig, 0.0, count=6)
    assert list(modes.multiplicity) == [1] * 6
    split = abs(modes.frequency_hz[2] - modes.frequency_hz[1]) / modes.frequency_hz[1]
    assert 1e-5 < split < 1e-3


def test_lateral_pairs_split_at_speed(rig):
    # gyroscopic terms split each pair into forward and backward whirl: no repeated frequency is left
    modes = modes_at(rig, 1500.0, count=10)
    lateral = np.isin(modes.family, ("lateral", "disk-swing"))
    assert lateral.sum() >= 4
    assert np.all(modes.multiplicity[lateral] == 1)


@pytest.mark.parametrize("n_blades", [8, 9])
def test_tuned_stage_blade_only_modes_are_cyclic(rig, n_blades):
    system = rig.replace("blades.count", n_blades)
    model = build_model(system, 0.0)
    modes = modes_at(model, 0.0)
    blade_only = modes.take(np.flatnonzero(modes.family == "blade-blade"))
    lowest = blade_only.frequency_hz.min()
    first = blade_only.take(np.flatnonzero(np.abs(blade_only.frequency_hz - lowest) <= 1e-6 * lowest))
    assert len(first) == n_blades - 3
    assert np.all(first.multiplicity == n_blades - 3)
    # the subspace's blade coordinates (blade, coordinate, mode), orthonormalised, and each wave's share
    dofs = model.dofs
    per_blade = np.stack([first.shapes[(dofs.part == "blade") & (dofs.number == b)].real
                          for b in range(1, n_blades + 1)])
    flat, _ = np.linalg.qr(per_blade.reshape(-1, len(first)))
    basis = flat.reshape(per_blade.shape)
    angles = np.deg2rad([b.angle_deg for b in system.blades.blades])
    waves = np.arange(n_blades)
    wave_of = np.exp(-1j * np.outer(waves, angles)) / np.sqrt(n_blades)     # unitary DFT over the blades
    trace = np.sum(np.abs(np.einsum("wb,bcm->wcm", wave_of, basis)) ** 2, axis=(1, 2))
    folded = {}
    for w, share in zip(waves, trace):
        folded[min(w, n_blades - w)] = folded.get(min(w, n_blades - w), 0.0) + share
    expected = {n: 0.0 for n in (0, 1)} | {n: (1.0 if 2 * n == n_blades else 2.0) for n in range(2, n_blades // 2 + 1)}
    assert folded.keys() == expected.keys()
    for n in expected:
        assert folded[n] == pytest.approx(expected[n], abs=1e-6), n


def test_the_dataset_is_the_mode_set(rig):
    modes = modes_at(rig, 1200.0, count=12)
    ds = natural_modes(rig, 1200.0, count=12)
    for name in ("frequency_hz", "rotating_hz", "damping_ratio", "whirl_ratio", "blade_energy_share", "multiplicity",
                 "nodal_diameter", "mode_stage", "log_decrement", "damped_frequency_hz"):
        np.testing.assert_array_equal(ds[name].values, getattr(modes, name), err_msg=name)
    np.testing.assert_array_equal(ds.stationary_hz.values, modes.stationary_hz)
    assert list(ds.family.values) == list(modes.family) and list(ds.whirl.values) == list(modes.whirl)
    np.testing.assert_array_equal(ds.shape_real.values + 1j * ds.shape_imag.values, modes.shapes)


def test_take_first_and_up_to_select_modes(rig):
    modes = modes_at(rig, 0.0, count=10)
    low = modes.up_to(200.0)
    assert np.all(low.frequency_hz <= 200.0) and len(low) == int(np.sum(modes.frequency_hz <= 200.0))
    three = modes.first(3)
    assert len(three) == 3 and three.shapes.shape == (modes.shapes.shape[0], 3)
    np.testing.assert_array_equal(three.frequency_hz, modes.frequency_hz[:3])
    assert modes.first(None) is modes
