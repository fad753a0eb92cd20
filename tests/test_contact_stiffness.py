"""casing.contact_stiffness: the rub law's own k_c, against the quasi-static limit of two springs in series.

At rest (Ω = 0, no unbalance force) with frictionless contact, the eccentric casing presses blade 1
(at ϑ = 0) by δ0. With the rotor and the blades made practically rigid, the only compliances left are
the contact's, 1/k_c, and the casing mount's, 1/k_cX, so the static normal force is

    F = δ0 / (1/k_c + 1/k_cX),

k_c = casing.contact_stiffness where given, else k_cX (the paper's choice: F = k_cX δ0 / 2, the mount
counted twice). The static state is solved from the assembled equations K q = f_rub(q) (frictionless,
the rub force keeps its direction, so a root in the force's size), not from the formula.
"""

from __future__ import annotations

import copy
import tomllib

import numpy as np
import pytest
import scipy.optimize

from bladerub.contact.law import NORMAL
from bladerub.contact.rubbing_rotor import RubbingRotor
from bladerub.errors import ConfigError
from bladerub.model.case import Case
from bladerub.model.system import System
from bladerub.store import presets

BASE = tomllib.loads(presets.read_text("test-rig")[0])
DELTA0_UM = 2.0


def rigid_rotor(contact_stiffness: float | None) -> System:
    """The rig with a shaft, bearings and blades a million times stiffer: their compliance drops out."""
    d = copy.deepcopy(BASE)
    d["materials"]["rigid"] = {"density": 7800.0, "youngs_modulus": 2e17, "poisson_ratio": 0.3}
    d["shaft"]["material"] = "rigid"
    d["blades"]["material"] = "rigid"
    for b in d["bearings"]:
        b.update(kx=1.5e13, ky=1.5e13, kz=4e12)
    if contact_stiffness is not None:
        d["casing"]["contact_stiffness"] = contact_stiffness
    return System.from_dict(d)


def static_normal_force(system: System) -> float:
    """F_n of blade 1 in the static state: the one F whose deflection K⁻¹ F b leaves the law giving F back."""
    # at rest: a Case runs at a speed above 0, the rotor's equations start at the speed given
    rotor = RubbingRotor(system, Case("push", "test-rig", 986.4, DELTA0_UM, (1, 2, 3, 4), friction_coefficient=0.0),
                         speed_rpm=0.0)
    stiffness = rotor.matrices(0.0)[2]
    rest = np.zeros(rotor.n_dof)
    direction = rotor.contact_force(0.0, rest, rest) / rotor.last_contact[NORMAL, 0]   # b: the force per newton
    unit_deflection = np.linalg.solve(stiffness, direction)

    def mismatch(force: float) -> float:
        q = force * unit_deflection
        rotor.contact_force(0.0, q, rest)
        assert np.count_nonzero(rotor.last_contact[NORMAL]) <= 1    # blade 1 alone touches
        return force - rotor.last_contact[NORMAL, 0]

    return scipy.optimize.brentq(mismatch, 0.0, 2.0 * rotor.last_contact[NORMAL, 0] + 1.0, xtol=1e-14, rtol=1e-13)


K_CX = BASE["casing"]["kx"]


@pytest.mark.parametrize("contact_stiffness", [None, 1e6, 3e7, 1e10])
def test_static_push_is_the_contact_and_the_mount_in_series(contact_stiffness):
    k_c = K_CX if contact_stiffness is None else contact_stiffness
    expected = DELTA0_UM * 1e-6 / (1.0 / k_c + 1.0 / K_CX)
    assert static_normal_force(rigid_rotor(contact_stiffness)) == pytest.approx(expected, rel=1e-4)


def test_without_contact_stiffness_the_mount_counts_twice():
    """The paper's law on a rigid rotor: half the force a rigid wall on the same mount would give."""
    default = static_normal_force(rigid_rotor(None))
    assert default == pytest.approx(0.5 * K_CX * DELTA0_UM * 1e-6, rel=1e-4)
    assert static_normal_force(rigid_rotor(1e12)) == pytest.approx(2.0 * default, rel=1e-4)


@pytest.mark.parametrize("value", [0.0, -1e6, "stiff", float("nan")])
def test_bad_contact_stiffness_is_named(value):
    d = copy.deepcopy(BASE)
    d["casing"]["contact_stiffness"] = value
    with pytest.raises(ConfigError, match=r"^casing\.contact_stiffness"):
        System.from_dict(d)


def test_check_says_which_contact_stiffness_the_law_uses(tmp_path, capsys):
    from bladerub.cli import main

    assert main(["check", "test-rig"]) == 0
    out = capsys.readouterr().out
    assert "k_c = casing.kx = 3e+06 N/m" in out and "counts twice" in out and "1.5e+06 N/m" in out
    path = tmp_path / "wall.toml"
    path.write_text(presets.read_text("test-rig")[0].replace("[casing]\n", "[casing]\ncontact_stiffness = 3e7\n"))
    assert main(["check", str(path)]) == 0
    out = capsys.readouterr().out
    assert "casing.contact_stiffness = 3e+07 N/m" in out and "2.727e+06 N/m" in out   # 1/(1/3e7 + 1/3e6)
