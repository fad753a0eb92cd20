"""A rigid-body motion (the twist left free) is one mode for every modal method and solver, and Eq. (13) leaves it out.

Without a torsional restraint K is singular by the rigid twist: every shaft node turning alike about the
axis, no blade deforming (tests/test_properties.py checks that null vector on random systems). Its λ is 0
in exact arithmetic; the solvers used to return it as round-off, the sparse and tracked ones as a
1e-5 Hz "mode", the dense and reduced ones not at all (at 3000 rev/min none of them). Now a mode whose
Rayleigh quotient on the Jacobi-scaled stiffness is at round-off is a rigid-body
motion (model.assembly.rigid_body_split), reported first by every method and solver with λ = 0 and the
family "rigid twist". References: the rigid twist's shape in closed form, the dense solve for the
frequencies of the other solvers (to their stated 1e-8) and of Floquet (its 1e-6), and for Eq. (13) a
Jeffcott rotor whose first two elastic frequencies are closed forms.
"""

import numpy as np
import pytest

from bladerub.model.assembly import build_model, node_dofs, rayleigh_coefficients
from bladerub.model.shaft import TZ
from bladerub.model.system import load_system
from bladerub.studies.campbell import campbell, reduction_basis
from bladerub.studies.modes import modes_at, modes_reaching
from test_settling import jeffcott  # tests/ is on sys.path under pytest

SOLVERS = ("dense", "sparse", "reduced", "tracked")


@pytest.fixture(scope="module")
def free_rig():
    system = load_system("test-rig")
    assert system.torsional_restraint is not None
    return build_model(system.replace("torsional_restraint", None)), build_model(system)


def rigid_twist(model) -> np.ndarray:
    """The rigid twist in closed form: every shaft node's TZ alike, unit length, on the model's free DOFs."""
    twist = np.zeros(len(model.dofs_full))
    twist[[node_dofs(i)[TZ] for i in range(1, model.system.shaft.n_nodes + 1)]] = 1.0
    twist = twist[model.free]
    return twist / np.linalg.norm(twist)


@pytest.mark.parametrize("speed_rpm, method", [(0.0, "auto"), (3000.0, "auto"), (3000.0, "frozen")])
def test_every_solver_returns_the_same_modes_with_the_rigid_twist_flagged_first(free_rig, speed_rpm, method):
    model, _ = free_rig
    count = 10
    basis = reduction_basis(model, np.array([0.0, 3000.0]), count)
    got = {solver: modes_at(model, speed_rpm, count=count, method=method, solver=solver,
                            basis=basis if solver == "reduced" else None) for solver in SOLVERS}
    reference = got["dense"]
    for solver, modes in got.items():
        assert len(modes) == count, solver
        assert list(modes.rigid) == [True] + [False] * (count - 1), solver
        assert modes.family[0] == "rigid twist" and modes.exponent[0] == 0 and modes.damping_ratio[0] == 0
        # the shape is the rigid twist of the closed form (up to its sign)
        assert abs(np.vdot(rigid_twist(model), modes.shapes[:, 0])) == pytest.approx(1.0, abs=1e-9)
        np.testing.assert_allclose(modes.frequency_hz[1:], reference.frequency_hz[1:], rtol=1e-8, err_msg=solver)
        assert list(modes.family) == list(reference.family), solver
        assert np.all(modes.frequency_hz[1:] > 50.0)   # the lowest elastic mode: axial, 78.6 Hz


def test_floquet_returns_the_rigid_twist_as_the_rotating_frame_does(free_rig):
    model, _ = free_rig
    exact = modes_at(model, 3000.0, count=8, method="rotating-frame")
    floquet = modes_at(model, 3000.0, count=8, method="floquet")
    assert floquet.method == "floquet" and list(floquet.rigid) == list(exact.rigid) == [True] + [False] * 7
    np.testing.assert_allclose(floquet.frequency_hz[1:], exact.frequency_hz[1:], rtol=2e-6)   # Floquet: about 1e-6


def test_a_campbell_diagram_has_one_rigid_twist_branch_at_0_hz_with_every_solver(free_rig):
    model, _ = free_rig
    speeds = np.linspace(0.0, 6000.0, 4)
    diagrams = {solver: campbell(model, speeds, count=8, solver=solver) for solver in SOLVERS}
    reference = diagrams["dense"]
    for solver, ds in diagrams.items():
        assert ds.sizes["mode"] == reference.sizes["mode"], solver
        rigid = ds.family.values == "rigid twist"
        assert np.all(rigid[:, 0]) and not rigid[:, 1:].any(), solver    # one branch, the lowest
        assert np.all(ds.frequency_hz.values[:, 0] == 0.0)
        np.testing.assert_allclose(ds.frequency_hz.values[:, 1:], reference.frequency_hz.values[:, 1:], rtol=1e-8)
    assert np.isnan(reference.attrs["onset_speed_rpm"])   # the rigid twist's λ = 0 is no instability


def test_the_natural_modes_a_feature_lies_near_leave_the_rigid_twist_out(free_rig):
    # at 1000 rev/min 1× (16.7 Hz) lies nearer 0 Hz than the lowest elastic mode (78.6 Hz): no resonance there
    model, _ = free_rig
    near = modes_reaching(model, 1000.0, 200.0)
    assert not near.rigid.any() and near.frequency_hz.min() > 50.0


def test_a_held_twist_has_no_rigid_mode(free_rig):
    _, held = free_rig
    assert held.rigid_body_shapes.shape[1] == 0
    assert not modes_at(held, 3000.0, count=10, solver="sparse").rigid.any()


def test_rayleigh_damping_takes_the_first_two_elastic_frequencies_with_the_twist_free(tmp_path):
    """Eq. (13) on a Jeffcott rotor with its twist free: f1 the lateral mode, the disk's mass on the shaft's
    48EI/L³ in series with both bearings; f2 the conical one, the disk's diametral inertia on the tilt stiffness
    2a²/(1/k_b + a³/3EI) of two half-shafts (a = L/2) pinned on the bearings (the shaft's shear and mass left
    out, 2e-4 and 1e-4). Before, f1 was the free twist's round-off (2e-3 Hz): ζ = 0.0 instead of 3.52 1/s."""
    xi1, xi2 = 0.02, 0.03
    free = build_model(jeffcott(tmp_path, restraint="", xi1=xi1, xi2=xi2))
    assert free.rigid_body_shapes.shape[1] == 1
    ei, a, kb, mass, diametral = 2.0e11 * np.pi * 0.05**4 / 64, 0.25, 1.0e5, 10.0, 0.05
    lateral = np.sqrt(1.0 / (1.0 / (48 * ei / (2 * a) ** 3) + 1.0 / (2 * kb)) / mass) / (2 * np.pi)
    conical = np.sqrt(2 * a**2 / (1.0 / kb + a**3 / (3 * ei)) / diametral) / (2 * np.pi)
    np.testing.assert_allclose(free.rest_frequencies(), [lateral, conical], rtol=5e-4)
    w1, w2 = 2 * np.pi * lateral, 2 * np.pi * conical   # Eq. (13): ξ_i = ζ/(2ω_i) + ηω_i/2 at both
    zeta = 2 * w1 * w2 * (xi1 * w2 - xi2 * w1) / (w2**2 - w1**2)
    eta = 2 * (xi2 * w2 - xi1 * w1) / (w2**2 - w1**2)
    np.testing.assert_allclose(free.rayleigh, (zeta, eta), rtol=2e-3)
    # the held twist's torsional mode (219 Hz) lies above both: the same fit, to round-off
    held = build_model(jeffcott(tmp_path, xi1=xi1, xi2=xi2))
    np.testing.assert_allclose(free.rayleigh, held.rayleigh, rtol=1e-8)
    assert free.rayleigh == rayleigh_coefficients(*free.rest_frequencies(), xi1, xi2)


def test_the_modes_command_lists_the_rigid_twist_and_leaves_it_out_of_the_damping(tmp_path, capsys):
    from bladerub.cli import main
    from bladerub.model.serialise import save_system

    path = tmp_path / "free.toml"
    save_system(load_system("test-rig").replace("torsional_restraint", None), path)
    assert main(["modes", str(path), "--count", "3"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert "rigid twist" in lines[2] and "rigid twist" not in "".join(lines[3:5])
    # the smallest damping ratio is the elastic modes' (the lateral pair's 0.0415), not the rigid twist's 0
    assert any(line.startswith("stable: every elastic mode listed decays") and "0.0415" in line for line in lines)
    assert lines[-1].startswith("rigid-body modes") and lines[-1].endswith(": 1")
