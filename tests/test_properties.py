"""Property tests: structure of the assembled matrices, Newmark energy, the rub law, over random inputs.

* Random VALID systems (the test-rig description with its geometry, materials, bearings, disks and
  blades redrawn within physical ranges): M(θ) on the free DOFs is symmetric positive definite at
  any blade angle, and K(Ω = 0) symmetric positive semi-definite, singular exactly by the rigid-body
  motions the supports leave free (the twist without a torsional restraint, the tilt about a lone
  bearing, the axial drift without axial bearing stiffness) and definite where the rotor is held.
* The average-acceleration Newmark rule (γ = 1/2, β = 1/4) conserves ½vᵀMv + ½qᵀKq of an undamped,
  unforced linear system to round-off, for random SPD M, K, random step and for a real rotor model.
* The rub normal force of Eq. (20), over random blade and casing parameters: zero for δ <= 0,
  positive, finite and increasing on the penetrations where the law holds, continuous at δ = 0 with
  slope k_c. The law's end at δ* and its smallest penetrations are tested at the end.

Examples are derandomized (the same on every run: a failure reproduces, the run time is fixed);
set BLADERUB_FUZZ_RANDOM=1 to draw fresh ones.
"""

from __future__ import annotations

import copy
import math
import os
import tomllib

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, event, given, settings
from hypothesis import strategies as st

from bladerub.store import presets
from bladerub.model.assembly import build_model, node_dofs
from bladerub.model.system import System
from bladerub.solvers.timestep.newmark import MatrixSystem, initial_state, integrate
from bladerub.contact.law import RubLaw, law_limit, normal_force
from bladerub.model.shaft import TZ

BASE = tomllib.loads(presets.read_text("test-rig")[0])
EPS = np.finfo(float).eps


pytestmark = pytest.mark.slow   # symbolic derivations, property tests and fuzzing: left out of `make test-fast`


def prop_settings(n: int) -> settings:
    return settings(max_examples=n, deadline=None, database=None,
                    derandomize=not os.environ.get("BLADERUB_FUZZ_RANDOM"),
                    suppress_health_check=[HealthCheck.too_slow])


def log_uniform(lo: float, hi: float):
    return st.floats(math.log10(lo), math.log10(hi)).map(lambda x: 10.0**x)


# ----------------------------------------------------------------------------- random valid systems
@st.composite
def systems(draw):
    """A valid system: the preset's dict with every physical quantity redrawn; (System, rigid-body count)."""
    d = copy.deepcopy(BASE)
    d.pop("output_node")  # the preset's measuring point need not exist on a redrawn shaft
    n_el = draw(st.integers(3, 10))
    outer = draw(st.lists(st.floats(0.02, 0.1), min_size=n_el, max_size=n_el))
    hollow = draw(st.lists(st.one_of(st.just(0.0), st.floats(0.1, 0.8)), min_size=n_el, max_size=n_el))
    d["shaft"] = {"material": "steel",
                  "element_lengths": draw(st.lists(st.floats(0.02, 0.2), min_size=n_el, max_size=n_el)),
                  "outer_diameters": outer, "inner_diameters": [h * o for h, o in zip(hollow, outer)]}
    material = st.fixed_dictionaries({"density": st.floats(2000.0, 9000.0), "youngs_modulus": log_uniform(5e10, 4e11),
                                      "poisson_ratio": st.floats(0.2, 0.4)})
    d["materials"] = {"steel": draw(material), "alloy": draw(material)}
    n_nodes = n_el + 1
    node = st.integers(1, n_nodes)

    # one or two bearings (distinct nodes); kX, kY > 0, kZ possibly 0 at all of them
    bearing_nodes = draw(st.lists(node, min_size=1, max_size=2, unique=True))
    axial = draw(st.booleans())
    d["bearings"] = [{"node": b, "kx": draw(log_uniform(1e5, 1e9)), "ky": draw(log_uniform(1e5, 1e9)),
                      "kz": draw(log_uniform(1e5, 1e9)) if axial else 0.0,
                      "cx": draw(st.floats(0.0, 5000.0)), "cy": draw(st.floats(0.0, 5000.0)),
                      "cz": draw(st.floats(0.0, 5000.0))} for b in bearing_nodes]

    restraint = draw(st.sampled_from(["none", "rigid", "spring"]))
    d.pop("torsional_restraint")
    if restraint == "rigid":
        d["torsional_restraint"] = {"node": draw(node)}
    elif restraint == "spring":
        d["torsional_restraint"] = {"node": draw(node), "stiffness": draw(log_uniform(1e2, 1e6))}

    disks = []
    for _ in range(draw(st.integers(1, 2))):
        mass, radius = draw(st.floats(0.5, 30.0)), draw(st.floats(0.03, 0.15))
        polar = 0.5 * mass * radius**2 * draw(st.floats(0.5, 1.5))  # about that of a uniform disk
        disks.append({"node": draw(node), "mass": mass, "polar_inertia": polar,
                      "diametral_inertia": 0.5 * polar * draw(st.floats(0.5, 1.5)), "radius": radius,
                      "eccentricity": draw(st.floats(0.0, 2e-3)),
                      "eccentricity_phase_deg": draw(st.floats(-180.0, 180.0))})
    d["disks"] = disks

    count = draw(st.integers(0, 8))
    length = draw(st.floats(0.03, 0.15))
    d["blades"] = {"count": count, "disk": draw(st.integers(1, len(disks))), "length": length,
                   "width": draw(st.floats(0.003, 0.05)), "thickness": draw(st.floats(0.001, 0.01)),
                   "material": draw(st.sampled_from(["steel", "alloy"])), "n_modes": draw(st.integers(2, 6)),
                   "stagger_angle_deg": draw(st.floats(-60.0, 60.0))}
    longest = length
    if count and draw(st.booleans()):  # one irregular blade: other length and section, moved on the disk
        other = draw(st.floats(0.03, 0.15))
        d["blades"]["overrides"] = [{"blade": draw(st.integers(1, count)), "length": other,
                                     "thickness": draw(st.floats(0.001, 0.01)), "angle_deg": draw(st.floats(0, 360))}]
        longest = max(length, other)
    d["casing"]["radius"] = disks[d["blades"]["disk"] - 1]["radius"] + longest + draw(st.floats(5e-4, 1e-2))
    d["damping"] = {"xi1": draw(st.floats(0.0, 0.1)), "xi2": draw(st.floats(0.0, 0.1))}

    # the rigid-body motions the supports leave free: the twist, the two tilts about a lone bearing,
    # the axial drift without axial bearing stiffness
    rigid = (restraint == "none") + 2 * (len(bearing_nodes) == 1) + (not axial)
    return System.from_dict(d), rigid


def jacobi_scaled(a: np.ndarray) -> np.ndarray:
    """D^-1/2 A D^-1/2, D = diag(A): the same definiteness (a congruence), with unit diagonal.

    The physical scales of the DOFs (metres and radians, a 14 kg disk and a blade's rotary inertia of
    1e-11 kg m²) spread the raw eigenvalues over 12 decades; scaled, the spectrum of a healthy matrix
    sits in (0, n] and round-off is eps-sized, so 'zero' and 'positive' can be told apart.
    """
    d = np.diag(a)
    assert np.all(d > 0), "a diagonal entry <= 0: not positive definite on that DOF"
    s = 1.0 / np.sqrt(d)
    return a * s[:, None] * s[None, :]


def assert_symmetric(a: np.ndarray) -> None:
    assert np.abs(a - a.T).max() <= 1e-12 * np.abs(a).max()


@prop_settings(250)
@given(case=systems(), thetas=st.lists(st.floats(-10.0, 10.0), min_size=2, max_size=2))
def test_mass_spd_and_stiffness_psd_with_the_expected_rigid_modes(case, thetas):
    system, rigid = case
    event(f"rigid-body modes: {rigid}")  # coverage of the support cases, in --hypothesis-show-statistics
    model = build_model(system)
    n = model.n_dof
    for theta in thetas:  # the blade angle moves the blades' inertia between the disk DOFs
        m = model.mass(theta)
        assert_symmetric(m)
        ms = jacobi_scaled(m)
        np.linalg.cholesky(ms)  # raises LinAlgError unless positive definite
        # measured over 1500 random systems: >= 0.026; 1e-6 leaves room and still tells a near-singular M
        assert np.linalg.eigvalsh(ms).min() > 1e-6

    k = model.stiffness(0.0)
    assert_symmetric(k)
    lam = np.linalg.eigvalsh(jacobi_scaled(k))
    # eigenvalues of a symmetric matrix are computed to within ~n eps ||A||; 100x that is 'zero'
    zero = 100 * n * EPS * np.abs(lam).max()
    assert lam.min() >= -zero  # positive semi-definite
    assert np.sum(np.abs(lam) <= zero) == rigid  # singular by exactly the free rigid-body motions ...
    # ... and clearly positive on everything else (measured over 1500 random systems: >= 2000x 'zero')
    assert lam[rigid] > 10 * zero
    # the modal analyses' rule (model.assembly.rigid_body_limit) finds the same rigid-body motions
    assert model.rigid_body_shapes.shape[1] == rigid
    if system.torsional_restraint is None:
        # the free motion is the rigid twist: every shaft node turns alike, no blade deforms
        twist = np.zeros(len(model.dofs_full))
        twist[[node_dofs(i)[TZ] for i in range(1, system.shaft.n_nodes + 1)]] = 1.0
        r = twist[model.free]
        assert np.linalg.norm(k @ r) <= 1e-12 * np.abs(k).max() * np.linalg.norm(r)


# ----------------------------------------------------------------------------- Newmark energy
class Undamped(MatrixSystem):
    """M q'' + K q = 0: no damping, no force, no contact."""

    def __init__(self, m, k):
        self.m, self.k, self.n_dof = m, k, m.shape[0]
        self._zero_matrix, self._zero = np.zeros_like(m), np.zeros(self.n_dof)

    def matrices(self, t):
        return self.m, self._zero_matrix, self.k

    def force(self, t):
        return self._zero

    def contact_force(self, t, q, v):
        return self._zero


def energy_drift(m, k, q0, v0, dt, n_steps) -> float:
    """Largest |E_n / E_0 - 1| over the run, E = ½vᵀMv + ½qᵀKq."""
    system = Undamped(m, k)
    e0 = 0.5 * v0 @ m @ v0 + 0.5 * q0 @ k @ q0
    energies = []
    integrate(system, initial_state(system, 0.0, q0, v0), dt, n_steps, gamma=0.5, beta=0.25,
              on_step=lambda s: energies.append(0.5 * s.v @ m @ s.v + 0.5 * s.q @ k @ s.q))
    assert len(energies) == n_steps
    return float(np.abs(np.array(energies) / e0 - 1.0).max())


def random_spd(rng, n, log_lo, log_hi):
    """Q diag(λ) Qᵀ, Q a random rotation, λ log-uniform: SPD with a chosen spread of scales."""
    q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    return (q * 10.0 ** rng.uniform(log_lo, log_hi, n)) @ q.T


@prop_settings(80)
@given(n=st.integers(1, 12), seed=st.integers(0, 2**32 - 1), steps_per_period=log_uniform(0.1, 100.0))
def test_average_acceleration_conserves_energy_of_random_undamped_systems(n, seed, steps_per_period):
    rng = np.random.default_rng(seed)
    m = random_spd(rng, n, -2.0, 2.0)   # condition numbers up to 1e4 ...
    m = 0.5 * (m + m.T)
    k = random_spd(rng, n, -2.0, 4.0)   # ... and 1e6
    k = 0.5 * (k + k.T)
    omega_max = math.sqrt(np.linalg.eigvals(np.linalg.solve(m, k)).real.max())
    # from 10 periods of the fastest mode per step to 100 steps per period: the rule is unconditionally
    # stable and conserves this energy exactly in exact arithmetic, whatever the step
    dt = 2 * math.pi / omega_max / steps_per_period
    drift = energy_drift(m, k, rng.standard_normal(n), rng.standard_normal(n), dt, 400)
    assert drift < 1e-10


@pytest.mark.parametrize("restraint", ["held twist", "free twist"])
def test_average_acceleration_conserves_energy_of_a_rotor_model(restraint):
    """The test rig at rest, damping dropped: 137 DOFs (138, twist free), mass eigenvalues over 12 decades."""
    d = copy.deepcopy(BASE)
    if restraint == "free twist":  # K singular: the rigid twist drifts, its kinetic energy must keep
        del d["torsional_restraint"]
    model = build_model(System.from_dict(d))
    m, k = model.mass(0.0), model.stiffness(0.0)
    rng = np.random.default_rng(7)
    q0, v0 = 1e-5 * rng.standard_normal(model.n_dof), 1e-3 * rng.standard_normal(model.n_dof)
    # the simulator's step, 4e-5 s, is 13 times the period of the stiffest mode (3.1e-6 s)
    assert energy_drift(m, k, q0, v0, 4e-5, 500) < 1e-10


def test_energy_check_can_fail():
    """A control: γ = 0.6 damps numerically, and the same measure sees it."""
    m, k = np.diag([2.0, 1.0]), np.array([[3000.0, -1000.0], [-1000.0, 1000.0]])
    system = Undamped(m, k)
    state = initial_state(system, 0.0, np.array([0.01, 0.0]), np.array([0.0, 0.3]))
    end = integrate(system, state, 3e-3, 200, gamma=0.6, beta=0.3025)
    energy = lambda s: 0.5 * s.v @ m @ s.v + 0.5 * s.q @ k @ s.q  # noqa: E731
    assert abs(energy(end) / energy(state) - 1) > 1e-3


# ----------------------------------------------------------------------------- the rub law, Eq. (20)
@st.composite
def rub_laws(draw):
    """A blade of a real material and section against a casing; the friction range config.py accepts."""
    length = draw(st.floats(0.03, 0.3))
    width, thickness = draw(st.floats(0.003, 0.05)), draw(st.floats(0.001, 0.012))
    youngs, density = draw(st.floats(7e10, 2.2e11)), draw(st.floats(2700.0, 8900.0))
    return RubLaw(length=length, root_radius=draw(st.floats(0.03, 0.5)),
                  bending_stiffness=youngs * width * thickness**3 / 12, mass_per_length=density * width * thickness,
                  casing_stiffness=draw(log_uniform(1e5, 1e8)),
                  friction=draw(st.one_of(st.just(0.0), st.floats(0.0, 2.0))))


speeds = st.floats(0.0, 1500.0)  # rad/s, to about 14000 rev/min


def law_scales(law: RubLaw, speed: float) -> tuple[float, float]:
    """(δ_lin, δ*) of Eq. (20): where it leaves k_c δ, and where its denominator vanishes.

    With α = (R_d + L)/L, g1 = (3EI/L³ + ρAΩ²(81L/280 + 3R_d/8))/k_c and d = δ/L, the law expands as
    F = k_c δ (1 - 0.6 μ² d/g1² + O(d²/(α g1)²)), so it is linear for δ << δ_lin = L min(α g1, g1²/0.6μ²);
    its denominator 20 g1 - 10 d/α + 6 α μ² vanishes at δ* = L α (2 g1 + 0.6 α μ²).
    """
    L, mu = law.length, law.friction
    alpha = (law.root_radius + L) / L
    g1 = (3 * law.bending_stiffness / L**3
          + law.mass_per_length * speed**2 * (81 / 280 * L + 3 / 8 * law.root_radius)) / law.casing_stiffness
    friction_term = 0.6 * mu**2  # 0 also where a tiny μ underflows
    linear = L * min(alpha * g1, g1**2 / friction_term if friction_term > 0 else math.inf)
    return linear, L * alpha * (2 * g1 + 0.6 * alpha * mu**2)


@prop_settings(300)
@given(law=rub_laws(), speed=speeds,
       delta=st.one_of(st.floats(max_value=0.0), st.sampled_from([0.0, -0.0, -5e-324, -math.inf])))
def test_rub_force_is_zero_without_penetration(law, speed, delta):
    assert normal_force(delta, law, speed) == 0.0
    assert np.all(normal_force(np.array([delta, -1e-3]), law, speed) == 0.0)


@prop_settings(300)
@given(law=rub_laws(), speed=speeds, s=st.floats(-12.0, math.log10(0.99)), ratio=st.floats(1.01, 100.0))
def test_rub_force_is_positive_finite_and_increasing_where_the_law_holds(law, speed, s, ratio):
    """On 1e-12 δ* <= δ <= 0.99 δ*: below, a picometre-scale penetration; above, the law's end (tested below)."""
    _, pole = law_scales(law, speed)
    delta = pole * 10.0**s
    assume(delta * ratio <= 0.99 * pole)
    f1, f2 = normal_force(np.array([delta, delta * ratio]), law, speed)
    assert np.isfinite(f1) and f1 > 0.0
    assert f2 > f1  # more penetration, more force


@prop_settings(300)
@given(law=rub_laws(), speed=speeds)
def test_rub_force_is_continuous_at_zero_with_the_casing_stiffness_as_slope(law, speed):
    linear, _ = law_scales(law, speed)
    assert normal_force(0.0, law, speed) == 0.0
    for k in (3, 4, 5):
        eps = linear * 10.0**-k
        f = float(normal_force(eps, law, speed))
        # F(ε)/(k_c ε) -> 1 at first order in ε/δ_lin (coefficient <= 1, see law_scales); twice that as margin.
        # Hence also F(ε) -> 0 = F(0): continuity.
        assert abs(f / (law.casing_stiffness * eps) - 1.0) <= 2 * 10.0**-k


def test_rub_scales_are_those_of_the_law():
    """A control on law_scales, which the tests above rely on: the force does blow up at δ*."""
    law = RubLaw(length=0.122, root_radius=0.1, bending_stiffness=2e11 * 0.00475 * 0.006654**3 / 12,
                 mass_per_length=7800 * 0.00475 * 0.006654, casing_stiffness=3e6, friction=0.2)
    _, pole = law_scales(law, 103.3)
    assert law_limit(law, 103.3) == pytest.approx(pole, rel=1e-12)   # the package's δ*, derived apart
    f = normal_force(np.array([0.5, 0.999, 0.99999]) * pole, law, 103.3)
    assert f[0] > 0 and f[2] > 10 * f[1] > 100 * f[0]


# Eq. (20) outside the range tested above: its end at δ*, and the smallest penetrations
RIG_BLADE = dict(length=0.122, root_radius=0.1, bending_stiffness=2e11 * 0.00475 * 0.006654**3 / 12,
                 mass_per_length=7800 * 0.00475 * 0.006654)


def test_rub_force_beyond_the_law_is_infinite_never_negative():
    # the rig's blade against a casing as stiff as the rig's casing in Y, frictionless: δ* is 0.24 mm,
    # where Eq. (20) ends; beyond it the law gives no finite force, and says so with +inf
    law = RubLaw(**RIG_BLADE, casing_stiffness=7e7, friction=0.0)
    limit = law_limit(law, 0.0)
    assert limit == pytest.approx(0.24e-3, rel=0.05)
    f = normal_force(np.array([0.5 * limit, 0.99 * limit, 1.01 * limit, 2e-3]), law, 0.0)
    assert np.all(f >= 0.0)
    assert np.isfinite(f[:2]).all() and f[1] > 10 * f[0] and np.isinf(f[2:]).all()


def test_rub_force_keeps_its_slope_down_to_the_smallest_penetrations():
    # Eq. (20) as printed is a difference of nearly equal terms at δ → 0; the conjugate form is not
    law = RubLaw(**RIG_BLADE, casing_stiffness=3e6, friction=0.2)
    delta = np.array([1e-16, 1e-18, 1e-20, 1e-30])
    np.testing.assert_allclose(normal_force(delta, law, 100.0) / delta, law.casing_stiffness, rtol=1e-3)


def test_rub_force_non_negative_at_the_smallest_penetrations():
    # found by random search against the printed form: -1.9e-11 N for a penetration of 2.8e-20 m
    other = RubLaw(length=0.1697142277133308, root_radius=0.17189677151946106, bending_stiffness=4447.521127214387,
                   mass_per_length=1.009746270333667, casing_stiffness=4857977.65957361, friction=0.9634728813356765)
    assert normal_force(2.821918030057901e-20, other, 1770.5607929812745) > 0.0
