"""The assumed-mode Timoshenko blade against closed forms, independent solvers and published values.

Every check is on the blade's own DOFs (U, V, Ψ) with the disk clamped, i.e. the body matrices
restricted to the indices 6: of :func:`bladerub.model.blade.blade_body`.

References used here
- Euler–Bernoulli cantilever: cos(βL)·cosh(βL) = -1, roots 1.8751, 4.6941, 7.8548 (solved below).
- Clamped–free rod: ω_n = (2n-1)π/(2L)·√(E/ρ), i.e. f_n = (2n-1)/(4L)·√(E/ρ).
- Timoshenko cantilever: the 4th-order ODE system solved below by the transfer matrix
  exp(A(ω)L) and a root search on the 2×2 free-end determinant (independent of the Ritz code).
- Rotating Euler–Bernoulli cantilever (flapwise), hub radius ratio δ = R/L = 0: Wright, Smith,
  Thresher & Wang, J. Appl. Mech. 49 (1982) 197–202 (also Hodges & Rutkowski, AIAA J 19 (1981)),
  ω̄ = ω√(ρAL⁴/EI) versus γ = Ω√(ρAL⁴/EI). For δ = 1 no published table is cited: the blade is
  compared with an independent Chebyshev-collocation solution of the same ODE, which is itself
  checked against the δ = 0 published values.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
from scipy.optimize import brentq

from bladerub.model.blade import blade_body, blade_model, rectangle_shear_coefficient
from bladerub.model.parts import Blade, Material
from bladerub.solvers.modal.eigen import quadratic_eigenproblem

STEEL = Material(density=7800.0, youngs_modulus=2.0e11, poisson_ratio=0.3)
LENGTH = 1.0
WIDTH = 0.01

# Wright et al. (1982), flapwise first mode, δ = 0
WRIGHT_DELTA0 = {0: 3.5160, 1: 3.6816, 2: 4.1373, 3: 4.7973, 4: 5.5850, 5: 6.4495, 10: 11.2023}
HALF_LAST_DIGIT = 0.5e-4   # the published values carry four decimals


# ----------------------------------------------------------------------------- helpers
def make_blade(thickness: float, stagger_deg: float = 90.0, width: float = WIDTH) -> Blade:
    return Blade(length=LENGTH, width=width, thickness=thickness, material=STEEL,
                 stagger_angle_deg=stagger_deg, angle_deg=0.0)


def section(blade: Blade) -> tuple[float, float]:
    area = blade.width * blade.thickness
    return area, blade.width * blade.thickness**3 / 12.0


def bending_scale(blade: Blade) -> float:
    """√(EI/(ρAL⁴)) in rad/s: ω = ω̄ · scale, Ω = γ · scale."""
    area, inertia = section(blade)
    m = blade.material
    return np.sqrt(m.youngs_modulus * inertia / (m.density * area * blade.length**4))


def euler_bernoulli_roots(count: int = 3) -> np.ndarray:
    """β_nL of the clamped-free Euler-Bernoulli beam: 1 + cos x cosh x = 0."""
    f = lambda x: np.cos(x) * np.cosh(x) + 1.0
    return np.array([brentq(f, (n - 0.5) * np.pi - 1.0, (n - 0.5) * np.pi + 1.0, xtol=1e-15)
                     for n in range(1, count + 1)])


def expm_taylor(a: np.ndarray) -> np.ndarray:
    """exp(a) of a small matrix by scaling and squaring of a 24-term Taylor series.

    (scipy.linalg.expm takes ~16 ms per 4x4 call here; this takes ~0.1 ms, to ~1e-15.)
    """
    a, t = scipy.linalg.matrix_balance(a, permute=False)   # a = t⁻¹ a₀ t, t diagonal
    squarings = max(0, int(np.ceil(np.log2(max(np.abs(a).sum(axis=1).max(), 1e-300) / 0.25))))
    b = a / 2.0**squarings
    term = np.eye(len(a))
    out = term.copy()
    for k in range(1, 25):
        term = term @ b / k
        out = out + term
    for _ in range(squarings):
        out = out @ out
    d = np.diag(t)
    return d[:, None] * out / d[None, :]


def timoshenko_cantilever(blade: Blade, count: int = 3, kappa: float | None = None) -> np.ndarray:
    """ω̄_n of the clamped-free Timoshenko beam, by the transfer matrix of its ODE system.

    κGA(v'' - ψ') + ρAω²v = 0,  EIψ'' + κGA(v' - ψ) + ρIω²ψ = 0,
    v(0) = ψ(0) = 0,  ψ'(L) = 0,  v'(L) - ψ(L) = 0.
    """
    m = blade.material
    rho, E, G = m.density, m.youngs_modulus, m.shear_modulus
    kappa = rectangle_shear_coefficient(m.poisson_ratio) if kappa is None else kappa
    area, inertia = section(blade)
    kga, ei = kappa * G * area, E * inertia
    L = blade.length
    scale = bending_scale(blade)

    def free_end(wbar: float) -> float:
        w2 = (wbar * scale) ** 2
        a = np.array([[0.0, 1.0, 0.0, 0.0],                      # y = (v, v', ψ, ψ')
                      [-rho * area * w2 / kga, 0.0, 0.0, 1.0],
                      [0.0, 0.0, 0.0, 1.0],
                      [0.0, -kga / ei, (kga - rho * inertia * w2) / ei, 0.0]])
        cols = expm_taylor(a * L)[:, [1, 3]]                # free data v'(0), ψ'(0)
        return np.linalg.det(np.array([cols[3], cols[1] - cols[2]]))

    grid = np.linspace(0.5, 1.2 * euler_bernoulli_roots(count)[-1] ** 2, 240)
    values = np.array([free_end(g) for g in grid])
    brackets = np.nonzero(np.sign(values[:-1]) != np.sign(values[1:]))[0][:count]
    assert len(brackets) == count
    return np.array([brentq(free_end, grid[i], grid[i + 1], xtol=1e-13, rtol=1e-15) for i in brackets])


def chebyshev(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Chebyshev-Gauss-Lobatto points on [-1, 1] (descending) and the differentiation matrix."""
    x = np.cos(np.pi * np.arange(n + 1) / n)
    c = np.r_[2.0, np.ones(n - 1), 2.0] * (-1.0) ** np.arange(n + 1)
    dx = x[:, None] - x[None, :]
    d = np.outer(c, 1.0 / c) / (dx + np.eye(n + 1))
    return d - np.diag(d.sum(axis=1)), x


def rotating_euler_bernoulli(gamma: float, delta: float, n: int = 36) -> float:
    """First ω̄ of the rotating E-B cantilever by Chebyshev collocation (independent reference).

    v'''' - γ² (t v')' = ω̄² v on ξ ∈ [0, 1], t(ξ) = δ(1 - ξ) + (1 - ξ²)/2,
    v(0) = v'(0) = 0, v''(1) = v'''(1) = 0 (tension vanishes at the tip).
    """
    d, s = chebyshev(n)
    xi = 0.5 * (1.0 - s)                     # ξ = 0 at index 0, ξ = 1 at index n
    d1 = -2.0 * d
    d2, d3 = d1 @ d1, d1 @ d1 @ d1
    d4 = d2 @ d2
    t = delta * (1.0 - xi) + 0.5 * (1.0 - xi**2)
    dt = -delta - xi
    a = d4 - gamma**2 * (t[:, None] * d2 + dt[:, None] * d1)
    b = np.eye(n + 1)
    for row, bc in ((0, np.eye(n + 1)[0]), (1, d1[0]), (n, d2[n]), (n - 1, d3[n])):
        a[row], b[row] = bc, 0.0
    lam = scipy.linalg.eig(a, b, right=False)
    lam = lam[np.isfinite(lam)]
    lam = lam.real[(np.abs(lam.imag) < 1e-8 * np.abs(lam)) & (lam.real > 0.0)]
    return float(np.sqrt(lam.min()))


def clamped_matrices(blade: Blade, n_modes: int):
    """M, K of the blade alone (disk clamped) from the body, checked against the model's blocks."""
    model = blade_model(blade, n_modes, root_radius=0.0)
    body = blade_body(model, angle=0.0)
    m, k = body.mass_at(0.0)[6:, 6:], body.stiffness_at(0.0)[6:, 6:]
    np.testing.assert_array_equal(m, model.local_mass())
    np.testing.assert_array_equal(k, model.local_stiffness())
    return model, m, k


def classified_frequencies(blade: Blade, n_modes: int):
    """(bending ω̄, longitudinal ω in rad/s) of the clamped blade, told apart by their U share."""
    model, m, k = clamped_matrices(blade, n_modes)
    lam, vec = scipy.linalg.eigh(k, m)
    n = model.n_modes
    u_share = np.einsum("ik,ij,jk->k", vec[:n], m[:n, :n], vec[:n])   # vᵀMv = 1 overall
    assert np.all((u_share < 1e-10) | (u_share > 1.0 - 1e-10)), "U must decouple from V, Ψ at rest"
    omega = np.sqrt(lam)
    return omega[u_share < 0.5] / bending_scale(blade), omega[u_share > 0.5]


def rod_frequencies(blade: Blade, count: int = 3) -> np.ndarray:
    m = blade.material
    return (2 * np.arange(1, count + 1) - 1) * np.pi / (2 * blade.length) * np.sqrt(m.youngs_modulus / m.density)


def rotating_modes(blade: Blade, n_modes: int, gamma: float, delta: float = 0.0, drop_u: bool = False):
    """Eigenvalues (in ω̄ units) and vectors of the spinning blade, hub clamped (disk DOFs removed).

    ``drop_u`` also removes the longitudinal DOFs U, which removes the u-v Coriolis coupling
    (the only gyroscopic term among the blade's own DOFs) and the U spin softening.
    """
    model = blade_model(blade, n_modes, root_radius=delta * blade.length)
    body = blade_body(model, angle=0.0)
    scale = bending_scale(blade)
    speed = gamma * scale
    keep = np.arange(6 + (n_modes if drop_u else 0), 6 + 3 * n_modes)
    sub = np.ix_(keep, keep)
    m = body.mass_at(0.0)[sub]
    g = body.gyroscopic_at(0.0, speed)[sub]
    k = body.stiffness_at(speed)[sub]
    lam, vec = quadratic_eigenproblem(m, g, k)
    assert np.all(np.abs(lam.real) <= 1e-8 * np.abs(lam)), "an undamped spinning blade has no damping"
    return lam.imag / scale, vec, m, model


def first_bending(blade: Blade, n_modes: int, gamma: float, delta: float = 0.0, drop_u: bool = False) -> float:
    return float(rotating_modes(blade, n_modes, gamma, delta, drop_u)[0][0])


# ----------------------------------------------------------------------------- clamped blade
SLENDER = make_blade(thickness=LENGTH / 200)
STOCKY = make_blade(thickness=LENGTH / 10, width=0.05)


def euler_bernoulli_shape(beta_l: float, xi: np.ndarray) -> list[np.ndarray]:
    """The cantilever mode φ(ξ) and its first three ξ-derivatives."""
    b = beta_l
    sigma = (np.cosh(b) + np.cos(b)) / (np.sinh(b) + np.sin(b))
    ch, c, sh, s = np.cosh(b * xi), np.cos(b * xi), np.sinh(b * xi), np.sin(b * xi)
    return [ch - c - sigma * (sh - s), b * (sh + s - sigma * (ch - c)),
            b**2 * (ch + c - sigma * (sh + s)), b**3 * (sh - s - sigma * (ch + c))]


def timoshenko_first_order(blade: Blade) -> np.ndarray:
    """ω̄_n of the slender Timoshenko cantilever to first order in r² = I/A, from the E-B modes.

    Rotary inertia adds ρI∫(φ')² to the kinetic energy and shear compliance adds
    (EI/κGA)∫(φ''')²/∫(φ'')² to the flexibility, so
    δ(ω²)/ω² = -(r²/L²)[∫(φ')²/∫φ² + (E/κG)∫(φ''')²/∫(φ'')²]  and  δω/ω = ½ δ(ω²)/ω².
    """
    x, w = np.polynomial.legendre.leggauss(60)
    xi, w = 0.5 * (x + 1.0), 0.5 * w
    nu = blade.material.poisson_ratio
    e_over_kg = 2.0 * (1.0 + nu) / rectangle_shear_coefficient(nu)
    r2 = blade.thickness**2 / 12.0 / blade.length**2
    out = []
    for b in euler_bernoulli_roots():
        p0, p1, p2, p3 = euler_bernoulli_shape(b, xi)
        shift = r2 * (w @ p1**2 / (w @ p0**2) + e_over_kg * (w @ p3**2) / (w @ p2**2))
        out.append(b**2 * (1.0 - 0.5 * shift))
    return np.array(out)


def test_euler_bernoulli_roots_are_the_textbook_values():
    np.testing.assert_allclose(euler_bernoulli_roots(), [1.8751, 4.6941, 7.8548], atol=0.5e-4)


def test_slender_blade_bending_matches_euler_bernoulli():
    bending, _ = classified_frequencies(SLENDER, 12)
    eb = euler_bernoulli_roots() ** 2
    # shear deformation and rotary inertia only lower the frequencies, by ~0.22 (t/L)² ω̄_n:
    # 2e-5, 1.4e-4, 3.3e-4 at t/L = 1/200
    assert np.all(bending[:3] < eb)
    np.testing.assert_allclose(bending[:3], eb, rtol=5e-4)
    # and that shortfall is the first-order Timoshenko one, up to second order (~1e-7) and round-off
    np.testing.assert_allclose(bending[:3], timoshenko_first_order(SLENDER), rtol=1e-5)


def test_stocky_blade_bending_matches_timoshenko_solution():
    bending, _ = classified_frequencies(STOCKY, 12)
    exact = timoshenko_cantilever(STOCKY)
    np.testing.assert_allclose(bending[:3], exact, rtol=1e-8)
    # the check discriminates: at t/L = 0.1 Timoshenko lies well below Euler-Bernoulli
    eb = euler_bernoulli_roots() ** 2
    assert np.all(exact < eb * (1.0 - 5e-3))


def test_timoshenko_solution_tends_to_first_order_theory():
    """The reference solver itself, at t/L = 1/50 (shortfalls 3e-4 to 5e-3 from E-B)."""
    blade = make_blade(LENGTH / 50)
    exact = timoshenko_cantilever(blade)
    eb = euler_bernoulli_roots() ** 2
    assert np.all(exact < eb * (1.0 - 2e-4))
    # second-order terms, ~ shortfall², stay below 1e-4
    np.testing.assert_allclose(exact, timoshenko_first_order(blade), rtol=1e-4)


@pytest.mark.parametrize("blade", [SLENDER, STOCKY], ids=["slender", "stocky"])
def test_first_longitudinal_frequencies_match_the_rod(blade):
    _, longitudinal = classified_frequencies(blade, 12)
    np.testing.assert_allclose(longitudinal[:3], rod_frequencies(blade), rtol=1e-8)
    f1 = longitudinal[0] / (2 * np.pi)
    m = blade.material
    assert f1 == pytest.approx(1.0 / (4.0 * blade.length) * np.sqrt(m.youngs_modulus / m.density), rel=1e-12)


def test_convergence_from_above_as_modes_are_added():
    """Hierarchical admissible basis: Ritz frequencies fall monotonically onto the exact ones."""
    exact_bending = timoshenko_cantilever(STOCKY)
    exact_rod = rod_frequencies(STOCKY)
    orders = range(2, 13)
    errors = []
    for n in orders:
        bending, longitudinal = classified_frequencies(STOCKY, n)
        errors.append(np.r_[bending[:3] / exact_bending - 1.0, longitudinal[:2] / exact_rod[:2] - 1.0])
    errors = np.array(errors)                     # (orders, modes)
    roundoff = 1e-10
    assert np.all(errors > -roundoff), "Ritz frequencies must lie above the exact ones"
    steps = np.diff(errors, axis=0)
    assert np.all(steps < roundoff), "errors must not grow as modes are added"
    resolved = errors[:-1] > 1e-9                 # above the round-off floor: strictly decreasing
    assert np.all(steps[resolved] < 0.0)
    assert np.all(errors[-1] < 1e-4)
    assert errors[0, 0] > 1e-2                     # n = 2 is visibly coarse: the test has teeth
    first_below = [orders[np.argmax(errors[:, j] < 1e-4)] for j in range(errors.shape[1])]
    assert first_below[0] <= 6                     # the first bending mode converges fast


# ----------------------------------------------------------------------------- rotating blade
ROTATING = make_blade(thickness=LENGTH / 500, stagger_deg=90.0)   # flapwise
N_ROT = 12


def test_collocation_reference_reproduces_wright_delta0():
    for gamma, published in WRIGHT_DELTA0.items():
        assert abs(rotating_euler_bernoulli(gamma, 0.0) - published) <= HALF_LAST_DIGIT + 1e-6


@pytest.mark.parametrize("gamma", sorted(WRIGHT_DELTA0))
def test_flapwise_centrifugal_stiffening_matches_wright(gamma):
    wbar = first_bending(ROTATING, N_ROT, gamma)
    # half a unit of the last published digit, plus 1e-5 relative for shear and rotary inertia
    # (about 4e-6 at t/L = 1/500; about 2.3e-5 at t/L = 1/200, which would exceed the rounding)
    assert abs(wbar - WRIGHT_DELTA0[gamma]) <= HALF_LAST_DIGIT + 1e-5 * WRIGHT_DELTA0[gamma]
    assert wbar == pytest.approx(rotating_euler_bernoulli(gamma, 0.0), rel=1e-5)


@pytest.mark.parametrize("gamma", [1, 3, 5, 10])
def test_flapwise_with_hub_radius_matches_collocation(gamma):
    """δ = R/L = 1: the R(L - x) part of the centrifugal tension (no published table cited)."""
    wbar = first_bending(ROTATING, N_ROT, gamma, delta=1.0)
    reference = rotating_euler_bernoulli(gamma, 1.0)
    assert wbar == pytest.approx(reference, rel=1e-5)
    assert wbar > first_bending(ROTATING, N_ROT, gamma, delta=0.0) * 1.05   # the hub matters


# Spin softening and Coriolis: t/L = 1/100 keeps round-off in the eigenvalues near 1e-8 (it grows
# quickly with L/t, ~1e-7 at 1/200) while rotary inertia, the only departure from the exact
# relations once U is removed, stays at ε ≈ 3e-5 of the kinetic energy.
SLENDER_SPIN = LENGTH / 100
ROUNDOFF = 5e-8          # relative, on ω̄² (spread over n_modes 10..14, and vs eigh: ~1e-8)


def test_flapwise_bending_has_no_coriolis_coupling():
    """β = 90°: the u-v Coriolis term carries cos β, so removing U changes nothing."""
    flap, inplane = make_blade(SLENDER_SPIN, 90.0), make_blade(SLENDER_SPIN, 0.0)
    n = N_ROT
    uv = np.ix_(range(6, 6 + n), range(6 + n, 6 + 2 * n))
    g_flap = blade_body(blade_model(flap, n, 0.0), 0.0).gyroscopic_at(0.0, 1.0)[uv]
    g_inplane = blade_body(blade_model(inplane, n, 0.0), 0.0).gyroscopic_at(0.0, 1.0)[uv]
    assert np.abs(g_flap).max() <= 1e-15 * np.abs(g_inplane).max()
    for gamma in (2, 10):
        full = first_bending(flap, n, gamma)
        alone = first_bending(flap, n, gamma, drop_u=True)
        assert full == pytest.approx(alone, rel=2e-8)
        # whereas in-plane the coupling is visible: 2.5e-5 (γ = 2) to 6.5e-4 (γ = 10) of ω
        alone_in = first_bending(inplane, n, gamma, drop_u=True)
        assert 1.0 - first_bending(inplane, n, gamma) / alone_in > 1e-5


def spin_softening_bracket(stagger_deg: float, gamma: float, thickness: float = SLENDER_SPIN):
    """ω̄² of the staggered blade with U removed, the flapwise ω̄², and the rotary-inertia share ε.

    With U removed, K_β = K_flap - Ω² cos²β diag(M_V, 0) and M = diag(M_V, M_Ψ), hence exactly
    ω_flap² - Ω² cos²β ≤ ω_β² ≤ ω_flap² - Ω² cos²β (1 - ε), ε = ΨᵀM_ΨΨ / xᵀMx of the flap mode
    (lower: diag(M_V, 0) ≤ M; upper: the Rayleigh quotient of the flap mode).
    """
    staggered = make_blade(thickness, stagger_deg=stagger_deg)
    flap = make_blade(thickness, stagger_deg=90.0)
    w_beta = rotating_modes(staggered, N_ROT, gamma, drop_u=True)[0][0]
    w_flap, vec, m, _ = rotating_modes(flap, N_ROT, gamma, drop_u=True)
    x = vec[:, 0]
    psi = slice(N_ROT, 2 * N_ROT)
    eps = np.real(np.vdot(x[psi], m[psi, psi] @ x[psi]) / np.vdot(x, m @ x))
    return w_beta**2, w_flap[0] ** 2, eps


@pytest.mark.parametrize("gamma", [1, 2, 5, 10])
def test_inplane_spin_softening(gamma):
    """β = 0 (in-plane) versus β = 90° (flapwise): ω_in² = ω_flap² - Ω², U removed."""
    w_in2, w_flap2, eps = spin_softening_bracket(0.0, gamma)
    slack = ROUNDOFF * w_flap2
    assert w_flap2 - gamma**2 - slack <= w_in2 <= w_flap2 - gamma**2 * (1.0 - eps) + slack
    assert 0.0 < eps < 5e-5                      # rotary inertia: the only departure, tiny
    # so ω_in² = ω_flap² - Ω² to within εΩ² (≈ 3e-5 Ω²) plus round-off


@pytest.mark.parametrize("stagger_deg", [30.0, 45.0, 60.0, 75.0])
@pytest.mark.parametrize("gamma", [2, 5, 10])
def test_stagger_spin_softening_cos_squared(stagger_deg, gamma):
    w2, w_flap2, eps = spin_softening_bracket(stagger_deg, gamma)
    c2 = np.cos(np.deg2rad(stagger_deg)) ** 2
    slack = ROUNDOFF * w_flap2
    assert w_flap2 - gamma**2 * c2 - slack <= w2 <= w_flap2 - gamma**2 * c2 * (1.0 - eps) + slack
    # and it is cos²β, not cos β: the two differ by far more than the bracket
    assert abs(w2 - (w_flap2 - gamma**2 * np.sqrt(c2))) > 1e3 * gamma**2 * c2 * eps


@pytest.mark.parametrize("stagger_deg", [0.0, 45.0])
def test_coriolis_coupling_with_u_lowers_bending_slightly(stagger_deg):
    """With U kept, the u-v Coriolis term 2Ω cos β pushes bending down (frequency repulsion), by

    at most 4Ω²cos²β ω²/(μ₁ - ω²) to leading order, μ₁ = ω_u1² - Ω² (Bessel: Σ c_k² ≤ 1).
    """
    blade = make_blade(SLENDER_SPIN, stagger_deg=stagger_deg)
    c2 = np.cos(np.deg2rad(stagger_deg)) ** 2
    scale = bending_scale(blade)
    for gamma in (1, 2, 5, 10):
        full = first_bending(blade, N_ROT, gamma)
        alone = first_bending(blade, N_ROT, gamma, drop_u=True)
        model = blade_model(blade, N_ROT, 0.0)
        mu1 = scipy.linalg.eigh(model.k_axial, model.m_area, eigvals_only=True)[0] / scale**2 - gamma**2
        bound = 4.0 * gamma**2 * c2 * alone**2 / (mu1 - alone**2)
        drop = alone**2 - full**2
        assert drop > 0.0
        assert drop <= bound
        assert drop >= 0.5 * bound                # the first axial mode carries most of it
