"""The Newmark integrator against exact solutions of linear systems."""

import numpy as np
import scipy.linalg

from bladerub.solvers.timestep.newmark import MatrixSystem, initial_state, integrate


class Linear(MatrixSystem):
    def __init__(self, m, c, k, amplitude=None, omega=0.0):
        self.m, self.c, self.k = m, c, k
        self.n_dof = m.shape[0]
        self.amplitude = np.zeros(self.n_dof) if amplitude is None else amplitude
        self.omega = omega

    def matrices(self, t):
        return self.m, self.c, self.k

    def force(self, t):
        return self.amplitude * np.cos(self.omega * t)

    def contact_force(self, t, q, v):
        return np.zeros(self.n_dof)


def two_dof():
    m = np.diag([2.0, 1.0])
    k = np.array([[3000.0, -1000.0], [-1000.0, 1000.0]])
    c = 0.002 * k + 0.5 * m
    return m, c, k


def exact_free_response(m, c, k, q0, v0, t):
    """x(t) from the matrix exponential of the first-order system."""
    n = m.shape[0]
    a = np.block([[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(m, k), -np.linalg.solve(m, c)]])
    return np.array([(scipy.linalg.expm(a * ti) @ np.concatenate([q0, v0]))[:n] for ti in t])


def run(system, q0, v0, dt, t_end, gamma=0.5, beta=0.25):
    history = []
    state = initial_state(system, 0.0, q0, v0)
    integrate(system, state, dt, int(round(t_end / dt)), on_step=lambda s: history.append(s.q.copy()),
              gamma=gamma, beta=beta)
    return np.array(history)


def test_free_damped_response_converges_at_second_order():
    m, c, k = two_dof()
    q0, v0 = np.array([0.01, -0.02]), np.array([0.0, 0.5])
    errors = []
    for dt in (2e-3, 1e-3, 5e-4):
        q = run(Linear(m, c, k), q0, v0, dt, 0.5)
        t = dt * np.arange(1, len(q) + 1)
        errors.append(np.abs(q - exact_free_response(m, c, k, q0, v0, t)).max())
    assert errors[-1] < 1e-4 * np.abs(q0).max() * 10
    rates = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    np.testing.assert_allclose(rates, 2.0, atol=0.15)


def test_harmonic_steady_state_matches_the_frequency_response():
    m, c, k = two_dof()
    f, omega = np.array([1.0, 0.0]), 30.0
    dyn = k - omega**2 * m + 1j * omega * c
    amp = np.linalg.solve(dyn, f)
    q = run(Linear(m, c, k, f, omega), amp.real, (1j * omega * amp).real, 1e-4, 0.5)
    t = 1e-4 * np.arange(1, len(q) + 1)
    exact = np.real(np.outer(np.exp(1j * omega * t), amp))
    assert np.abs(q - exact).max() < 2e-4 * np.abs(amp).max()


def test_average_acceleration_conserves_energy_of_undamped_system():
    m, _, k = two_dof()
    system = Linear(m, np.zeros_like(m), k)
    q0, v0 = np.array([0.01, 0.0]), np.array([0.0, 0.3])
    state = initial_state(system, 0.0, q0, v0)
    energy0 = 0.5 * v0 @ m @ v0 + 0.5 * q0 @ k @ q0
    energies = []
    integrate(system, state, 3e-3, 2000,
              on_step=lambda s: energies.append(0.5 * s.v @ m @ s.v + 0.5 * s.q @ k @ s.q))
    np.testing.assert_allclose(energies, energy0, rtol=1e-10)


def test_other_gamma_beta_are_honoured():
    """γ > 1/2 adds numerical damping: the undamped energy then decays."""
    m, _, k = two_dof()
    system = Linear(m, np.zeros_like(m), k)
    state = initial_state(system, 0.0, np.array([0.01, 0.0]), np.zeros(2))
    end = integrate(system, state, 3e-3, 1000, gamma=0.6, beta=0.3025)
    energy = lambda s: 0.5 * s.v @ m @ s.v + 0.5 * s.q @ k @ s.q
    assert energy(end) < 0.8 * energy(state)
