"""The periodic forced response on the hubs' Schur complement (HubHill) against the dense Hill solve.

Both balance the same truncation (harmonics −K..K) of the same equations; the dense one
(periodic_response) solves the whole (2K+1) n system at once, HubHill per harmonic on the DOFs off the
hubs plus a dense solve on the hubs: they must agree to round-off times the conditioning (1e-8 asked).
Checked on made-up hub-and-leaf systems (random values, unsymmetric: gyroscopic and cross-coupled
terms), on one without any θ-dependent entry (no hub: one solve per forced harmonic), on the test
rig (near its first critical, where the system is worst conditioned) and on a small two-stage rotor.
"""

import numpy as np
import pytest

from bladerub.model.assembly import build_model, node_dofs
from bladerub.model.system import load_system
from bladerub.solvers.periodic.forced_response import HubHill, periodic_response
from bladerub.store.presets import read_text


def dense(values: np.ndarray, rows, cols, n: int) -> np.ndarray:
    out = np.zeros((5, n, n))
    out[:, rows, cols] = values
    return out


def hub_and_leaves(seed: int, varying: bool = True):
    """A chain of 8 DOFs with a 3-DOF hub in its middle and four 2-DOF leaves on the hub; the θ-dependent
    entries (harmonics 1..4) are the hub's own and its couplings to the leaves."""
    rng = np.random.default_rng(seed)
    n_chain, hub, n = 8, np.array([3, 4, 5]), 8 + 4 * 2
    pairs = {(i, j) for i in range(n_chain) for j in range(n_chain) if abs(i - j) <= 1}
    leaves = [8 + 2 * b + np.arange(2) for b in range(4)]
    for leaf in leaves:
        pairs |= {(i, j) for i in leaf for j in leaf} | {(i, h) for i in leaf for h in hub} | {(h, i) for i in leaf for h in hub}
    pairs |= {(i, j) for i in hub for j in hub}
    rows, cols = np.array(sorted(pairs)).T
    in_hub = np.isin(rows, hub) | np.isin(cols, hub)
    out = []
    for scale in (1.0, 0.05, 1e3):                   # M, D, K
        values = np.zeros((5, rows.size))
        values[0] = rng.normal(size=rows.size) * scale
        values[0, rows == cols] += 6 * scale         # diagonally dominant, well posed
        if varying:
            values[1:, in_hub] = 0.1 * scale * rng.normal(size=(4, in_hub.sum()))
        out.append(values)
    force = np.zeros((5, n))
    force[:3] = rng.normal(size=(3, n))
    return rows, cols, n, out, force


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("n_harmonics", [2, 3, 5])
def test_hub_schur_solve_equals_the_dense_hill_solve_on_hub_and_leaf_systems(seed, n_harmonics):
    rows, cols, n, (m, d, k), f = hub_and_leaves(seed)
    speed = 7.0 + seed
    got = HubHill(rows, cols, n).solve(m, d, k, f, speed, n_harmonics)
    want = periodic_response(dense(m, rows, cols, n), dense(d, rows, cols, n), dense(k, rows, cols, n), f, speed,
                             n_harmonics)
    assert np.abs(want[2:]).max() > 1e-3 * np.abs(want[1]).max()     # the harmonics do couple
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-11 * np.abs(want).max())


def test_without_any_theta_dependent_entry_the_harmonics_are_solved_apart():
    rows, cols, n, (m, d, k), f = hub_and_leaves(4, varying=False)
    solver = HubHill(rows, cols, n, hub_hint=np.array([3, 4, 5]))
    assert solver.hub(m, d, k).size == 0              # the hint is dropped: nothing varies
    got = solver.solve(m, d, k, f, 5.0, 3)
    want = periodic_response(dense(m, rows, cols, n), dense(d, rows, cols, n), dense(k, rows, cols, n), f, 5.0, 3)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * np.abs(want).max())
    assert np.all(got[3] == 0)                         # harmonic 3 has no force and no coupling


def disk_hint(model) -> np.ndarray:
    position = np.full(len(model.dofs_full), -1)
    position[model.free] = np.arange(model.n_dof)
    hint = np.concatenate([position[node_dofs(d.node)] for d in model.system.disks])
    return hint[hint >= 0]


def small_two_stage(tmp_path) -> str:
    text = read_text("two-stage")[0]
    for old, new in (("count = 12", "count = 5"), ("count = 16", "count = 6"), ("n_modes = 3", "n_modes = 2")):
        text = text.replace(old, new)
    path = tmp_path / "small-two-stage.toml"
    path.write_text(text)
    return str(path)


@pytest.mark.parametrize("name, speeds_rpm", [("test-rig", (2000.0, 7990.0, 11000.0)),
                                              ("small-two-stage", (1500.0, 6100.0))])
@pytest.mark.parametrize("hinted", [False, True])
def test_hub_schur_solve_equals_the_dense_hill_solve_on_rotors(name, speeds_rpm, hinted, tmp_path):
    system = load_system(small_two_stage(tmp_path) if name == "small-two-stage" else name)
    model = build_model(system, 3000.0)
    rows, cols = model.harmonic_pattern
    solver = HubHill(rows, cols, model.n_dof, disk_hint(model) if hinted else None)
    for speed_rpm in speeds_rpm:
        speed = speed_rpm * np.pi / 30
        got = solver.solve(*model.harmonic_entries(speed), speed, 3)
        want = periodic_response(*model.equation_harmonics(speed), speed, 3)
        assert solver.hub(*model.harmonic_entries(speed)[:3]).size >= 4
        # measured 2.8e-9 at the rig's first critical (7994 rev/min), 2e-13 away from it
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-8 * np.abs(want).max())
