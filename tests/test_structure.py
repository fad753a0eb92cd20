"""Structure of the assembled system matrices, and a disk rotor's gyroscopics against closed forms.

* M symmetric positive definite, K symmetric (at rest and at speed: centrifugal stiffening and spin
  softening are symmetric), the gyroscopic matrix skew-symmetric, for the test-rig preset and for
  an irregular custom system.
* Identical, evenly spaced blades make the frozen-angle natural frequencies independent of the
  blade angle θ; two blades on anisotropic bearings do not (a control that the check can fail).
* A rigid disk at mid-span of a symmetric, nearly massless shaft: its tilt obeys
  Jd θ̈X + Ω Jp θ̇Y + k θX = 0, Jd θ̈Y − Ω Jp θ̇X + k θY = 0, so
  ω = (±Ω Jp + √(Ω² Jp² + 4 Jd k)) / (2 Jd) (forward +, backward −), with the tilt stiffness k
  of a spring-supported Timoshenko beam written out below; its translation (Jeffcott) mode
  √(k_t/m) does not depend on the speed.
"""

from __future__ import annotations

import numpy as np
import pytest

from bladerub.model.assembly import build_model, node_dofs
from bladerub.model.system import System, load_system
from bladerub.studies.modes import natural_modes
from bladerub.units import RPM
from bladerub.model.shaft import TX, TY, cowper_shear_coefficient

STEEL = {"density": 7800.0, "youngs_modulus": 2.0e11, "poisson_ratio": 0.3}


# ----------------------------------------------------------------------------- systems
def custom_dict(identical_blades: bool = False, count: int = 5) -> dict:
    """An irregular system: uneven elements, hollow sections, anisotropic bearings, staggered blades."""
    rng = np.random.default_rng(314159)
    n_el = 7
    lengths = rng.uniform(0.05, 0.15, n_el).round(4).tolist()
    outer = rng.uniform(0.035, 0.06, n_el).round(4).tolist()
    inner = [0.0, 0.0, 0.01, 0.015, 0.01, 0.0, 0.008]
    d = {
        "name": "custom",
        "materials": {"steel": STEEL, "alloy": {"density": 4400.0, "youngs_modulus": 1.1e11, "poisson_ratio": 0.34}},
        "shaft": {"material": "steel", "element_lengths": lengths, "outer_diameters": outer,
                  "inner_diameters": inner},
        "bearings": [{"node": 2, "kx": 1.2e7, "ky": 2.7e7, "kz": 3.0e6, "cx": 500.0, "cy": 800.0, "cz": 100.0},
                     {"node": 7, "kx": 2.1e7, "ky": 0.9e7, "kz": 5.0e6, "cx": 300.0, "cy": 300.0}],
        "torsional_restraint": {"node": 1, "stiffness": 2.0e4},
        "disks": [{"node": 4, "mass": 9.3, "polar_inertia": 0.052, "diametral_inertia": 0.029, "radius": 0.09,
                   "eccentricity": 0.0 if identical_blades else 6e-4, "eccentricity_phase_deg": 37.0}],
        "blades": {"count": count, "length": 0.11, "width": 0.035, "thickness": 0.006, "material": "alloy",
                   "stagger_angle_deg": 25.0, "n_modes": 3},
        "damping": {"xi1": 0.01, "xi2": 0.03},
    }
    if not identical_blades:
        d["blades"]["overrides"] = [{"blade": 2, "length": 0.115, "angle_deg": 80.0}]
    return d


def systems():
    return {"test-rig": load_system("test-rig"), "custom": System.from_dict(custom_dict())}


SYSTEMS = systems()


def assert_symmetric(a, rel=1e-12):
    assert np.abs(a - a.T).max() <= rel * np.abs(a).max()


def assert_skew(a, rel=1e-12):
    assert np.abs(a + a.T).max() <= rel * np.abs(a).max()


# ----------------------------------------------------------------------------- matrix structure
@pytest.mark.parametrize("name", list(SYSTEMS))
def test_matrix_symmetries(name):
    system = SYSTEMS[name]
    model = build_model(system)
    n = model.n_dof
    n_blade_dof = 3 * system.blades.n_modes * system.blades.count
    restrained = system.torsional_restraint is not None and system.torsional_restraint.stiffness is None
    assert n == 6 * system.shaft.n_nodes + n_blade_dof - int(restrained)
    speed = 2000.0 * RPM
    for theta in (0.0, 0.7, 2.3):
        m = model.mass(theta)
        assert m.shape == (n, n)
        assert_symmetric(m)
        np.linalg.cholesky(m)  # positive definite
        g = model.gyroscopic(theta, speed)
        assert_skew(g)
        assert np.abs(g).max() > 0
        np.testing.assert_allclose(model.gyroscopic(theta, 2 * speed), 2 * g, rtol=1e-12, atol=1e-12 * np.abs(g).max())
        assert np.all(model.gyroscopic(theta, 0.0) == 0)
        c = model.damping(theta)
        assert_symmetric(c)
        assert np.linalg.eigvalsh(c).min() >= -1e-10 * np.abs(c).max()
    k0 = model.stiffness(0.0)
    assert_symmetric(k0)
    assert np.linalg.eigvalsh(k0).min() > 0  # every DOF is held (bearings, torsional restraint)
    k1, k2 = model.stiffness(speed), model.stiffness(2 * speed)
    assert_symmetric(k1)
    assert_symmetric(k2)
    dk = k1 - k0
    assert np.abs(dk).max() > 0  # centrifugal stiffening / spin softening are there ...
    np.testing.assert_allclose(k2 - k0, 4 * dk, atol=1e-9 * np.abs(dk).max())  # ... and go as Ω²
    # the blades' net speed stiffening is positive: more energy at speed for blade-only motion
    blade = model.dofs.part == "blade"
    assert np.trace(dk[np.ix_(blade, blade)]) > 0


def test_rig_disk_blade_coupling_blocks_are_filled():
    """The blade-disk coupling fills off-diagonal blocks (so the symmetry checks above have teeth)."""
    system = SYSTEMS["test-rig"]
    model = build_model(system)
    dofs = model.dofs
    disk_idx = np.flatnonzero((dofs.part == "shaft") & (dofs.number == system.disks[0].node))
    blade = np.flatnonzero(dofs.part == "blade")
    assert len(disk_idx) == 6 and len(blade) == 4 * 3 * system.blades.n_modes
    m = model.mass(0.4)
    assert np.abs(m[np.ix_(disk_idx, blade)]).max() > 1e-3
    g = model.gyroscopic(0.4, 100.0)
    assert np.abs(g[np.ix_(disk_idx, blade)]).max() > 1e-3


# ----------------------------------------------------------------------------- blade-angle invariance
def frequencies(model, rpm, theta, count=30):
    return natural_modes(model, rpm, theta=theta).frequency_hz.values[:count]


@pytest.mark.parametrize("rpm", [0.0, 2000.0])
def test_rig_frequencies_do_not_depend_on_blade_angle(rpm):
    model = build_model(SYSTEMS["test-rig"])
    f = [frequencies(model, rpm, theta) for theta in (0.0, 0.3, 1.1)]
    assert len(f[0]) == 30
    np.testing.assert_allclose(f[1], f[0], rtol=1e-8)
    np.testing.assert_allclose(f[2], f[0], rtol=1e-8)


def test_even_blades_on_anisotropic_bearings_do_not_depend_on_blade_angle():
    """With kX ≠ kY only the rotor's axisymmetry makes θ irrelevant: 5 identical blades do, 2 do not."""
    even = build_model(System.from_dict(custom_dict(identical_blades=True, count=5)))
    for rpm in (0.0, 2000.0):
        f = [frequencies(even, rpm, theta) for theta in (0.0, 0.3, 1.1)]
        np.testing.assert_allclose(f[1], f[0], rtol=1e-8)
        np.testing.assert_allclose(f[2], f[0], rtol=1e-8)
    pair = build_model(System.from_dict(custom_dict(identical_blades=True, count=2)))
    f0, f1 = frequencies(pair, 0.0, 0.0), frequencies(pair, 0.0, 1.1)
    assert np.abs(f1 / f0 - 1).max() > 1e-3


# ----------------------------------------------------------------------------- disk gyroscopics
SHAFT_LENGTH, SHAFT_D, BEARING_K, BEARING_KZ = 0.6, 0.04, 5.0e7, 1.0e7
DISK = {"mass": 13.89, "polar_inertia": 0.071, "diametral_inertia": 0.0394}
LIGHT = 1e-6  # shaft density factor that makes the shaft practically massless


def disk_rotor_dict(density_factor: float = 1.0, n_el: int = 4) -> dict:
    """A disk at the mid node of a uniform shaft on two identical end bearings, no blades."""
    return {
        "name": "disk-rotor",
        "materials": {"s": {**STEEL, "density": STEEL["density"] * density_factor}},
        "shaft": {"material": "s", "element_lengths": [SHAFT_LENGTH / n_el] * n_el,
                  "outer_diameters": [SHAFT_D] * n_el},
        "bearings": [{"node": 1, "kx": BEARING_K, "ky": BEARING_K, "kz": BEARING_KZ},
                     {"node": n_el + 1, "kx": BEARING_K, "ky": BEARING_K, "kz": BEARING_KZ}],
        "torsional_restraint": {"node": 1},
        "disks": [{"node": n_el // 2 + 1, "radius": 0.1, **DISK}],
        "damping": {"xi1": 0.0, "xi2": 0.0},
    }


def beam_constants():
    e, nu = STEEL["youngs_modulus"], STEEL["poisson_ratio"]
    g = e / (2 * (1 + nu))
    area = np.pi * SHAFT_D**2 / 4
    inertia = np.pi * SHAFT_D**4 / 64
    kga = cowper_shear_coefficient(0.0, SHAFT_D, nu) * g * area
    return e, g, area, inertia, kga


def tilt_stiffness():
    """Moment per rotation at mid-span of a Timoshenko beam on end springs (complementary energy):
    1/k = L/(12EI) (bending) + 1/(κGA L) (shear, V = M/L) + 2/(k_b L²) (bearings, R = M/L)."""
    e, _, _, inertia, kga = beam_constants()
    L = SHAFT_LENGTH
    return 1.0 / (L / (12 * e * inertia) + 1.0 / (kga * L) + 2.0 / (BEARING_K * L**2))


def translation_stiffness():
    """Force per deflection at mid-span: 1/k = L³/(48EI) + L/(4κGA) + 1/(2k_b)."""
    e, _, _, inertia, kga = beam_constants()
    L = SHAFT_LENGTH
    return 1.0 / (L**3 / (48 * e * inertia) + L / (4 * kga) + 1.0 / (2 * BEARING_K))


def tilt_hz(speed, direction):
    jp, jd, k = DISK["polar_inertia"], DISK["diametral_inertia"], tilt_stiffness()
    return (direction * speed * jp + np.sqrt((speed * jp) ** 2 + 4 * jd * k)) / (2 * jd) / (2 * np.pi)


def pick(ds, family):
    sel = np.flatnonzero(ds.family.values == family)
    return ds.frequency_hz.values[sel], ds.whirl.values[sel], ds.whirl_ratio.values[sel]


def test_disk_node_gyroscopic_block_is_jp_omega():
    """θX row, θY column carries +Ω Jp (Jd θ̈X + Ω Jp θ̇Y + ... = 0); the disk's tilt mass is Jd."""
    system = System.from_dict(disk_rotor_dict(LIGHT))
    model = build_model(system)
    idx = node_dofs(system.disks[0].node)
    tx, ty = idx[TX], idx[TY]
    free = list(model.free)
    i, j = free.index(tx), free.index(ty)
    speed = 500.0
    g = model.gyroscopic(0.0, speed)
    m = model.mass(0.0)
    assert g[i, j] == pytest.approx(speed * DISK["polar_inertia"], rel=1e-5)
    assert g[j, i] == pytest.approx(-speed * DISK["polar_inertia"], rel=1e-5)
    assert m[i, i] == pytest.approx(DISK["diametral_inertia"], rel=1e-5)
    assert m[i, j] == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize("rpm", [0.0, 3000.0, 6000.0, 10000.0])
def test_light_shaft_disk_rotor_matches_rigid_disk_closed_form(rpm):
    system = System.from_dict(disk_rotor_dict(LIGHT))
    ds = natural_modes(system, rpm, count=8)
    speed = rpm * RPM
    f_tilt, whirl_tilt, ratio_tilt = pick(ds, "disk-swing")
    np.testing.assert_allclose(f_tilt, [tilt_hz(speed, -1), tilt_hz(speed, +1)], rtol=1e-5)
    # the translation (Jeffcott) pair: the disk at mid-span does not tilt, so no gyroscopic effect
    f_lat, _, _ = pick(ds, "lateral")
    jeffcott = np.sqrt(translation_stiffness() / DISK["mass"]) / (2 * np.pi)
    np.testing.assert_allclose(f_lat[:2], [jeffcott, jeffcott], rtol=1e-5)
    # torsion on the half shaft to the restrained end; axial on two bearing + half-shaft paths
    e, g, area, inertia, _ = beam_constants()
    k_twist = g * 2 * inertia / (SHAFT_LENGTH / 2)
    k_axial = 2.0 / (1.0 / BEARING_KZ + (SHAFT_LENGTH / 2) / (e * area))
    f_tor = pick(ds, "torsional")[0]
    f_ax = pick(ds, "axial")[0]
    assert f_tor[0] == pytest.approx(np.sqrt(k_twist / DISK["polar_inertia"]) / (2 * np.pi), rel=1e-5)
    assert f_ax[0] == pytest.approx(np.sqrt(k_axial / DISK["mass"]) / (2 * np.pi), rel=1e-5)
    if rpm > 0:
        assert list(whirl_tilt) == ["backward", "forward"]
        np.testing.assert_allclose(ratio_tilt, [-1.0, 1.0], atol=1e-3)
    else:
        assert list(whirl_tilt) == ["-", "-"]


def test_conical_split_grows_with_speed_and_cylindrical_mode_stays():
    """Real shaft mass: the disk's conical pair splits more and more, the cylindrical pair barely moves."""
    model = build_model(System.from_dict(disk_rotor_dict(1.0, n_el=6)))
    speeds = (0.0, 2000.0, 5000.0, 10000.0)
    split, cylindrical, backward, forward = [], [], [], []
    for rpm in speeds:
        ds = natural_modes(model, rpm, count=10)
        f_tilt, whirl_tilt, _ = pick(ds, "disk-swing")
        # the lowest disk-swing pair is the disk's conical pair (higher shaft modes may swing it too)
        assert len(f_tilt) >= 2
        f_tilt, whirl_tilt = f_tilt[:2], whirl_tilt[:2]
        if rpm > 0:
            assert list(whirl_tilt) == ["backward", "forward"]
        backward.append(f_tilt[0])
        forward.append(f_tilt[1])
        split.append(f_tilt[1] - f_tilt[0])
        f_lat, whirl_lat, _ = pick(ds, "lateral")
        cylindrical.append(f_lat[:2])
        if rpm > 0:
            assert list(whirl_lat[:2]) == ["backward", "forward"]
    split = np.array(split)
    assert split[0] < 1e-6 * forward[0]
    assert np.all(np.diff(split) > 0)
    assert np.all(np.diff(forward) > 0) and np.all(np.diff(backward) < 0)
    assert split[-1] / forward[0] > 0.3  # Jp > Jd: a strong gyroscopic effect
    cylindrical = np.array(cylindrical)
    assert np.abs(cylindrical / cylindrical[0, 0] - 1).max() < 5e-3
    # the cylindrical pair's own split (the shaft's gyroscopics only) is tiny next to the conical one
    assert (cylindrical[-1, 1] - cylindrical[-1, 0]) < 0.01 * split[-1]
