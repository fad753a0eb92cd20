"""Newmark time integration of M(t) q̈ + D(t) q̇ + K(t) q = f(t) + g(t, q, q̇).

The integrator knows nothing of rotors: it asks a system for its matrices and its known force
at a time, and for the state-dependent (contact) force g. Each step solves for the new
acceleration with the matrices at t_{n+1}; g is iterated to convergence at fixed matrices
(fixed-point iteration, which contracts whenever the contact stiffness is small beside the
step's effective stiffness M/(β dt²); where it does not, and the system gives the directions of
its contact force, by Newton's step on the penetrations). γ = 1/2, β = 1/4 is the average-acceleration rule.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Protocol

import numpy as np
import scipy.linalg

from ...errors import ContactIterationError, Diverged, IntegrationError  # noqa: F401  (raised here)

# the fixed point's change of the contact force over its last change beyond which the iteration
# takes Newton's step on the penetrations (the compiled loop's too: bladerub.solvers.timestep.contact_newton).
# Measured on case 4 with a contact 1000 times as stiff at dt = 4e-5 s: switching beyond 0.5 took
# 11.8 iterations a contact step, beyond 0.1 5.1, at the same cost a step; the rig's own contact
# contracts faster than 0.1 at every step from 1e-5 to 8e-5 s and never switches.
CONTRACTION = 0.1
# Newton's iterates stop improving at the contact force's rounding: with a stiff contact, k_c times the
# rounding of δ (a difference of lengths of millimetres, ~1e-18 m) can reach 1e-9 N, above tol. Once
# Newton's step is taken, a change that no longer shrinks (by CONTRACTION) is accepted below
# STALLED × max(1, |g|): the iteration has reached the force's round-off.
STALLED = 1e-6


class TimeVaryingSystem(Protocol):
    n_dof: int

    def matrices(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]: ...

    def force(self, t: float) -> np.ndarray: ...

    def contact_force(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray: ...

    # optional, for Newton's step (see bladerub.solvers.timestep.contact_newton): the contact force is
    # Σ_b F_b(δ_b) loads[b], δ_b linear in q along reads[b]; contact_slopes gives each δ_b and dF_b/dδ_b
    # (out of contact, the slope where contact starts)
    # def contact_directions(self, t, q) -> tuple[np.ndarray, np.ndarray]: (loads, reads), (blades, n) each
    # def contact_slopes(self, t, q) -> tuple[np.ndarray, np.ndarray]: (penetrations, slopes), (blades,) each

    def step_operator(self, t: float, q: np.ndarray, v: np.ndarray, c_d: float, c_k: float):
        """(M + c_d D + c_k K, f - D v - K q) at t; a system may form these faster than from matrices()."""
        ...


class MatrixSystem:
    """Mixin: the step operator from matrices() and force()."""

    def step_operator(self, t, q, v, c_d, c_k):
        m, d, k = self.matrices(t)
        return m + c_d * d + c_k * k, self.force(t) - d @ v - k @ q


@dataclass
class NewmarkState:
    step: int
    t: float
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray


def initial_state(system: TimeVaryingSystem, t0: float, q0: np.ndarray, v0: np.ndarray) -> NewmarkState:
    m, d, k = system.matrices(t0)
    rhs = system.force(t0) + system.contact_force(t0, q0, v0) - d @ v0 - k @ q0
    return NewmarkState(0, t0, q0.copy(), v0.copy(), np.linalg.solve(m, rhs))


def newmark_step(system: TimeVaryingSystem, state: NewmarkState, dt: float, gamma: float = 0.5,
                 beta: float = 0.25, tol: float = 1e-10, max_iter: int = 50,
                 contraction: float = CONTRACTION) -> NewmarkState:
    """One step. Where a change of the contact force exceeds ``contraction`` times the one before and the
    system gives its contact's directions, the iteration takes Newton's step on the penetrations from
    there on (:mod:`bladerub.solvers.timestep.contact_newton`; np.inf: the fixed point throughout), and its
    iterates are accepted once they stall at the force's rounding (STALLED)."""
    t = state.t + dt
    c_q, c_v = beta * dt**2, gamma * dt
    q_pred = state.q + dt * state.v + dt**2 * (0.5 - beta) * state.a
    v_pred = state.v + dt * (1.0 - gamma) * state.a
    lhs, base = system.step_operator(t, q_pred, v_pred, c_v, c_q)
    lu = scipy.linalg.lu_factor(lhs, check_finite=False)
    g = system.contact_force(t, q_pred, v_pred)
    a = scipy.linalg.lu_solve(lu, base + g, check_finite=False)
    last_change, newton = np.inf, None
    for _ in range(max_iter):
        q = q_pred + c_q * a
        v = v_pred + c_v * a
        g_new = system.contact_force(t, q, v)
        change = np.abs(g_new - g).max()
        g = g_new
        size = max(1.0, np.abs(g).max())
        if change <= tol * size or (newton is not None and STALLED * size >= change > contraction * last_change):
            break
        fixed_point = scipy.linalg.lu_solve(lu, base + g, check_finite=False)
        if newton is None and change > contraction * last_change and hasattr(system, "contact_directions"):
            loads, reads = system.contact_directions(t, q)          # (blades, n) each
            z = scipy.linalg.lu_solve(lu, loads.T, check_finite=False)
            newton = (z, reads, c_q * reads @ z)
        last_change = change
        if newton is None:
            a = fixed_point
        else:
            z, reads, compliance = newton
            change = c_q * reads @ (fixed_point - a)
            penetrations, slopes = system.contact_slopes(t, q)
            # a blade out of contact that the fixed point's step would take in: the law's start, F ≈ k_c δ'
            active = (penetrations > 0.0) | (penetrations + change > 0.0)
            offsets = np.where(active & (penetrations <= 0.0), slopes * penetrations, 0.0)
            slopes = np.where(active, slopes, 0.0)
            step = np.linalg.solve(np.eye(slopes.size) - compliance * slopes, change + compliance @ offsets)
            a = fixed_point + z @ (slopes * step + offsets)
    else:
        raise ContactIterationError(f"the contact force did not converge in {max_iter} iterations at t = {t:.6g} s "
                                    f"(step {state.step + 1})", state.step + 1, t)
    a = scipy.linalg.lu_solve(lu, base + g, check_finite=False)
    return NewmarkState(state.step + 1, t, q_pred + beta * dt**2 * a, v_pred + gamma * dt * a, a)


def integrate(system: TimeVaryingSystem, state: NewmarkState, dt: float, n_steps: int,
              on_step: Callable[[NewmarkState], None] | None = None, gamma: float = 0.5, beta: float = 0.25,
              limit: float = np.inf) -> NewmarkState:
    """n_steps steps; raises Diverged as soon as q is not finite or some |q_i| exceeds ``limit``."""
    for _ in range(n_steps):
        state = newmark_step(system, state, dt, gamma, beta)
        size = np.abs(state.q).max()
        if not size <= limit:
            raise Diverged(f"the solution diverged at t = {state.t:.6g} s (step {state.step}): "
                           f"max |q| = {size:.3g}", state.step, state.t, finite=bool(np.isfinite(size)))
        if on_step is not None:
            on_step(state)
    return state
