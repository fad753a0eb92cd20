"""Exact modes at speed: the rotating frame and the Floquet solver against closed forms and each other.

References, none produced by the code under test:
- a Jeffcott rotor on anisotropic supports, m ẍ + cẋ + k_x x = 0, m ÿ + cẏ + k_y y = 0: written
  by hand in the rotating frame its matrices vary as 2θ, and Floquet must give back √(k_x/m), √(k_y/m);
- the same rotor with isotropic supports and cross-coupled stiffness k_xy = aΩ (a seal or fluid
  bearing): m λ² + cλ + k ± i k_xy = 0 is marginal at λ = iω_n exactly when k_xy = c ω_n, so the
  onset speed is Ω* = c ω_n / a;
- the rotating frame against the Floquet solver run on the test rig's time-varying equations in
  the model's own coordinates (two independent methods), and the frozen-angle approximation
  against both.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import scipy.linalg

from bladerub.model.assembly import build_model
from bladerub.model.system import load_system
from bladerub.solvers.modal.periodic_modes import growth_rate, matrices_at, onset_speed, vibrating_modes
from bladerub.solvers.modal.rotating_frame import (TurnedPattern, rotating_frame_matrices, rotating_frame_modes,
                                                   rotating_frame_variation, rotating_frame_variation_entries,
                                                   to_fixed_frame)
from bladerub.solvers.modal.floquet import STEPS_PER_PERIOD, floquet_modes, state_basis
from bladerub.studies.modes.solve import lateral_pairs
from bladerub.units import RPM

PAIR = np.array([[0, 1]])
MASS, K_X, K_Y, DAMPING = 2.0, 8.0e5, 3.2e5, 40.0


def constant_harmonics(*matrices):
    out = []
    for a in matrices:
        h = np.zeros((5,) + a.shape)
        h[0] = a
        out.append(h)
    return tuple(out)


def jeffcott(kx, ky, c=0.0, cross=0.0):
    k = np.array([[kx, cross], [-cross, ky]])
    return constant_harmonics(MASS * np.eye(2), c * np.eye(2), k)


def hz(lam):
    return np.abs(lam) / (2 * np.pi)


def rotating_frame_jeffcott(speed, c):
    """The anisotropic Jeffcott rotor in p, q = R(Ωt)p, written out by hand: with R′ = RJ,
    m p̈ + (cI + 2mΩJ) ṗ + (RᵀKR − mΩ²I + cΩJ) p = 0, RᵀKR = k̄I + Δ[[cos 2θ, −sin 2θ], [−sin 2θ, −cos 2θ]]."""
    j = np.array([[0.0, -1.0], [1.0, 0.0]])
    mean, half = (K_X + K_Y) / 2, (K_X - K_Y) / 2
    m, d, k = np.zeros((5, 2, 2)), np.zeros((5, 2, 2)), np.zeros((5, 2, 2))
    m[0] = MASS * np.eye(2)
    d[0] = c * np.eye(2) + 2 * MASS * speed * j
    k[0] = (mean - MASS * speed**2) * np.eye(2) + c * speed * j
    k[3] = half * np.diag([1.0, -1.0])
    k[4] = -half * np.array([[0.0, 1.0], [1.0, 0.0]])
    return m, d, k


@pytest.mark.parametrize("rpm", [600.0, 3000.0, 9000.0])
def test_anisotropic_jeffcott_in_the_rotating_frame_by_floquet_is_the_closed_form(rpm):
    speed = rpm * RPM
    turned = rotating_frame_jeffcott(speed, c=5.0)
    modes = vibrating_modes(to_fixed_frame(floquet_modes(*turned, speed, state_basis(*turned)), PAIR,
                                           MASS * np.eye(2)))
    undamped = np.sqrt(np.array([K_Y, K_X]) / MASS)
    zeta = 5.0 / (2 * MASS * undamped)
    np.testing.assert_allclose(hz(modes.exponent), undamped / (2 * np.pi), rtol=1e-5)
    np.testing.assert_allclose(-modes.exponent.real / np.abs(modes.exponent), zeta, rtol=1e-5)
    # the rotating frame alone cannot do it: its equations vary
    fixed = jeffcott(K_X, K_Y, c=5.0)
    assert rotating_frame_variation(*fixed, speed, PAIR) > 0.1


def test_cross_coupled_jeffcott_goes_unstable_at_the_closed_form_onset():
    a = 1.5  # k_xy = a Ω, N s/m
    omega_n = np.sqrt(K_X / MASS)
    expected = DAMPING * omega_n / a

    def growth(method):
        def at(speed):
            h = jeffcott(K_X, K_X, DAMPING, cross=a * speed)
            if method == "rotating-frame":
                return growth_rate(vibrating_modes(rotating_frame_modes(*h, speed, PAIR)))
            return growth_rate(vibrating_modes(floquet_modes(*h, speed, state_basis(*h))))
        return at

    for method in ("rotating-frame", "floquet"):
        at = growth(method)
        assert at(0.5 * expected) < 0 < at(1.5 * expected)
        assert onset_speed(at, 0.5 * expected, 1.5 * expected) == pytest.approx(expected, rel=1e-6)


# ----------------------------------------------------------------------------- the test rig
@pytest.fixture(scope="module")
def rig():
    return build_model(load_system("test-rig"))


def test_rig_equations_are_constant_in_the_rotating_frame_and_not_in_the_fixed_one(rig):
    speed = 3000 * RPM
    harmonics = rig.equation_harmonics(speed)[:3]
    assert np.abs(harmonics[0][1:]).max() > 1e-3  # the fixed-frame mass varies with θ (blade-disk coupling)
    assert rotating_frame_variation(*harmonics, speed, lateral_pairs(rig)) < 1e-14


@pytest.mark.parametrize("kyy_over_kxx", [1.0, 0.6])
def test_the_harmonics_on_their_entries_give_the_dense_rotating_frame_check_and_matrices(kyy_over_kxx):
    """The sparse path (RotorModel.harmonic_entries, rotating_frame_variation_entries, TurnedPattern) against the
    dense one on the (5, n, n) harmonics, on two stages of blades, with isotropic and anisotropic bearings
    (where the check is far from zero)."""
    system = load_system("two-stage")
    system = dataclasses.replace(system, bearings=tuple(dataclasses.replace(b, kyy=kyy_over_kxx * b.kxx)
                                                        for b in system.bearings))
    model = build_model(system)
    pairs, n = lateral_pairs(model), model.n_dof
    rows, cols = model.harmonic_pattern
    speeds = (0.0, 400.0, -250.0)
    dense = [model.equation_harmonics(v)[:3] for v in speeds]
    entries = [model.harmonic_entries(v)[:3] for v in speeds]
    for d, e in zip(dense, entries):   # nothing outside the pattern, the same values on it
        for h, values in zip(d, e):
            outside = np.ones((n, n), bool)
            outside[rows, cols] = False
            assert np.abs(h[:, outside]).max(initial=0.0) == 0.0 and np.array_equal(h[:, rows, cols], values)
    variation = rotating_frame_variation_entries(rows, cols, n, *zip(*entries), pairs)
    # the worst speed's, each against its own largest
    assert variation == pytest.approx(max(rotating_frame_variation(*d, v, pairs) for v, d in zip(speeds, dense)),
                                      rel=1e-12, abs=1e-15)
    assert (variation > 1e-5) == (kyy_over_kxx != 1.0)
    turning = TurnedPattern(rows, cols, n, pairs)
    for v, d, e in zip(speeds, dense, entries):
        for got, want in zip(turning.matrices(*e, v), rotating_frame_matrices(*d, v, pairs, 0.0)):
            assert np.abs(turning.csr(got).toarray() - want).max() <= 1e-14 * np.abs(want).max()


@pytest.mark.parametrize("rpm", [1000.0, 3000.0, 6000.0])
def test_rig_rotating_frame_equals_floquet_of_the_time_varying_equations(rig, rpm):
    """Floquet here runs on the model's own coordinates, where M, D, K vary with θ (1θ and 2θ)."""
    speed = rpm * RPM
    harmonics = rig.equation_harmonics(speed)[:3]
    pairs = lateral_pairs(rig)
    exact = vibrating_modes(rotating_frame_modes(*harmonics, speed, pairs))
    basis = state_basis(*harmonics, 5000.0)
    floquet = vibrating_modes(floquet_modes(*harmonics, speed, basis))
    count = 12  # everything to about 620 Hz
    np.testing.assert_allclose(hz(floquet.exponent[:count]), hz(exact.exponent[:count]), rtol=1e-5)
    np.testing.assert_allclose(floquet.exponent.real[:count], exact.exponent.real[:count],
                               atol=1e-5 * np.abs(exact.exponent[:count]).max())


def test_rig_floquet_in_the_real_basis_has_the_complex_reduced_systems_multipliers(rig):
    """floquet_modes propagates the reduced system in the real basis that spans the mean system's complex modes
    (cheaper, and similar to it exactly); the reduced system on the complex modes themselves, propagated here by
    the same fourth-order commutator-free Magnus steps written out (Gauss points 1/2 ∓ √3/6, weights
    (3 ± 2√3)/12), has the same multipliers to round-off."""
    speed = 3000 * RPM
    harmonics = rig.equation_harmonics(speed)[:3]
    basis = state_basis(*harmonics, 5000.0)
    modes = floquet_modes(*harmonics, speed, basis)
    n = rig.n_dof
    e = np.zeros((5, 2 * n, 2 * n))
    f = np.zeros((5, 2 * n, 2 * n))
    e[0, :n, :n], f[0, :n, n:] = np.eye(n), np.eye(n)
    e[:, n:, n:], f[:, n:, :n], f[:, n:, n:] = harmonics[0], -harmonics[2], -harmonics[1]
    w_h = np.conj(basis.left.T)
    e_r, f_r = w_h @ e @ basis.right, w_h @ f @ basis.right
    period, steps = 2 * np.pi / speed, STEPS_PER_PERIOD
    h = period / steps
    gauss = (0.5 - np.sqrt(3) / 6, 0.5 + np.sqrt(3) / 6)
    weight = ((3 + 2 * np.sqrt(3)) / 12, (3 - 2 * np.sqrt(3)) / 12)
    phi = np.eye(e_r.shape[1], dtype=complex)
    for step in range(steps):
        a1, a2 = (np.linalg.solve(matrices_at(e_r, speed * (step + c) * h), matrices_at(f_r, speed * (step + c) * h))
                  for c in gauss)
        phi = scipy.linalg.expm(h * (weight[1] * a1 + weight[0] * a2)) @ scipy.linalg.expm(
            h * (weight[0] * a1 + weight[1] * a2)) @ phi
    reference = scipy.linalg.eigvals(phi)
    multipliers = np.exp(modes.exponent * period)
    resolved = np.abs(multipliers) > 1e-6    # one period's product resolves these well
    assert resolved.sum() >= 20   # the 12 pairs to about 620 Hz
    nearest = np.abs(multipliers[resolved, None] - reference[None, :]).min(axis=1)
    assert np.max(nearest / np.abs(multipliers[resolved])) <= 1e-8


def test_schur_basis_is_lapacks_full_eigendecomposition_on_a_small_mistuned_machine():
    """state_basis takes the mean system's modes from its balanced real Schur form, eigenvectors of the kept
    modes only (floquet.invariant_subspace_modes); LAPACK's full eigendecomposition (dgeev, every right and
    left vector) with the same selection gives the same eigenvalues to 1e-8, and Floquet on either basis the
    same modes below the top frequency kept to 1e-8 (the multipliers depend on the basis's span only)."""
    from bladerub.model.generated import generated_machine
    from bladerub.solvers.modal.eigen import OVERDAMPED_RATIO
    from bladerub.solvers.modal.floquet import StateBasis

    speed_rpm = 4000.0
    model = build_model(generated_machine(stages=1, blades=5, elements=4, anisotropic=True, mistuned=True), speed_rpm)
    speed = speed_rpm * RPM
    harmonics = model.equation_harmonics(speed)[:3]
    cutoff_hz = 3000.0
    basis = state_basis(*harmonics, cutoff_hz)

    n = model.n_dof
    e, f = np.zeros((2 * n, 2 * n)), np.zeros((2 * n, 2 * n))
    e[:n, :n], f[:n, n:] = np.eye(n), np.eye(n)
    e[n:, n:], f[n:, :n], f[n:, n:] = harmonics[0][0], -harmonics[2][0], -harmonics[1][0]
    lam, left, right = scipy.linalg.eig(np.linalg.solve(e, f), left=True, right=True)
    keep = (np.abs(lam) <= 2 * np.pi * cutoff_hz) & (-lam.real < OVERDAMPED_RATIO * np.abs(lam))
    assert 10 <= keep.sum() < 0.5 * lam.size   # a real selection, not every mode
    np.testing.assert_allclose(np.sort_complex(basis.eigenvalues), np.sort_complex(lam[keep]),
                               rtol=1e-8 / np.sqrt(2))   # sorted by real part: the same pairs line up
    lam, right = lam[keep], right[:, keep]
    left = np.linalg.solve(e.T, left[:, keep])
    right = right / np.sqrt(np.real(np.sum(np.conj(right[:n]) * (harmonics[0][0] @ right[:n]), axis=0)))
    left = left / np.conj(np.sum(np.conj(left) * (e @ right), axis=0))
    reference = floquet_modes(*harmonics, speed, StateBasis(right, left, lam))
    modes = floquet_modes(*harmonics, speed, basis)
    top = 2 * np.pi * 0.4 * cutoff_hz
    below, below_reference = np.abs(modes.exponent) <= top, np.abs(reference.exponent) <= top
    assert below.sum() == below_reference.sum() >= 6
    np.testing.assert_allclose(np.sort(np.abs(modes.exponent[below])), np.sort(np.abs(reference.exponent[below_reference])),
                               rtol=1e-8)
    np.testing.assert_allclose(np.sort(modes.exponent.real[below]), np.sort(reference.exponent.real[below_reference]),
                               atol=1e-8 * top)
