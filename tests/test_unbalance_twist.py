"""The 1× unbalance response with the twist held and with it free, against closed forms.

An eccentric disk (mass m, eccentricity e) on a Jeffcott rotor spinning at Ω whirls, with its
twist held by a constant-speed drive, as X = 2 Re(X̂ e^{iΩt}), |2X̂| = meΩ²/|Z|, Z = k(Ω) − mΩ²
(k(Ω) the shaft in series with the damped bearings), lagging the unbalance by β = arg Z; the drive
supplies the torque meΩ²A sin β that the whirl's damping draws.

With the twist free, the linearised equations (the disk at angle Ωt + φ, cos(Ωt + φ) ≈ cos Ωt −
φ sin Ωt) have a periodic steady state only where that mean torque vanishes: the free twist turns
the unbalance by a constant φ0 until the response is in phase with it (or against it), which in
the linearised force e(1 + iφ0) takes φ0 = tan β and gives |2X̂| = meΩ²/|Re Z|: the undamped
response, 1/|cos β| times the held one, unbounded at the critical speed. The exact equations have
no such state: turning the unbalance by any φ0 leaves the lag β and the drag torque as they were,
so a free rotor slows down (docs/dynamics.md, "Unbalance response with the twist free").
"""

import numpy as np
import pytest

from bladerub.model.system import load_system
from bladerub.studies.unbalance import unbalance_response
from test_unbalance import CB, DIAMETER, E, ECC, JEFFCOTT, KB, LENGTH, MASS  # tests/ is on sys.path under pytest

RESTRAINT = "[torsional_restraint]\nnode = 1\n"


def stiffness(omega):
    shaft = 48 * E * (np.pi * DIAMETER**4 / 64) / LENGTH**3
    return 1.0 / (1.0 / shaft + 1.0 / (2 * KB + 2j * omega * CB))


def systems(tmp_path):
    assert RESTRAINT in JEFFCOTT
    held_path, free_path = tmp_path / "held.toml", tmp_path / "free.toml"
    held_path.write_text(JEFFCOTT)
    free_path.write_text(JEFFCOTT.replace(RESTRAINT, ""))
    return load_system(str(held_path)), load_system(str(free_path))


def x_amplitude(system, speeds):
    return unbalance_response(system, speeds, nodes=(2,)).amplitude.sel(node=2, direction="X").values


def test_the_free_twist_gives_the_undamped_response_of_the_linearised_equations(tmp_path):
    held_system, free_system = systems(tmp_path)
    # below and above the critical (about 1335 rev/min), apart: the free twist's singular peak is not bracketed
    below, above = np.array([900.0, 1200.0, 1330.0]), np.array([1400.0, 1500.0, 1800.0, 2400.0])
    speeds = np.concatenate([below, above])
    omega = speeds * 2 * np.pi / 60
    z = stiffness(omega) - MASS * omega**2
    held = np.concatenate([x_amplitude(held_system, below), x_amplitude(held_system, above)])
    free = np.concatenate([x_amplitude(free_system, below), x_amplitude(free_system, above)])
    force = MASS * ECC * omega**2
    np.testing.assert_allclose(held, force / np.abs(z), rtol=3e-3)
    # the ratio is 1/|cos β|: under 1 % well below the critical, many times near it; there the closed form's
    # neglected shear and shaft mass (2e-4 of the compliance) count 1/|cos β| times more, as Re Z is small
    amplification = 1 / np.abs(np.cos(np.angle(z)))
    assert np.all(np.abs(free / (force / np.abs(z.real)) - 1) < 3e-3 * amplification)
    ratio = free / held
    assert np.all(np.abs(ratio / amplification - 1) < 3e-3 * amplification)
    assert ratio[0] < 1.01 and ratio[speeds == 1330.0][0] > 4


@pytest.mark.xfail(strict=True, raises=ZeroDivisionError,
                   reason="studies/unbalance.py: the free twist's undamped peak has both half-power points at the "
                          "peak, and the amplification factor divides by N2 - N1 = 0 (left to the lead: another "
                          "helper edits unbalance.py)")
def test_a_free_twist_rotor_through_its_critical_gives_a_response_not_a_traceback(tmp_path):
    _, free_system = systems(tmp_path)
    unbalance_response(free_system, np.arange(900.0, 2400.0, 100.0), nodes=(2,))
