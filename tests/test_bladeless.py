"""A rotor without blades simulates: a plain rotor's unbalance response, against the frequency domain.

The reference is the harmonic-balance steady state of the same linear time-periodic equations
(solvers/periodic/forced_response.py), a frequency-domain solution with no time stepping; the time integration
starts from the static state and must have settled onto it after the transient.
"""

from __future__ import annotations

import json
import re
import numpy as np
import pytest

from bladerub.cli import main
from bladerub.contact.rubbing_rotor import RubbingRotor
from bladerub.errors import ConfigError
from bladerub.model.assembly import node_dofs
from bladerub.model.case import Case, RunOptions
from bladerub.model.system import load_system
from bladerub.post.features import fault_features
from bladerub.post.signals import harmonic_amplitudes
from bladerub.solvers.periodic.forced_response import periodic_response
from bladerub.store.presets import read_text
from bladerub.studies.simulate import simulate

SPEED_RPM = 6000.0   # 100 Hz, below the rig's conical modes (133 Hz): a well-amplified unbalance response


def rig_text(drop: tuple[str, ...]) -> str:
    """The test-rig preset without the named tables ([blades], [casing])."""
    text = read_text("test-rig")[0]
    for table in drop:
        text = re.sub(rf"\n\[{table}\]\n(?:[^\[\n].*\n|\n)*", "\n", text)
    return text


@pytest.fixture(scope="module")
def plain_rotor(tmp_path_factory):
    path = tmp_path_factory.mktemp("plain") / "plain.toml"
    path.write_text(rig_text(("blades", "casing")), encoding="utf-8")
    system = load_system(path)
    assert system.blades is None and system.casing is None
    return str(path)


@pytest.mark.slow
def test_plain_rotor_unbalance_response_matches_harmonic_balance(plain_rotor):
    case = Case("plain", plain_rotor, SPEED_RPM, 0.0, (), output_node=4)
    run = RunOptions(duration=0.2, transient=0.5, dt=2e-5)
    ds = simulate(case, run)
    assert "casing_x" not in ds and "normal_force" not in ds and ds.sizes["blade"] == 0
    rotor = RubbingRotor(load_system(plain_rotor), case)
    q = periodic_response(rotor.mass_h, rotor.damping_h, rotor.stiffness_h, rotor.force_h, rotor.speed)
    x, y = rotor._position[node_dofs(4)][:2]
    dt = float(ds.time[1] - ds.time[0])
    n_rev = int(ds.attrs["revolutions"])
    for name, dof in (("rotor_x", x), ("rotor_y", y)):
        h = harmonic_amplitudes(ds[name].values, dt, n_rev, 4)
        assert h[0] == pytest.approx(2 * abs(q[1][dof]), rel=2e-4)   # measured: 3.2e-5
        assert h[0] > 1e-6                        # an unbalance response worth the name
        assert np.all(h[1:] < 1e-3 * h[0])        # a plain rotor answers an unbalance at 1× only
    features = fault_features(ds)
    assert set(features["signals"]) == {"rotor_x", "rotor_theta_z"} and features["blades"] == []


def test_compiled_and_reference_integrators_agree_without_blades(plain_rotor):
    case = Case("plain", plain_rotor, SPEED_RPM, 0.0, ())
    runs = [simulate(case, RunOptions(duration=0.02, transient=0.0, dt=4e-5, integrator=i))
            for i in ("compiled", "reference")]
    scale = np.abs(runs[1].rotor_x.values).max()
    assert np.abs(runs[0].rotor_x.values - runs[1].rotor_x.values).max() <= 1e-9 * scale


def test_bladeless_rotor_in_a_casing_is_a_plain_rotor(tmp_path):
    # a casing belongs to a bladed stage: with no blades to rub it, it is checked and left out
    path = tmp_path / "no-blades.toml"
    path.write_text(rig_text(("blades",)), encoding="utf-8")
    assert load_system(str(path)).casing is None
    ds = simulate(Case("plain", str(path), SPEED_RPM, 0.0, ()), RunOptions(duration=0.02, transient=0.0))
    assert ds.sizes["blade"] == 0 and "casing_x" not in ds
    assert np.abs(ds.rotor_x.values).max() > 0


def test_rubbing_without_a_casing_is_refused(plain_rotor):
    with pytest.raises(ConfigError, match="^casing"):
        RubbingRotor(load_system(plain_rotor), Case("plain", plain_rotor, SPEED_RPM, 50.0, (1,)))


@pytest.mark.slow
def test_cli_simulates_a_plain_rotor(plain_rotor, tmp_path, capsys):
    case = tmp_path / "plain-case.toml"
    case.write_text(f'system = {json.dumps(plain_rotor)}\nspeed_rpm = {SPEED_RPM}\noutput_node = 4\n', encoding="utf-8")
    out = tmp_path / "out"
    # at this speed the 40th order and the 5.3 kHz mode ask for a step below the default (the accuracy check)
    assert main(["simulate", str(case), "--out", str(out), "--duration", "0.05", "--transient", "0.02",
                 "--dt", "8e-6", "--quiet"]) == 0
    assert (out / "result.nc").is_file() and (out / "response.png").is_file()
    assert json.loads((out / "features.json").read_text())["signals"]["rotor_x"]["harmonics"][0] > 0


def test_a_sweep_of_a_rotor_without_a_casing_is_refused(plain_rotor, tmp_path):
    from bladerub.studies.sweep import SweepGrid, run_sweep

    with pytest.raises(ConfigError, match="^casing"):
        run_sweep(Case("plain", plain_rotor, SPEED_RPM, 0.0, ()), SweepGrid((1000.0,), (0.0,)), RunOptions(),
                  tmp_path, workers=0, progress=False)
