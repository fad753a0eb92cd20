"""natural_modes at speed: exact methods against each other, the frozen approximation, closed forms.

References:
- the rotating frame and Floquet (independent methods: a constant eigenproblem in turned
  coordinates, and the monodromy of the time-varying equations in the model's own);
- issue 11's independent check of the test rig: the one-nodal-diameter pair shows the shaft
  348.8 / 382.2 Hz at 1000 rev/min, 319.9 / 420.0 at 3000 and 284.5 / 484.7 at 6000 (damped
  frequencies, what a spectrum peaks at);
- a rigid disk at mid-span of a light shaft on anisotropic bearings: translation √(k_x/m), √(k_y/m),
  and the tilt pair from J_d²ω⁴ − (J_d(k₁ + k₂) + Ω²J_p²)ω² + k₁k₂ = 0.
"""

from __future__ import annotations

import numpy as np
import pytest

from bladerub.errors import ConfigError
from bladerub.model.assembly import build_model
from bladerub.model.system import System, load_system
from bladerub.studies.modes import natural_modes, stability_onset
from bladerub.units import RPM

from test_structure import BEARING_K, DISK, LIGHT, SHAFT_LENGTH, beam_constants, custom_dict, disk_rotor_dict  # tests/ is on sys.path

ISSUE_ONE_ND_HZ = {1000.0: (348.8, 382.2), 3000.0: (319.9, 420.0), 6000.0: (284.5, 484.7)}


@pytest.fixture(scope="module")
def rig():
    return build_model(load_system("test-rig"))


@pytest.mark.parametrize("rpm", [1000.0, 3000.0, 6000.0])
def test_rig_exact_methods_agree_and_the_frozen_one_is_close(rig, rpm):
    exact = natural_modes(rig, rpm, count=12)
    assert exact.attrs["method"] == "rotating-frame"
    floquet = natural_modes(rig, rpm, count=12, method="floquet")
    frozen = natural_modes(rig, rpm, count=12, method="frozen")
    for name in ("frequency_hz", "rotating_hz"):
        np.testing.assert_allclose(floquet[name].values, exact[name].values, rtol=1e-5)
    np.testing.assert_allclose(floquet.stationary_hz.values, exact.stationary_hz.values, rtol=1e-5)
    assert list(floquet.family.values) == list(exact.family.values)
    assert list(floquet.nodal_diameter.values) == list(exact.nodal_diameter.values)
    np.testing.assert_allclose(frozen.frequency_hz.values, exact.frequency_hz.values, rtol=5e-4)


@pytest.mark.parametrize("rpm", sorted(ISSUE_ONE_ND_HZ))
def test_rig_one_nodal_diameter_pair_seen_from_the_shaft(rig, rpm):
    ds = natural_modes(rig, rpm, count=12)
    pair = ds.mode.values[ds.nodal_diameter.values == 1]
    assert len(pair) == 2
    sel = ds.sel(mode=pair)
    assert list(sel.family.values) == ["lateral+blade", "lateral+blade"]  # both carry lateral energy
    seen = sel.stationary_hz.values[:, 0]
    assert np.all(np.isnan(sel.stationary_hz.values[:, 1:]))  # one shaft frequency each
    f_r = rpm / 60.0
    np.testing.assert_allclose(seen, sel.rotating_hz.values + [-f_r, f_r], rtol=2e-3)  # f_b ∓ f_r
    decay_hz = sel.damping_ratio.values * sel.frequency_hz.values  # -Re(λ)/2π, the same in every frame
    damped = np.sqrt(seen**2 - decay_hz**2)
    np.testing.assert_allclose(np.sort(damped), ISSUE_ONE_ND_HZ[rpm], atol=0.15)


def test_rig_frozen_angle_mislabels_one_of_the_pair_at_6000():
    """The issue's observation, kept as a control that the exact families differ from the frozen ones."""
    frozen = natural_modes(load_system("test-rig"), 6000.0, count=12, method="frozen")
    pair = frozen.nodal_diameter.values == 1
    assert sorted(frozen.family.values[pair]) == ["blade-blade", "lateral+blade"]


def test_rig_nodal_diameters_at_rest(rig):
    ds = natural_modes(rig, 0.0, count=10)
    assert ds.attrs["method"] == "frozen"
    assert list(ds.nodal_diameter.values[6:10]) == [2, 1, 1, 0]  # Table 4: 364.7, 365.4 (pair), 371.3 Hz
    np.testing.assert_allclose(ds.stationary_hz.values[:6, 0], ds.frequency_hz.values[:6], rtol=1e-12)
    assert np.isnan(ds.stationary_hz.values[6, 0])  # the 2-ND blade-blade mode leaves the shaft at rest


def anisotropic_disk_rotor(ky_factor=0.4):
    d = disk_rotor_dict(LIGHT)
    for b in d["bearings"]:
        b["ky"] = ky_factor * BEARING_K
    return System.from_dict(d)


@pytest.mark.parametrize("rpm", [2000.0, 8000.0])
def test_bladeless_anisotropic_disk_rotor_by_floquet_is_the_closed_form(rpm):
    ds = natural_modes(anisotropic_disk_rotor(), rpm, count=6)
    assert ds.attrs["method"] == "floquet"
    e, _, _, inertia, kga = beam_constants()
    length = SHAFT_LENGTH

    def translation(kb):
        return 1.0 / (length**3 / (48 * e * inertia) + length / (4 * kga) + 1.0 / (2 * kb))

    def tilt(kb):
        return 1.0 / (length / (12 * e * inertia) + 1.0 / (kga * length) + 2.0 / (kb * length**2))

    m, jp, jd = DISK["mass"], DISK["polar_inertia"], DISK["diametral_inertia"]
    lateral = np.sqrt([translation(0.4 * BEARING_K) / m, translation(BEARING_K) / m]) / (2 * np.pi)
    k1, k2, spin = tilt(0.4 * BEARING_K), tilt(BEARING_K), rpm * RPM
    w2 = np.roots([jd**2, -(jd * (k1 + k2) + (spin * jp) ** 2), k1 * k2])
    swing = np.sort(np.sqrt(w2.real)) / (2 * np.pi)
    f = ds.frequency_hz.values
    np.testing.assert_allclose(f[ds.family.values == "lateral"][:2], lateral, rtol=1e-5)
    np.testing.assert_allclose(f[ds.family.values == "disk-swing"][:2], swing, rtol=1e-5)


def test_auto_method_follows_the_system():
    """The rotating frame is exact with isotropic bearings whatever the blades: one blade, or mistuned
    and unevenly spaced ones; anisotropic bearings need Floquet."""
    one_blade = custom_dict(identical_blades=True, count=1)
    for b in one_blade["bearings"]:
        b["ky"], b["cy"] = b["kx"], b["cx"]
    assert natural_modes(System.from_dict(one_blade), 1500.0, count=4).attrs["method"] == "rotating-frame"
    anisotropic = System.from_dict(custom_dict())
    assert natural_modes(anisotropic, 1500.0, count=4).attrs["method"] == "floquet"
    with pytest.raises(ConfigError, match="--method"):
        natural_modes(anisotropic, 1500.0, count=4, method="rotating-frame")


def test_rig_is_stable_to_9000_rpm(rig):
    ds = natural_modes(rig, 9000.0, count=20)
    assert ds.stable.values.all()
    assert np.all(ds.log_decrement.values > 0)
    assert stability_onset(rig, [0.0, 9000.0], count=20) is None


def test_fault_features_look_up_the_frequencies_each_sensor_sees(rig):
    """A shaft probe at 8 f_r = 400 Hz (3000 rev/min) is nearest the 1-ND pair's forward line f_b + f_r
    (420.2 Hz), which only the fixed frame shows; a blade gauge at 400 Hz is nearest a blade-frame mode."""
    import xarray as xr

    from bladerub.post.features import fault_features

    modes = natural_modes(rig, 3000.0, count=24)
    f_r, revolutions, per_rev = 50.0, 8, 64
    t = np.arange(revolutions * per_rev) / (per_rev * f_r)
    tone = np.sin(2 * np.pi * 8 * f_r * t) + 0.01 * np.sin(2 * np.pi * f_r * t)
    blades = np.arange(1, 5)
    ds = xr.Dataset(
        {"rotor_x": ("time", tone), "rotor_y": ("time", 0.5 * tone), "rotor_theta_z": ("time", tone),
         "casing_x_acc": ("time", tone),
         "blade_bending": (("blade", "time"), np.tile(tone, (4, 1))),
         "normal_force": (("blade", "time"), np.zeros((4, t.size))),
         "penetration": (("blade", "time"), np.zeros((4, t.size))),
         "natural_frequency_hz": ("mode", modes.frequency_hz.values),
         "natural_rotating_hz": ("mode", modes.rotating_hz.values),
         "natural_stationary_hz": (("mode", "stationary_component"), modes.stationary_hz.values),
         "casing_frequency_hz": ("casing_direction", [123.0, 591.0])},
        coords={"time": t, "blade": blades},
        attrs={"f_r_hz": f_r, "n_blades": 4, "revolutions": revolutions, "speed_rpm": 3000.0})
    features = fault_features(ds)
    shaft = {p["order"]: p["near_natural_hz"] for p in features["signals"]["rotor_x"]["peaks"]}
    blade = {p["order"]: p["near_natural_hz"] for p in features["signals"]["blade1_bending"]["peaks"]}
    first_pair = (modes.nodal_diameter.values == 1) & (modes.frequency_hz.values < 1000)
    forward = float(modes.stationary_hz.values[first_pair, 0].max())
    assert forward == pytest.approx(420.2, abs=0.1)
    assert shaft[8] == pytest.approx(forward)
    assert blade[8] == pytest.approx(376.28, abs=0.05)  # the 0-ND blade mode, in the blades' own frame
    assert forward in features["stationary_frequencies_hz"]


@pytest.mark.parametrize("top_hz, solves", [(1750.0, 1), (2125.0, 2)])
def test_modes_reaching_with_floquet_blocks_for_its_modes_only_are_those_with_every_mode_resolved(
        monkeypatch, top_hz, solves):
    """A mistuned stage beside a tuned one on anisotropic bearings (cyclic-floquet): modes_reaching sizes Floquet's
    blocks for the modes up to top + 6 f_r only (fewer blocks, a smaller eigenproblem), and its modes are those
    that the same selection keeps of the same count of modes with every one resolved (the blocks of modes_at's
    default): the same count, the frequencies to 1e-8. At 1750 Hz that one solve stands; at 2125 Hz a mode kept
    lies above top + 2 f_r, and the modes are solved again with every one resolved."""
    from bladerub.model.generated import generated_machine
    from bladerub.solvers.modal import floquet
    from bladerub.studies.modes import at_speed

    rpm = 10500.0
    model = at_speed.model_at_speed(generated_machine(stages=2, blades=(6, 8), elements=8), rpm)
    blocks = []
    propagate = floquet.monodromy

    def counted(state_at, size, period, steps, samples, n_blocks):
        blocks.append(n_blocks)
        return propagate(state_at, size, period, steps, samples, n_blocks)

    monkeypatch.setattr(floquet, "monodromy", counted)
    fast = at_speed.modes_reaching(model, rpm, top_hz)
    assert fast.method == "cyclic-floquet" and len(blocks) == solves
    f_r = rpm / 60.0
    frozen = at_speed.undamped_frequencies(model.mass(0.0), model.stiffness(rpm * RPM))
    count = int(np.searchsorted(frozen, 1.25 * (top_hz + 2.0 * f_r))) + 4
    resolved = at_speed._reaching(at_speed.modes_at(model, rpm, count=count), top_hz)
    assert blocks[0] < blocks[-1]     # the first solve's eigenproblem was smaller
    assert len(fast) == len(resolved)
    np.testing.assert_allclose(fast.frequency_hz, resolved.frequency_hz, rtol=1e-8)
    np.testing.assert_allclose(fast.damping_ratio, resolved.damping_ratio, rtol=1e-6, atol=1e-9)
