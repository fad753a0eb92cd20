"""Stiff contact: Newton's step on the penetrations converges where the fixed-point contact iteration cannot.

The fixed point a ← x_base + A⁻¹ g(q_pred + β dt² a) contracts at a rate of about β dt² k_c times
the compliance between tip and casing: a stiff contact or a long step makes it diverge, and the
contact iteration then switches to Newton's step (bladerub.solvers.timestep.contact_newton). References: the
Newmark step of a mass hitting a linear wall solved in closed form, the compiled loop against the
reference integrator, and the same run at smaller time steps (which the fixed point can do alone).
"""

from __future__ import annotations

import copy
import tomllib
from dataclasses import replace

import numpy as np
import pytest

from bladerub.contact.rubbing_rotor import RubbingRotor
from bladerub.errors import ContactIterationError
from bladerub.model.case import BUILTIN_CASES, RunOptions
from bladerub.model.system import System
from bladerub.solvers.timestep.newmark import MatrixSystem, NewmarkState, initial_state, newmark_step
from bladerub.store import presets
from bladerub.studies.runup import RunUpRotor, SpeedRamp, run_up
from bladerub.studies.simulate import simulate

BASE = tomllib.loads(presets.read_text("test-rig")[0])
SIGNALS = ("rotor_x", "rotor_y", "casing_x", "casing_y", "blade_bending", "penetration", "normal_force",
           "tangential_force")


class MassOnWall(MatrixSystem):
    """A free mass m at q, a wall at q = 0 that pushes back with k q where q > 0 (the rub law's shape, linear)."""

    n_dof = 1

    def __init__(self, mass: float, stiffness: float):
        self.mass, self.stiffness = mass, stiffness

    def matrices(self, t):
        return np.array([[self.mass]]), np.zeros((1, 1)), np.zeros((1, 1))

    def force(self, t):
        return np.zeros(1)

    def contact_force(self, t, q, v):
        return -self.stiffness * np.maximum(q, 0.0)

    def contact_directions(self, t, q):
        return np.array([[-1.0]]), np.array([[1.0]])

    def contact_slopes(self, t, q):
        return q.copy(), np.array([self.stiffness])


def test_a_mass_hitting_a_stiff_wall_takes_the_closed_form_newmark_steps():
    # ω dt = 3: the fixed point multiplies the penetration's error by -(ω dt)²/4 = -2.25 an iteration.
    # In contact the average-acceleration rule turns (√k q, √m v) by φ = 2 atan(ω dt / 2) a step, so
    # from q = 0, v = V the first step ends at q = V/ω sin φ, v = V cos φ; the second leaves the wall
    # (φ > π/2) and is free flight: q + dt v + dt²/4 a, v + dt/2 a with a = -ω² q the first step's.
    mass, stiffness, speed = 2.0, 8.0e6, 0.3
    omega = np.sqrt(stiffness / mass)
    dt = 3.0 / omega
    wall = MassOnWall(mass, stiffness)
    start = initial_state(wall, 0.0, np.zeros(1), np.array([speed]))
    with pytest.raises(ContactIterationError):
        newmark_step(wall, start, dt, contraction=np.inf)          # the fixed point alone
    first = newmark_step(wall, start, dt)
    phi = 2.0 * np.arctan(omega * dt / 2.0)
    assert first.q[0] == pytest.approx(speed / omega * np.sin(phi), rel=1e-12)
    assert first.v[0] == pytest.approx(speed * np.cos(phi), rel=1e-12)
    second = newmark_step(wall, first, dt)
    a1 = -omega**2 * first.q[0]
    assert second.q[0] == pytest.approx(first.q[0] + dt * first.v[0] + dt**2 / 4 * a1, rel=1e-12)
    assert second.v[0] == pytest.approx(first.v[0] + dt / 2 * a1, rel=1e-12)
    assert second.a[0] == 0.0


def stiff_case(factor: float):
    """Case 4 with the casing's contact stiffness ``factor`` times its mount's (the rub law's k_c)."""
    d = copy.deepcopy(BASE)
    d["casing"]["contact_stiffness"] = factor * d["casing"]["kx"]
    system = System.from_dict(d)
    return replace(BUILTIN_CASES["case4"], system=system)


def reference_steps(case, dt: float, n_steps: int, contraction: float | None = None, rotor=None) -> NewmarkState:
    """n_steps of the reference integrator from the static state (of ``rotor``, by default the case's own)."""
    rotor = rotor or RubbingRotor(case.system, case)
    state = initial_state(rotor, 0.0, *rotor.static_state())
    options = {} if contraction is None else {"contraction": contraction}
    for _ in range(n_steps):
        state = newmark_step(rotor, state, dt, **options)
    return state


@pytest.mark.slow
def test_stiff_contact_that_the_fixed_point_cannot_converge_now_equals_the_reference():
    # k_c 70 times the mount's at the case's own step (4e-5 s): the fixed point alone fails at step 358
    case = stiff_case(70.0)
    with pytest.raises(ContactIterationError):
        reference_steps(case, 4e-5, 400, contraction=np.inf)
    run = {"duration": 0.016, "transient": 0.0, "dt": 4e-5, "output_every": 1, "samples_per_revolution": None}
    fast, reference = (simulate(case, RunOptions(**run, integrator=kind)) for kind in ("compiled", "reference"))
    assert reference.normal_force.values.max() > 100.0
    for signal in SIGNALS:
        ref = reference[signal].values
        assert np.abs(fast[signal].values - ref).max() <= 1e-9 * np.abs(ref).max(), signal


@pytest.mark.slow
def test_stiff_contact_solved_by_newton_converges_at_second_order_to_small_steps():
    # k_c 300 times the mount's: the fixed point alone fails within these 0.03 s at every step from
    # 8e-5 to 2e-5 s (where a blade comes into contact, at δ → 0⁺, where the law is steepest: k_c).
    # Average acceleration is second order: halving the step divides the error by about four.
    case = stiff_case(300.0)
    with pytest.raises(ContactIterationError):
        reference_steps(case, 8e-5, 375, contraction=np.inf)
    runs = {dt: simulate(case, RunOptions(duration=0.03, transient=0.0, dt=dt, output_every=round(8e-5 / dt),
                                          samples_per_revolution=None))
            for dt in (8e-5, 4e-5, 1e-5)}
    fine = runs[1e-5].rotor_x.values
    errors = [np.abs(runs[dt].rotor_x.values - fine).max() / np.abs(fine).max() for dt in (8e-5, 4e-5)]
    assert runs[1e-5].normal_force.values.max() > 100.0
    assert errors[1] < 5e-3
    assert 3.0 < errors[0] / errors[1] < 6.0


@pytest.mark.slow
def test_stiff_contact_in_a_run_up_equals_the_reference():
    # the varying-speed iteration (acceleration and contact force together) takes Newton's step too
    case = stiff_case(1000.0)
    ramp = SpeedRamp(900.0, 1500.0, ramp_s=0.02, settle_s=0.01)
    with pytest.raises(ContactIterationError):
        reference_steps(case, 4e-5, 750, contraction=np.inf, rotor=RunUpRotor(case.system, case, ramp))
    runs = [run_up(case, ramp, RunOptions(dt=4e-5, output_every=1, integrator=kind))
            for kind in ("compiled", "reference")]
    assert runs[1].normal_force.values.max() > 100.0
    for name in ("rotor_x", "casing_x_acc", "blade_bending", "normal_force"):
        ref = runs[1][name].values
        assert np.abs(runs[0][name].values - ref).max() <= 1e-9 * np.abs(ref).max(), name
