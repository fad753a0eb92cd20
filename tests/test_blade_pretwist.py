"""Pretwisted blades (model.pretwisted_blade): five fields in the untwisted axes, against independent references.

References used here
- A finite-element Timoshenko cantilever written here, independent of the assumed-mode code: two-node elements,
  nodal (u, V, W, Ψ, Χ), all linear; the shear energy on one Gauss point (reduced integration), the rest on two;
  at each Gauss point the section's tensor in the untwisted axes turned by β interpolated from the table here,
  E[I₁c² + I₂s², (I₁ - I₂)sc; ·, I₁s² + I₂c²] (and ρ times it: rotary inertia and its spin softening), the
  centrifugal tension of test_blade_taper (a 200-point Gauss rule) on V and W, the spin softening ρAΩ² on u
  and V, the Coriolis coupling 2ΩρA of u and V. Spinning, its quadratic eigenproblem is solved in state space
  by shift-invert Arnoldi (scipy's eigs); Richardson-extrapolated from n and 2n elements (error ∝ h²). It is
  itself checked untwisted: its flapwise frequencies against the transfer-matrix Timoshenko cantilever of
  test_blade.py.
- The exact solution of the uniform Timoshenko cantilever with a constant twist rate τ = dβ/dx, derived here: in
  axes turning with the section, d = R(β)p, θ = R(β)φ for the displacement and the section rotation, every
  derivative d/dx of a turned quantity becomes D = d/dx + τJ (J the quarter turn), and the equations
  κGA(Dp - φ) = q, Λ Dφ = m (Λ = diag(I₁, I₂)), Dq = -ρAω²p, E Dm = -q - ρω²Λφ have constant coefficients:
  the state (p, φ, m, q) at the tip is expm(CL) of it at the root, and the frequencies are where the clamped
  root (p = φ = 0) meets the free tip (m = q = 0), det[expm(CL)]_(m,q),(m,q) = 0 (the transformation to
  the section's own axes by which Rosard 1953 and later authors solved the twisted beam).
- Published tables of a pretwisted cantilever's frequencies against the twist (Carnegie 1959, Rosard 1953,
  Subrahmanyam, Kulkarni & Rao 1981) were not found in the stored references this change could read; the
  properties that hold without them are checked instead: a square section's frequencies do not depend on the
  twist (its tensor is I·identity at every β), a constant β gives the three-field blade of blade.py and a
  decoupled strong direction, and a twist of 90° raises the weak frequency and lowers the strong one towards
  each other (Carnegie's and Rosard's finding, the coupling's level repulsion).
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
import scipy.sparse
import scipy.sparse.linalg

from scipy.optimize import brentq

from bladerub.model.blade import blade_body, blade_model, rectangle_shear_coefficient
from bladerub.model.parts import Blade, BladeTaper, Material, StaggerTable
from bladerub.model.pretwisted_blade import TWIST_POINTS, pretwisted_blade_model

from test_blade import timoshenko_cantilever    # tests/ is on sys.path
from test_blade_taper import section, tension

STEEL = Material(density=7800.0, youngs_modulus=2.0e11, poisson_ratio=0.3)
KAPPA = rectangle_shear_coefficient(STEEL.poisson_ratio)


def make_blade(width: float, thickness: float, taper: BladeTaper | None = None, length: float = 1.0) -> Blade:
    return Blade(length=length, width=width, thickness=thickness, material=STEEL, stagger_angle_deg=0.0,
                 angle_deg=0.0, taper=taper)


# a stocky blade, width over thickness 4, twisted by 60° from root to tip
BLADE = make_blade(0.16, 0.04)
TWIST_60 = StaggerTable((0.0, 1.0), (20.0, 80.0))
# a kinked twist on a tapered blade: most of the turn in the outer half
TAPERED = make_blade(0.16, 0.05, BladeTaper((0.0, 1.0), (1.0, 0.7), (1.0, 0.5)))
TWIST_KINKED = StaggerTable((0.0, 0.5, 1.0), (10.0, 30.0, 90.0))
N_MODES = 14


def fe_matrices(blade: Blade, stagger: StaggerTable, n_el: int, speed: float, root_radius: float):
    """Sparse K(Ω), M and G of the clamped pretwisted FE cantilever, nodal DOFs (u, V, W, Ψ, Χ)."""
    E, G, rho = STEEL.youngs_modulus, STEEL.shear_modulus, STEEL.density
    nodes = np.linspace(0.0, blade.length, n_el + 1)
    g2 = np.array([-1.0, 1.0]) / np.sqrt(3.0)
    trip = {"k": [], "m": [], "g": []}
    rows, cols = [], []
    u, v, w, p, c = range(5)
    for e in range(n_el):
        a, b = nodes[e], nodes[e + 1]
        h = b - a
        xg = a + 0.5 * h * (g2 + 1.0)
        width = blade.width * (1.0 if blade.taper is None else
                               np.interp(xg / blade.length, blade.taper.span_fraction, blade.taper.width_ratio))
        area, weak = section(blade, xg)
        thick = area / width
        strong = thick * width**3 / 12.0
        beta = np.deg2rad(np.interp(xg / blade.length, stagger.span_fraction, stagger.stagger_angle_deg))
        cb, sb = np.cos(beta), np.sin(beta)
        tensor = [weak * cb**2 + strong * sb**2, (weak - strong) * sb * cb, weak * sb**2 + strong * cb**2]
        fc = tension(blade, root_radius, xg)
        k, m, gy = np.zeros((10, 10)), np.zeros((10, 10)), np.zeros((10, 10))
        for q in range(2):
            shape = np.array([1.0 - (g2[q] + 1.0) / 2.0, (g2[q] + 1.0) / 2.0])
            slope = np.array([-1.0, 1.0]) / h
            dx = 0.5 * h

            def at(field, f):
                out = np.zeros(10)
                out[[field, 5 + field]] = f
                return out
            nu, nv, nw, npsi, nchi = (at(f, shape) for f in (u, v, w, p, c))
            du, dv, dw, dpsi, dchi = (at(f, slope) for f in (u, v, w, p, c))
            k += dx * (E * area[q] * np.outer(du, du)
                       + E * (tensor[0][q] * np.outer(dpsi, dpsi) + tensor[1][q] * (np.outer(dpsi, dchi) +
                              np.outer(dchi, dpsi)) + tensor[2][q] * np.outer(dchi, dchi)))
            rotary = rho * (tensor[0][q] * np.outer(npsi, npsi) + tensor[1][q] * (np.outer(npsi, nchi) +
                            np.outer(nchi, npsi)) + tensor[2][q] * np.outer(nchi, nchi))
            translational = rho * area[q] * (np.outer(nu, nu) + np.outer(nv, nv) + np.outer(nw, nw))
            m += dx * (translational + rotary)
            k += dx * speed**2 * (fc[q] * (np.outer(dv, dv) + np.outer(dw, dw)) - rotary
                                  - rho * area[q] * (np.outer(nu, nu) + np.outer(nv, nv)))
            gy += dx * 2.0 * speed * rho * area[q] * (np.outer(nu, nv) - np.outer(nv, nu))
        mid = np.array([0.5 * (a + b)])
        area_mid, _ = section(blade, mid)
        for d, r in ((v, p), (w, c)):
            bs = np.zeros(10)
            bs[[d, 5 + d, r, 5 + r]] = [-1.0 / h, 1.0 / h, -0.5, -0.5]
            k += KAPPA * G * area_mid[0] * np.outer(bs, bs) * h
        dofs = np.arange(5 * e, 5 * e + 10)
        rows.append(np.repeat(dofs, 10)), cols.append(np.tile(dofs, 10))
        trip["k"].append(k.ravel()), trip["m"].append(m.ravel()), trip["g"].append(gy.ravel())
    n = 5 * (n_el + 1)
    free = np.arange(5, n)              # everything held at the root
    build = [scipy.sparse.csc_matrix((np.concatenate(trip[name]), (np.concatenate(rows), np.concatenate(cols))),
                                     shape=(n, n))[free][:, free] for name in ("k", "m", "g")]
    return build


def fe_frequencies(blade: Blade, stagger: StaggerTable, count: int = 4, speed: float = 0.0,
                   root_radius: float = 0.0, n_el: int = 200) -> np.ndarray:
    """The lowest ω (rad/s), Richardson-extrapolated from n_el and 2 n_el elements."""
    def solve(n):
        k, m, g = fe_matrices(blade, stagger, n, speed, root_radius)
        if speed == 0.0:
            lam = scipy.sparse.linalg.eigsh(k, k=count, M=m, sigma=0.0, which="LM", return_eigenvectors=False)
            return np.sqrt(np.sort(lam))
        size = k.shape[0]
        eye, zero = scipy.sparse.identity(size, format="csc"), scipy.sparse.csc_matrix((size, size))
        a = scipy.sparse.bmat([[zero, eye], [-k, -g]], format="csc")
        b = scipy.sparse.bmat([[eye, zero], [zero, m]], format="csc")
        lam = scipy.sparse.linalg.eigs(a, k=2 * count, M=b, sigma=0.0, which="LM", return_eigenvectors=False)
        return np.sort(np.abs(lam.imag[lam.imag > 0]))[:count]
    coarse, fine = solve(n_el), solve(2 * n_el)
    return (4.0 * fine - coarse) / 3.0


def model_frequencies(blade: Blade, stagger: StaggerTable, n_modes: int = N_MODES, count: int = 4,
                      speed: float = 0.0, root_radius: float = 0.0) -> np.ndarray:
    """The assumed-mode blade's lowest ω (rad/s) on its held root (state space, dense)."""
    m, g, k = pretwisted_blade_model(blade, stagger, n_modes, root_radius).held_root_matrices(speed)
    size = k.shape[0]
    a = np.block([[np.zeros((size, size)), np.eye(size)], [-k, -g]])
    b = scipy.linalg.block_diag(np.eye(size), m)
    lam = scipy.linalg.eigvals(a, b)
    return np.sort(np.abs(lam.imag[lam.imag > 0]))[:count]


def scale(blade: Blade) -> float:
    """√(EI₁/(ρAL⁴)) of the root section, weak direction (rad/s)."""
    area, inertia = section(blade, np.array([0.0]))
    return float(np.sqrt(STEEL.youngs_modulus * inertia[0] / (STEEL.density * area[0] * blade.length**4)))


def exact_twisted_cantilever(blade: Blade, twist_deg: float, count: int = 4) -> np.ndarray:
    """The lowest ω (rad/s) of the uniform Timoshenko cantilever twisted linearly by ``twist_deg`` root to tip, at
    rest (module docstring): the sign changes of the free tip's determinant on a grid, refined by brentq."""
    E, G, rho = STEEL.youngs_modulus, STEEL.shear_modulus, STEEL.density
    area = blade.width * blade.thickness
    lam = np.diag([blade.width * blade.thickness**3 / 12.0, blade.thickness * blade.width**3 / 12.0])
    tau = np.deg2rad(twist_deg) / blade.length
    turn, eye, zero = np.array([[0.0, -1.0], [1.0, 0.0]]), np.eye(2), np.zeros((2, 2))

    def tip_determinant(omega):
        c = np.block([[-tau * turn, eye, zero, eye / (KAPPA * G * area)],
                      [zero, -tau * turn, np.linalg.inv(lam), zero],
                      [zero, -rho * omega**2 * lam / E, -tau * turn, -eye / E],
                      [-rho * area * omega**2 * eye, zero, zero, -tau * turn]])
        return np.linalg.det(scipy.linalg.expm(c * blade.length)[4:, 4:])
    grid = np.linspace(1.0, 100.0, 2000) * scale(blade)
    values = np.array([tip_determinant(o) for o in grid])
    roots = np.nonzero(np.sign(values[:-1]) != np.sign(values[1:]))[0][:count]
    return np.array([brentq(tip_determinant, grid[i], grid[i + 1], xtol=1e-13 * grid[i]) for i in roots])


# ----------------------------------------------------------------------------- the references themselves
def test_the_fe_reference_matches_the_transfer_matrix_cantilever_untwisted():
    untwisted = StaggerTable((0.0, 1.0), (90.0, 90.0))   # weak direction axial: W, Χ
    fe = fe_frequencies(BLADE, untwisted, count=5)
    weak = timoshenko_cantilever(BLADE) * scale(BLADE)
    strong_blade = make_blade(BLADE.thickness, BLADE.width)          # the width its bending direction
    strong = timoshenko_cantilever(strong_blade, count=2) * scale(strong_blade)
    np.testing.assert_allclose(fe, np.sort(np.r_[weak, strong]), rtol=2e-6)


def test_the_exact_solution_is_the_transfer_matrix_cantilever_untwisted():
    weak = timoshenko_cantilever(BLADE) * scale(BLADE)
    strong_blade = make_blade(BLADE.thickness, BLADE.width)
    strong = timoshenko_cantilever(strong_blade, count=2) * scale(strong_blade)
    np.testing.assert_allclose(exact_twisted_cantilever(BLADE, 0.0, 5), np.sort(np.r_[weak, strong]), rtol=1e-9)   # 1.6e-10


def test_the_fe_reference_matches_the_exact_twisted_cantilever():
    np.testing.assert_allclose(fe_frequencies(BLADE, TWIST_60), exact_twisted_cantilever(BLADE, 60.0), rtol=1e-8)


# ----------------------------------------------------------------------------- the untwisted limit
@pytest.mark.parametrize("speed", [0.0, 800.0])
def test_a_constant_stagger_gives_the_three_field_blade_and_a_decoupled_strong_direction(speed):
    blade = make_blade(0.03, 0.004, length=0.2)
    n, radius, beta = 6, 0.15, np.deg2rad(35.0)
    twisted = pretwisted_blade_model(blade, StaggerTable((0.0, 1.0), (35.0, 35.0)), n, radius)
    today = blade_body(blade_model(Blade(**{**blade.__dict__, "stagger_angle_deg": 35.0}), n, radius), 0.0)
    c, s = np.cos(beta), np.sin(beta)
    eye, zero = np.eye(n), np.zeros((n, n))
    # (U, v₁, v₂, ψ₁, ψ₂) → (U, V, W, Ψ, Χ): the principal directions turned by β
    turn = np.block([[eye, zero, zero, zero, zero], [zero, c * eye, -s * eye, zero, zero],
                     [zero, s * eye, c * eye, zero, zero], [zero, zero, zero, c * eye, -s * eye],
                     [zero, zero, zero, s * eye, c * eye]])
    weak, strong = np.r_[0:2 * n, 3 * n:4 * n], np.r_[2 * n:3 * n, 4 * n:5 * n]
    m, g, k = (turn.T @ a @ turn for a in twisted.held_root_matrices(speed))
    for got, expected in ((m, today.mass_at(0.0)), (g, today.gyroscopic_at(0.0, speed)),
                          (k, today.stiffness_at(speed))):
        block = got[np.ix_(weak, weak)]
        np.testing.assert_allclose(block, expected[6:, 6:], rtol=0.0, atol=1e-14 * np.abs(block).max())
    for got in (m, k if speed == 0.0 else None):
        if got is not None:
            assert np.abs(got[np.ix_(weak, strong)]).max() < 1e-15 * np.abs(got).max()
    if speed:   # spinning, ρAΩ²V² couples the two: V = v₁cos β - v₂sin β
        assert np.abs(k[np.ix_(weak, strong)]).max() > 1e-6 * np.abs(k).max()


def test_a_square_section_does_not_feel_the_twist():
    square = make_blade(0.05, 0.05)
    np.testing.assert_allclose(model_frequencies(square, StaggerTable((0.0, 1.0), (0.0, 90.0))),
                               model_frequencies(square, StaggerTable((0.0, 1.0), (0.0, 0.0))), rtol=1e-12)


def test_the_quadrature_of_the_twist_is_converged():
    a = pretwisted_blade_model(TAPERED, TWIST_KINKED, 8, 0.1)
    from bladerub.model import pretwisted_blade
    finer = pretwisted_blade.TWIST_POINTS
    try:
        pretwisted_blade.TWIST_POINTS = 2 * TWIST_POINTS
        b = pretwisted_blade_model(TAPERED, TWIST_KINKED, 8, 0.1)
    finally:
        pretwisted_blade.TWIST_POINTS = finer
    for name in ("rotary", "bending"):
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=0.0,
                                   atol=1e-13 * np.abs(getattr(b, name)).max())


# ----------------------------------------------------------------------------- against the references
@pytest.mark.parametrize("root_deg, twist_deg", [(0.0, 30.0), (20.0, 60.0), (0.0, 90.0), (45.0, 180.0)])
def test_a_linearly_twisted_blade_at_rest_matches_the_exact_solution(root_deg, twist_deg):
    stagger = StaggerTable((0.0, 1.0), (root_deg, root_deg + twist_deg))
    np.testing.assert_allclose(model_frequencies(BLADE, stagger), exact_twisted_cantilever(BLADE, twist_deg),
                               rtol=1e-8)     # measured 1e-12 to 60°, 2.6e-9 at 180° (14 modes)


@pytest.mark.parametrize("blade, stagger", [(BLADE, TWIST_60), (TAPERED, TWIST_KINKED)], ids=["uniform", "tapered"])
def test_a_pretwisted_blade_at_rest_matches_the_fe_cantilever(blade, stagger):
    got = model_frequencies(blade, stagger)
    reference = fe_frequencies(blade, stagger)
    # measured 3.5e-9 (uniform) and 8.7e-5 (the kinked tables converge as n⁻³, test_blade_taper)
    tolerance = 1e-7 if stagger is TWIST_60 else 2e-4
    np.testing.assert_allclose(got, reference, rtol=tolerance)
    # the check discriminates: the untwisted blade at the mean stagger lies far off
    mean = StaggerTable((0.0, 1.0), (float(np.mean(stagger.stagger_angle_deg)),) * 2)
    assert np.max(np.abs(model_frequencies(blade, mean) / reference - 1.0)) > 10 * tolerance


@pytest.mark.parametrize("gamma, delta", [(3.0, 0.0), (6.0, 0.5)])
def test_a_pretwisted_blade_spinning_matches_the_fe_cantilever(gamma, delta):
    speed, radius = gamma * scale(BLADE), delta * BLADE.length
    got = model_frequencies(BLADE, TWIST_60, speed=speed, root_radius=radius)
    reference = fe_frequencies(BLADE, TWIST_60, speed=speed, root_radius=radius)
    np.testing.assert_allclose(got, reference, rtol=1e-7)         # measured 2.5e-9 and 8.8e-10
    assert got[0] > 1.1 * model_frequencies(BLADE, TWIST_60)[0]      # the stiffening is in the check


def test_twist_pulls_the_weak_and_strong_frequencies_together():
    untwisted = model_frequencies(BLADE, StaggerTable((0.0, 1.0), (0.0, 0.0)), count=2)
    twisted = model_frequencies(BLADE, StaggerTable((0.0, 1.0), (0.0, 90.0)), count=2)
    assert twisted[0] > untwisted[0] and twisted[1] < untwisted[1]


# ----------------------------------------------------------------------------- the study: a blade's modes against speed
def test_blade_modes_gives_the_fe_cantilevers_frequencies_against_speed():
    from bladerub.studies.blade_modes import blade_modes
    speeds = np.array([0.0, 3.0, 6.0]) * scale(BLADE) / (2.0 * np.pi / 60.0)
    ds = blade_modes(Blade(**{**BLADE.__dict__, "stagger_table": TWIST_60}), speeds, 0.5 * BLADE.length,
                     n_modes=N_MODES, count=4)
    assert ds.frequency_hz.dims == ("speed_rpm", "mode") and ds.frequency_hz.attrs["units"] == "Hz"
    for s, rpm in zip(ds.frequency_hz.values, speeds):
        reference = fe_frequencies(BLADE, TWIST_60, speed=rpm * 2.0 * np.pi / 60.0, root_radius=0.5 * BLADE.length)
        np.testing.assert_allclose(2.0 * np.pi * s, reference, rtol=1e-7)


def test_blade_modes_of_an_untwisted_blade_are_the_rotor_models_blade():
    from bladerub.studies.blade_modes import blade_modes
    flapwise = Blade(**{**BLADE.__dict__, "stagger_angle_deg": 90.0})
    speeds = np.array([0.0, 6.0]) * scale(BLADE) / (2.0 * np.pi / 60.0)
    every = blade_modes(flapwise, speeds, 0.5, n_modes=N_MODES, count=3 * N_MODES).frequency_hz.values
    three = every[:, :3]
    flapwise_table = Blade(**{**flapwise.__dict__, "stagger_table": StaggerTable((0.0, 1.0), (90.0, 90.0))})
    five = blade_modes(flapwise_table, speeds, 0.5, n_modes=N_MODES, count=8).frequency_hz.values
    # the five-field blade's weak (flapwise) modes among its others, the same to round-off: an eigenvalue ω² of
    # the pencil carries about ε ω_max² of it, so ω_j a relative ε (ω_max/ω_j)² (3e-9 for the first mode at rest,
    # whose two models were measured 1.4e-10 apart; 1e-11 for the third)
    for a, b, top in zip(three, five, every[:, -1]):
        assert all(np.min(np.abs(b / f - 1.0)) < np.finfo(float).eps * (top / f) ** 2 for f in a)


def test_the_blade_on_its_disk_node_held_still_is_the_blade_on_a_held_root():
    from bladerub.model.pretwisted_blade import pretwisted_blade_body
    model = pretwisted_blade_model(TAPERED, TWIST_KINKED, 6, 0.2)
    body = pretwisted_blade_body(model, 0.7)
    m, g, k = model.held_root_matrices(900.0)
    np.testing.assert_array_equal(body.mass_at(0.3)[6:, 6:], m)
    np.testing.assert_array_equal(body.gyroscopic_at(0.3, 900.0)[6:, 6:], g)
    np.testing.assert_allclose(body.stiffness_at(900.0)[6:, 6:], k, rtol=0.0, atol=1e-15 * np.abs(k).max())
