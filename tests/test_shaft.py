"""The Timoshenko shaft element against closed-form results.

Everything here is checked against formulas written out in this file: the closed-form element
matrices of a Timoshenko beam (Przemieniecki; the paper's Appendix 4), the Euler-Bernoulli and
Timoshenko frequencies of uniform beams, the rod and torsion frequencies, and the whirl
frequencies of a spinning simply supported Timoshenko shaft. Boundary conditions are imposed by
removing DOFs from the assembled matrices of :func:`bladerub.model.shaft.shaft_matrices`.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
import scipy.optimize

from bladerub.model.parts import Material, Shaft
from bladerub.solvers.modal.eigen import natural_frequency_hz as frequency_hz, quadratic_eigenproblem
from bladerub.model.shaft import DOF_PER_NODE, cowper_shear_coefficient, element_matrices, shaft_matrices

E = 2.0e11
NU = 0.3
RHO = 7800.0
G = E / (2.0 * (1.0 + NU))
STEEL = Material(density=RHO, youngs_modulus=E, poisson_ratio=NU)

# element-local DOF order: node a (X, Y, Z, θX, θY, θZ), node b (same)
XZ_PLANE = [0, 4, 6, 10]  # (X_a, θY_a, X_b, θY_b): θY = dX/dZ, so (w, ψ) = (X, θY)
YZ_PLANE = [1, 3, 7, 9]   # (Y_a, θX_a, Y_b, θX_b): θX = -dY/dZ, so (w, ψ) = (Y, -θX)
FLIP = np.diag([1.0, -1.0, 1.0, -1.0])  # (Y, θX) -> (w, ψ) of the YZ plane
AXIAL = [2, 8]
TWIST = [5, 11]


# ----------------------------------------------------------------------------- closed forms
def section(do: float, di: float = 0.0):
    area = np.pi * (do**2 - di**2) / 4.0
    inertia = np.pi * (do**4 - di**4) / 64.0
    kappa = cowper_shear_coefficient(di, do, NU)
    return area, inertia, kappa


def shear_parameter(length, do, di=0.0):
    area, inertia, kappa = section(do, di)
    return 12.0 * E * inertia / (kappa * G * area * length**2)


def closed_form_bending_stiffness(length, inertia, phi):
    """Timoshenko element stiffness on (w_a, ψ_a, w_b, ψ_b) with h, i, j, k of Appendix 4."""
    l = length
    h = 12.0 * E * inertia / (l**3 * (1.0 + phi))
    i = 6.0 * E * inertia / (l**2 * (1.0 + phi))
    j = (4.0 + phi) * E * inertia / (l * (1.0 + phi))
    k = (2.0 - phi) * E * inertia / (l * (1.0 + phi))
    return np.array([[h, i, -h, i],
                     [i, j, -i, k],
                     [-h, -i, h, -i],
                     [i, k, -i, j]])


def closed_form_bending_mass(length, area, inertia, phi):
    """Translational and rotary-inertia parts of the consistent Timoshenko mass on (w_a, ψ_a, w_b, ψ_b)."""
    l = length
    c = RHO * area * l / (1.0 + phi) ** 2
    m1 = 13 / 35 + 7 / 10 * phi + 1 / 3 * phi**2
    m2 = (11 / 210 + 11 / 120 * phi + 1 / 24 * phi**2) * l
    m3 = 9 / 70 + 3 / 10 * phi + 1 / 6 * phi**2
    m4 = (13 / 420 + 3 / 40 * phi + 1 / 24 * phi**2) * l
    m5 = (1 / 105 + 1 / 60 * phi + 1 / 120 * phi**2) * l**2
    m6 = (1 / 140 + 1 / 60 * phi + 1 / 120 * phi**2) * l**2
    translational = c * np.array([[m1, m2, m3, -m4],
                                  [m2, m5, m4, -m6],
                                  [m3, m4, m1, -m2],
                                  [-m4, -m6, -m2, m5]])
    rg2 = inertia / area / l**2  # (r_g / l)²
    r1 = 6 / 5
    r2 = (1 / 10 - 1 / 2 * phi) * l
    r3 = (2 / 15 + 1 / 6 * phi + 1 / 3 * phi**2) * l**2
    r4 = (-1 / 30 - 1 / 6 * phi + 1 / 6 * phi**2) * l**2
    rotary = c * rg2 * np.array([[r1, r2, -r1, r2],
                                 [r2, r3, -r2, r4],
                                 [-r1, -r2, r1, -r2],
                                 [r2, r4, -r2, r3]])
    return translational, rotary


def paper_mass_coefficients(length, area, inertia, phi):
    """a, b, c, d, f, g of Appendix 4 (translational + rotary), as the paper writes them."""
    l = length
    rg2 = inertia / area / l**2
    den = (1.0 + phi) ** 2
    a = (13 / 35 + 7 / 10 * phi + 1 / 3 * phi**2 + 6 / 5 * rg2) / den
    b = (9 / 70 + 3 / 10 * phi + 1 / 6 * phi**2 - 6 / 5 * rg2) / den
    c = (11 / 210 + 11 / 120 * phi + 1 / 24 * phi**2 + (1 / 10 - 1 / 2 * phi) * rg2) * l / den
    d = (13 / 420 + 3 / 40 * phi + 1 / 24 * phi**2 - (1 / 10 - 1 / 2 * phi) * rg2) * l / den
    f = (1 / 140 + 1 / 60 * phi + 1 / 120 * phi**2 + (1 / 30 + 1 / 6 * phi - 1 / 6 * phi**2) * rg2) * l**2 / den
    g = (1 / 105 + 1 / 60 * phi + 1 / 120 * phi**2 + (2 / 15 + 1 / 6 * phi + 1 / 3 * phi**2) * rg2) * l**2 / den
    return a, b, c, d, f, g


def closed_form_element(length, do, di=0.0):
    """The whole 12×12 (M, K, G1) of a Timoshenko shaft element, written from the closed forms."""
    area, inertia, kappa = section(do, di)
    polar = 2.0 * inertia
    phi = shear_parameter(length, do, di)
    kb = closed_form_bending_stiffness(length, inertia, phi)
    mt, mr = closed_form_bending_mass(length, area, inertia, phi)
    mb = mt + mr
    m = np.zeros((12, 12))
    k = np.zeros((12, 12))
    g = np.zeros((12, 12))
    m[np.ix_(XZ_PLANE, XZ_PLANE)] = mb
    k[np.ix_(XZ_PLANE, XZ_PLANE)] = kb
    m[np.ix_(YZ_PLANE, YZ_PLANE)] = FLIP @ mb @ FLIP
    k[np.ix_(YZ_PLANE, YZ_PLANE)] = FLIP @ kb @ FLIP
    bar = np.array([[1.0, -1.0], [-1.0, 1.0]])
    lumped_pair = np.array([[2.0, 1.0], [1.0, 2.0]]) / 6.0
    k[np.ix_(AXIAL, AXIAL)] = E * area / length * bar
    m[np.ix_(AXIAL, AXIAL)] = RHO * area * length * lumped_pair
    k[np.ix_(TWIST, TWIST)] = G * polar / length * bar
    m[np.ix_(TWIST, TWIST)] = RHO * polar * length * lumped_pair
    # gyroscopic: T ⊃ -Ω ρ I_p θX θ̇Y per unit length, so the θX rows carry +Ω ρ I_p ∫N_θXᵀ N_θY;
    # ρ I_p ∫ψψᵀ = 2 × (rotary part of the mass) because I_p = 2I, and θX = -ψ_YZ.
    g[np.ix_(YZ_PLANE, XZ_PLANE)] = -2.0 * FLIP @ mr
    g[np.ix_(XZ_PLANE, YZ_PLANE)] = 2.0 * mr @ FLIP
    return m, k, g


def element(length, do, di=0.0):
    return element_matrices(length, do, di, RHO, E, G, NU)


def uniform_shaft(length, n_elements, do, di=0.0):
    return Shaft(element_lengths=(length / n_elements,) * n_elements, outer_diameters=(do,) * n_elements,
                 inner_diameters=(di,) * n_elements, material=STEEL)


def node_dof(node: int, component: int) -> int:
    """Global index of a DOF; nodes counted from 0 here."""
    return DOF_PER_NODE * node + component


def plane_problem(shaft: Shaft, components, removed):
    """Assembled M, K on the chosen components of every node, less the (node, component) pairs removed."""
    m, k, _ = shaft_matrices(shaft)
    keep = [node_dof(n, c) for n in range(shaft.n_nodes) for c in components if (n, c) not in removed]
    return m[np.ix_(keep, keep)], k[np.ix_(keep, keep)]


def undamped_hz(m, k, count):
    w2 = scipy.linalg.eigh(k, m, eigvals_only=True)
    return np.sqrt(np.clip(w2, 0.0, None))[:count] / (2.0 * np.pi)


def euler_bernoulli_pinned_hz(n, length, do, di=0.0):
    area, inertia, _ = section(do, di)
    return (n * np.pi / length) ** 2 * np.sqrt(E * inertia / (RHO * area)) / (2.0 * np.pi)


def timoshenko_pinned_hz(n, length, do, di=0.0):
    """Lower root of the simply supported Timoshenko frequency equation for w = sin(kz), ψ = cos(kz).

    ρA ω² W = κGA k (kW - Ψ) and ρI ω² Ψ = EI k² Ψ - κGA (kW - Ψ) give
    (κGA k² - ρA ω²)(EI k² + κGA - ρI ω²) - (κGA k)² = 0, a quadratic in ω².
    """
    area, inertia, kappa = section(do, di)
    a, k = kappa * G * area, n * np.pi / length
    c2 = RHO * area * RHO * inertia
    c1 = -(RHO * area * (E * inertia * k**2 + a) + a * RHO * inertia * k**2)
    c0 = a * E * inertia * k**4
    w2 = (-c1 - np.sqrt(c1**2 - 4 * c2 * c0)) / (2 * c2)
    return np.sqrt(w2) / (2.0 * np.pi)


def spinning_pinned_hz(n, length, do, speed, direction):
    """Whirl frequency of a spinning simply supported Timoshenko shaft (mode n), +1 forward, -1 backward.

    A circular whirl X + iY = W sin(kz) e^{±iωt}, θY + ... adds ∓Ω ρ I_p ω to the rotary-inertia term:
    (κGA k² - ρA ω²)(EI k² + κGA - ρI ω² + s Ω ρ I_p ω) - (κGA k)² = 0 with s = +1 forward.
    The lowest positive root is the first (bending) branch.
    """
    area, inertia, kappa = section(do)
    a, k = kappa * G * area, n * np.pi / length
    P, R, Q = RHO * area, RHO * inertia, RHO * 2.0 * inertia
    s = float(direction)
    coeffs = [P * R, -s * P * speed * Q, -P * (E * inertia * k**2 + a) - a * R * k**2,
              a * k**2 * s * speed * Q, a * E * inertia * k**4]
    roots = np.roots(coeffs)
    real = roots[(np.abs(roots.imag) < 1e-9 * np.abs(roots)) & (roots.real > 0)].real
    return real.min() / (2.0 * np.pi)


# ----------------------------------------------------------------------------- element matrices
def test_cowper_shear_coefficient_limits():
    assert cowper_shear_coefficient(0.0, 1.0, NU) == pytest.approx(6 * (1 + NU) / (7 + 6 * NU), rel=1e-14)
    # thin-walled tube: 2(1+ν)/(4+3ν)
    assert cowper_shear_coefficient(0.99999, 1.0, NU) == pytest.approx(2 * (1 + NU) / (4 + 3 * NU), rel=1e-4)


@pytest.mark.parametrize("length, do, di", [(0.1, 0.05, 0.0),     # the rig's element: φ ≈ 0.19
                                            (0.02, 0.06, 0.0),    # very stocky: φ ≈ 20
                                            (0.3, 0.08, 0.05),    # hollow
                                            (1.0, 0.01, 0.0)])    # slender: φ ≈ 2e-4
def test_element_matrices_match_closed_form(length, do, di):
    m, k, g = element(length, do, di)
    mc, kc, gc = closed_form_element(length, do, di)
    np.testing.assert_allclose(k, kc, rtol=0, atol=1e-11 * np.abs(kc).max())
    np.testing.assert_allclose(m, mc, rtol=0, atol=1e-11 * np.abs(mc).max())
    np.testing.assert_allclose(g, gc, rtol=0, atol=1e-11 * np.abs(gc).max())


def test_mass_matches_paper_appendix4_coefficients():
    """The X-θY block of M/(ρAl) is [[a, c, b, -d], [c, g, d, -f], [b, d, a, -c], [-d, -f, -c, g]]."""
    length, do = 0.05, 0.05
    area, inertia, _ = section(do)
    phi = shear_parameter(length, do)
    assert phi > 0.5  # a shear-dominated element, so the φ terms matter
    a, b, c, d, f, g = paper_mass_coefficients(length, area, inertia, phi)
    expected = np.array([[a, c, b, -d], [c, g, d, -f], [b, d, a, -c], [-d, -f, -c, g]])
    m, _, _ = element(length, do)
    block = m[np.ix_(XZ_PLANE, XZ_PLANE)] / (RHO * area * length)
    np.testing.assert_allclose(block, expected, rtol=1e-12, atol=1e-15)
    # the Y-θX plane has the same block with the rotation sign flipped (θX = -dY/dZ)
    block_y = m[np.ix_(YZ_PLANE, YZ_PLANE)] / (RHO * area * length)
    np.testing.assert_allclose(block_y, FLIP @ expected @ FLIP, rtol=1e-12, atol=1e-15)
    assert block_y[0, 1] == pytest.approx(-c)


def test_sign_convention_of_rotations():
    """θY = dX/dZ and θX = -dY/dZ: a rigid rotation of the element costs no strain energy."""
    length, do = 0.2, 0.05
    _, k, _ = element(length, do)
    a = 1e-3
    tilt_about_y = np.zeros(12)  # X = a z, θY = a
    tilt_about_y[[4, 10]] = a
    tilt_about_y[6] = a * length
    tilt_about_x = np.zeros(12)  # Y = -a z, θX = a
    tilt_about_x[[3, 9]] = a
    tilt_about_x[7] = -a * length
    for q in (tilt_about_y, tilt_about_x):
        np.testing.assert_allclose(k @ q, 0.0, atol=1e-12 * np.abs(k).max() * a)
    wrong = tilt_about_x.copy()
    wrong[7] = a * length  # Y = +a z with θX = +a is a shear deformation, not a rigid motion
    assert wrong @ k @ wrong > 1e-3 * np.abs(k).max() * a**2


def test_element_matrix_properties():
    m, k, g = element(0.1, 0.05, 0.01)
    np.testing.assert_allclose(m, m.T, atol=0)
    np.testing.assert_allclose(k, k.T, atol=1e-9 * np.abs(k).max())
    np.testing.assert_allclose(g, -g.T, atol=0)
    assert np.abs(g).max() > 0
    assert np.linalg.eigvalsh(m).min() > 0
    # six rigid-body motions: K has exactly six zero eigenvalues
    ev = np.linalg.eigvalsh(k)
    assert np.sum(np.abs(ev) < 1e-9 * ev.max()) == 6
    # the translational mass sums to ρAl in each direction
    area = np.pi * (0.05**2 - 0.01**2) / 4
    for comp in (0, 1, 2):
        idx = [comp, 6 + comp]
        assert m[np.ix_(idx, idx)].sum() == pytest.approx(RHO * area * 0.1, rel=1e-12)


def test_shaft_matrices_assemble_elements():
    lengths, outer, inner = (0.1, 0.25, 0.05), (0.05, 0.04, 0.06), (0.0, 0.01, 0.02)
    shaft = Shaft(lengths, outer, inner, STEEL)
    m, k, g = shaft_matrices(shaft)
    assert m.shape == (24, 24)
    mc, kc, gc = np.zeros((24, 24)), np.zeros((24, 24)), np.zeros((24, 24))
    for e, (l, do, di) in enumerate(zip(lengths, outer, inner)):
        me, ke, ge = closed_form_element(l, do, di)
        sl = slice(6 * e, 6 * e + 12)
        mc[sl, sl] += me
        kc[sl, sl] += ke
        gc[sl, sl] += ge
    np.testing.assert_allclose(m, mc, atol=1e-11 * np.abs(mc).max())
    np.testing.assert_allclose(k, kc, atol=1e-11 * np.abs(kc).max())
    np.testing.assert_allclose(g, gc, atol=1e-11 * np.abs(gc).max())
    np.testing.assert_allclose(g, -g.T, atol=0)


# ----------------------------------------------------------------------------- bending frequencies
def pinned_pinned(shaft: Shaft, plane=(0, 4)):
    last = shaft.n_nodes - 1
    w = plane[0]
    return plane_problem(shaft, plane, {(0, w), (last, w)})


@pytest.mark.parametrize("plane", [(0, 4), (1, 3)], ids=["X-thetaY", "Y-thetaX"])
def test_pinned_pinned_slender_matches_euler_bernoulli(plane):
    length, do = 2.0, 0.01  # L/d = 200
    n_modes = 3
    exact = np.array([euler_bernoulli_pinned_hz(n, length, do) for n in range(1, n_modes + 1)])
    previous = None
    errors = []
    for n_el in (4, 8, 16, 32):
        f = undamped_hz(*pinned_pinned(uniform_shaft(length, n_el, do), plane), n_modes)
        errors.append(np.abs(f / exact - 1.0))
        if previous is not None:
            assert np.all(f <= previous * (1 + 1e-12))  # Ritz: refinement lowers every frequency
        previous = f
    errors = np.array(errors)
    assert errors[0, 2] > 1e-3  # the coarse mesh is visibly off for mode 3 ...
    assert np.all(errors[-1] < 1e-3)  # ... and the fine mesh is within 0.1 % of Euler-Bernoulli
    assert errors[-1, 0] < 1e-4


@pytest.mark.parametrize("length, do", [(2.0, 0.01), (1.0, 0.05), (0.5, 0.1)], ids=["L/d=200", "L/d=20", "L/d=5"])
def test_pinned_pinned_matches_timoshenko_closed_form(length, do):
    modes = (1, 2, 3)
    exact = np.array([timoshenko_pinned_hz(n, length, do) for n in modes])
    eb = np.array([euler_bernoulli_pinned_hz(n, length, do) for n in modes])
    assert np.all(exact < eb)
    errors = []
    for n_el in (4, 8, 16, 32):
        f = undamped_hz(*pinned_pinned(uniform_shaft(length, n_el, do)), len(modes))
        assert np.all(f >= exact * (1 - 1e-10))  # conforming Ritz model: an upper bound
        errors.append(f / exact - 1.0)
    errors = np.array(errors)
    assert np.all(np.diff(errors, axis=0) < 0)
    assert np.all(errors[-1] < 2e-3)
    assert errors[-1, 0] < 3e-5
    ratio = errors[:-1] / errors[1:]
    # at least second order everywhere: the element's shear strain is constant along it, so a
    # shear-dominated beam converges as h²; a slender one shows the h⁴ of the cubic deflection
    assert np.all(ratio > 3.5)
    if length / do > 100:
        assert np.all(ratio[0] > 12)


def test_stocky_beam_is_far_from_euler_bernoulli():
    """For L/d = 5 the Timoshenko closed form (which the FE matches) is well below Euler-Bernoulli."""
    length, do = 0.5, 0.1
    exact = np.array([timoshenko_pinned_hz(n, length, do) for n in (1, 2, 3)])
    eb = np.array([euler_bernoulli_pinned_hz(n, length, do) for n in (1, 2, 3)])
    assert np.all(exact / eb < [0.96, 0.9, 0.8])
    f = undamped_hz(*pinned_pinned(uniform_shaft(length, 32, do)), 3)
    np.testing.assert_allclose(f, exact, rtol=2e-3)


def test_cantilever_and_free_free_slender_match_euler_bernoulli():
    length, do, n_el = 3.0, 0.01, 30  # L/d = 300
    area, inertia, _ = section(do)
    scale = np.sqrt(E * inertia / (RHO * area)) / (2 * np.pi * length**2)

    def roots(sign, shift):  # roots of cos(x) cosh(x) = sign near (n + shift)π
        fn = lambda x: np.cos(x) * np.cosh(x) - sign
        return np.array([scipy.optimize.brentq(fn, (n + shift) * np.pi - 0.5, (n + shift) * np.pi + 0.5)
                         for n in (1, 2, 3)])

    clamped = roots(-1.0, -0.5)
    free = roots(1.0, 0.5)
    assert clamped[0] == pytest.approx(1.8751, abs=1e-4)
    assert free[0] == pytest.approx(4.7300, abs=1e-4)
    shaft = uniform_shaft(length, n_el, do)
    m, k = plane_problem(shaft, (0, 4), {(0, 0), (0, 4)})
    np.testing.assert_allclose(undamped_hz(m, k, 3), scale * clamped**2, rtol=2e-4)
    m, k = plane_problem(shaft, (0, 4), set())
    f = undamped_hz(m, k, 5)
    assert np.all(f[:2] < 1e-4 * f[2])  # translation and rotation of the free beam
    np.testing.assert_allclose(f[2:], scale * free**2, rtol=2e-4)


# ----------------------------------------------------------------------------- axial and torsion
@pytest.mark.parametrize("component, modulus", [(2, E), (5, G)], ids=["axial", "torsion"])
def test_fixed_free_rod_axial_and_torsion(component, modulus):
    length, do, di = 1.2, 0.05, 0.02
    exact = np.array([(2 * n - 1) / (4 * length) * np.sqrt(modulus / RHO) for n in (1, 2, 3)])
    errors = []
    for n_el in (5, 10, 20, 40):
        shaft = uniform_shaft(length, n_el, do, di)
        f = undamped_hz(*plane_problem(shaft, (component,), {(0, component)}), 3)
        assert np.all(f >= exact * (1 - 1e-12))  # consistent mass: upper bounds
        errors.append(f / exact - 1.0)
    errors = np.array(errors)
    assert np.all(np.diff(errors, axis=0) < 0)
    assert np.all(errors[:-1] / errors[1:] > 3.5)  # linear elements: second order, ≈4× per halving
    assert errors[-1, 0] < 1e-4
    assert np.all(errors[-1] < 2e-3)


def test_axial_and_torsion_decouple_from_bending():
    m, k, g = shaft_matrices(uniform_shaft(1.0, 4, 0.05))
    lateral = [node_dof(n, c) for n in range(5) for c in (0, 1, 3, 4)]
    along = [node_dof(n, c) for n in range(5) for c in (2, 5)]
    for a in (m, k, g):
        assert np.all(a[np.ix_(lateral, along)] == 0)
    x_plane = [node_dof(n, c) for n in range(5) for c in (0, 4)]
    y_plane = [node_dof(n, c) for n in range(5) for c in (1, 3)]
    assert np.all(m[np.ix_(x_plane, y_plane)] == 0)
    assert np.all(k[np.ix_(x_plane, y_plane)] == 0)
    assert np.abs(g[np.ix_(x_plane, y_plane)]).max() > 0  # only the spin couples the planes


# ----------------------------------------------------------------------------- spinning shaft
def spinning_pinned_problem(length, do, n_el):
    """M, K, G1 of a simply supported shaft on the lateral DOFs (X, Y, θX, θY), X = Y = 0 at both ends."""
    shaft = uniform_shaft(length, n_el, do)
    m, k, g = shaft_matrices(shaft)
    last = shaft.n_nodes - 1
    keep = [node_dof(n, c) for n in range(shaft.n_nodes) for c in (0, 1, 3, 4)
            if not (n in (0, last) and c in (0, 1))]
    return keep, *(a[np.ix_(keep, keep)] for a in (m, k, g))


def test_spinning_pinned_shaft_forward_backward_whirl():
    length, do = 0.6, 0.1  # L/d = 6, so that the gyroscopic split is several per cent
    f0 = timoshenko_pinned_hz(1, length, do)
    speed = 3 * 2 * np.pi * f0  # a fast spin, three times the first frequency
    exact = np.array([spinning_pinned_hz(n, length, do, speed, s) for n in (1, 2) for s in (-1, 1)])
    assert spinning_pinned_hz(1, length, do, 0.0, +1) == pytest.approx(f0, rel=1e-12)
    assert spinning_pinned_hz(1, length, do, 0.0, -1) == pytest.approx(f0, rel=1e-12)
    assert exact[1] / exact[0] - 1 > 0.05
    assert exact[0] < f0 < exact[1]
    errors = []
    for n_el in (12, 24):
        keep, m, k, g = spinning_pinned_problem(length, do, n_el)
        lam, vec = quadratic_eigenproblem(m, speed * g, k)
        f = frequency_hz(lam)
        errors.append(np.abs(f[:4] / exact - 1))
    errors = np.array(errors)
    assert np.all(errors[0] / errors[1] > 3.5)  # converging (second order, as at rest)
    assert np.all(errors[1, :2] < 1e-4)
    assert np.all(errors[1, 2:] < 1e-3)
    # the lower of the first pair whirls against the spin, the upper one with it (X leads Y by 90°)
    xs = [i for i, d in enumerate(keep) if d % 6 == 0]
    ys = [i for i, d in enumerate(keep) if d % 6 == 1]
    whirl = [-np.sum(np.imag(np.conj(vec[xs, j]) * vec[ys, j])) / (0.5 * np.sum(np.abs(vec[xs + ys, j]) ** 2))
             for j in range(4)]
    assert whirl[0] < -0.9 and whirl[1] > 0.9
    assert whirl[2] < -0.9 and whirl[3] > 0.9
    # without spin the pair is degenerate
    lam0, _ = quadratic_eigenproblem(m, 0.0 * g, k)
    f_rest = frequency_hz(lam0)[:2]
    assert f_rest[1] - f_rest[0] < 1e-8 * f0
    assert f_rest[0] == pytest.approx(f0, rel=1e-4)
    # reversing the spin swaps nothing in the frequencies (the forward branch follows the spin)
    lam_rev, _ = quadratic_eigenproblem(m, -speed * g, k)
    np.testing.assert_allclose(frequency_hz(lam_rev)[:4], frequency_hz(lam)[:4], rtol=1e-9)


def test_a_refined_shaft_has_the_same_static_compliance_at_its_nodes():
    # Timoshenko elements with the exact static shape functions give exact nodal deflections under
    # nodal loads, so cutting every element in two or four changes none (also a check of the
    # renumbering of bearings and disks)
    from bladerub.model.assembly import build_model, node_dofs
    from bladerub.model.system import load_system, refined_shaft

    rig = load_system("test-rig")
    compliance = []
    for parts in (1, 2, 4):
        model = build_model(refined_shaft(rig, parts), 0.0)
        position = np.full(len(model.dofs_full), -1)
        position[model.free] = np.arange(model.n_dof)
        disk, bearing = (position[node_dofs((k - 1) * parts + 1)] for k in (4, 9))
        force = np.zeros(model.n_dof)
        force[disk[0]] = 1.0
        x = np.linalg.solve(model.equation_harmonics(0.0, 0.0)[2][0], force)
        compliance.append((x[disk[0]], x[disk[4]], x[bearing[0]]))
        assert model.n_dof == 6 * (10 * parts + 1) - 1 + 4 * 18
    np.testing.assert_allclose(compliance[1:], [compliance[0]] * 2, rtol=1e-9)
