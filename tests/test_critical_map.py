"""The undamped critical speed map against the exact frequency equation of a beam on two end springs.

Reference: an Euler-Bernoulli beam of length L on two equal translational springs k at its ends, its
deflection w = A cos βx + B sin βx + C cosh βx + D sinh βx (β⁴ = ρA ω²/EI) with, at each end, no moment
(w'' = 0) and the spring's shear, EI w''' = -k w at x = 0 and EI w''' = +k w at x = L (the signs that give the
rigid bounce ω² = 2k/m as k -> 0). The four conditions on (A, B, C, D) make a determinant whose roots in β are
the natural frequencies at every k, derived here, not taken from the code. Its limits are checked too:
pinned-pinned (π/L)² √(EI/ρA) at large k; bounce √(2k/m), rock √(6k/m) and free-free (4.730/L)² √(EI/ρA) at
small k.

The shaft is slender (L/D = 50) so that the model's Timoshenko elements (shear, rotary inertia) and the
gyroscopic terms kept in the map (the critical speeds are solved at speed, synchronous forward whirl) move the
critical speeds by less than 0.2 % from the Euler-Bernoulli beam's natural frequencies: what is compared is the
map's critical speed with the frequency equation's root, within 0.3 %.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.optimize import brentq

from bladerub.cli import main
from bladerub.model.system import System
from bladerub.studies.critical_map import critical_map, map_crossings

LENGTH, DIAMETER, ELEMENTS = 1.0, 0.02, 30
E, RHO = 2.0e11, 7800.0
EI = E * np.pi * DIAMETER**4 / 64
RHO_A = RHO * np.pi * DIAMETER**2 / 4
MASS = RHO_A * LENGTH


def slender_shaft(bearing_k: float = 1e5, table: dict | None = None) -> dict:
    bearing = {"kxx": bearing_k, "kyy": bearing_k, "kz": 1e6} | (table or {})
    return {"name": "slender", "materials": {"steel": {"density": RHO, "youngs_modulus": E, "poisson_ratio": 0.3}},
            "shaft": {"material": "steel", "element_lengths": [LENGTH / ELEMENTS] * ELEMENTS,
                      "outer_diameters": [DIAMETER] * ELEMENTS},
            "bearings": [{"node": 1} | bearing, {"node": ELEMENTS + 1} | bearing]}


def spring_determinant(beta: float, k: float) -> float:
    """The determinant of the four end conditions on (A, B, C, D), rows with k scaled to stay O(1)."""
    kappa = k / (EI * beta**3)
    x = beta * LENGTH
    s, c, sh, ch = np.sin(x), np.cos(x), np.sinh(x), np.cosh(x)
    rows = np.array([
        [-1.0, 0.0, 1.0, 0.0],                                               # w''(0) = 0
        [kappa, -1.0, kappa, 1.0],                                           # EI w'''(0) = -k w(0)
        [-c, -s, ch, sh],                                                    # w''(L) = 0
        [s - kappa * c, -c - kappa * s, sh - kappa * ch, ch - kappa * sh],   # EI w'''(L) = k w(L)
    ])
    rows[1] /= 1.0 + kappa
    rows[2:] /= ch
    rows[3] /= 1.0 + kappa
    return float(np.linalg.det(rows))


def exact_frequencies(k: float, count: int) -> np.ndarray:
    """The ``count`` lowest roots ω (rad/s) of the frequency equation at spring stiffness k."""
    grid = np.geomspace(1e-2, 30.0, 6000) / LENGTH
    values = np.array([spring_determinant(b, k) for b in grid])
    roots = [brentq(spring_determinant, grid[j], grid[j + 1], args=(k,), xtol=1e-14)
             for j in np.flatnonzero(np.sign(values[:-1]) != np.sign(values[1:]))]
    return np.array(roots[:count]) ** 2 * np.sqrt(EI / RHO_A)


def test_frequency_equation_has_the_rigid_pinned_and_free_free_limits():
    pinned = (np.pi / LENGTH) ** 2 * np.sqrt(EI / RHO_A)
    free = (4.730041 / LENGTH) ** 2 * np.sqrt(EI / RHO_A)
    assert exact_frequencies(1e12, 1)[0] == pytest.approx(pinned, rel=1e-4)
    soft = 1.0
    low = exact_frequencies(soft, 3)
    assert low[0] == pytest.approx(np.sqrt(2 * soft / MASS), rel=1e-4)
    assert low[1] == pytest.approx(np.sqrt(6 * soft / MASS), rel=1e-4)
    assert low[2] == pytest.approx(free, rel=1e-4)


@pytest.fixture(scope="module")
def slender_map():
    return critical_map(System.from_dict(slender_shaft()), np.geomspace(1e2, 1e8, 7), count=3)


def test_critical_speeds_match_the_beam_on_end_springs_to_0p3_percent(slender_map):
    for k, row in zip(slender_map.stiffness.values, slender_map.critical_speed_rpm.values):
        exact_rpm = exact_frequencies(k, 3) * 60 / (2 * np.pi)
        np.testing.assert_allclose(row, exact_rpm, rtol=3e-3, err_msg=f"k = {k:g} N/m")


def test_a_speed_tabled_bearing_crosses_the_first_mode_where_the_frequency_equation_does():
    # kxx = kyy rising from 1e3 N/m at rest to 1e6 N/m at 3000 rev/min: the crossing N solves
    # N = ω1(k_b(N)) 60/2π on the exact frequency equation; the map reads its line linearly in log k between
    # five stiffnesses over half a decade around it
    table = {"speeds_rpm": [0.0, 3000.0], "kxx": [1e3, 1e6], "kyy": [1e3, 1e6]}
    ds = critical_map(System.from_dict(slender_shaft(table=table)), np.geomspace(4e5, 1.2e6, 5), count=1)
    crossings = map_crossings(ds)
    assert [(c["bearing"], c["direction"], c["mode"]) for c in crossings] == [(1, "kxx", 1), (2, "kxx", 1)]
    assert list(ds.crossing_speed_rpm.values) == [c["speed_rpm"] for c in crossings]

    def bearing_k(n):
        return np.interp(n, table["speeds_rpm"], table["kxx"])

    exact = brentq(lambda n: exact_frequencies(bearing_k(n), 1)[0] * 60 / (2 * np.pi) - n, 100.0, 3000.0)
    assert crossings[0]["speed_rpm"] == pytest.approx(exact, rel=3e-3)
    assert crossings[0]["stiffness"] == pytest.approx(bearing_k(crossings[0]["speed_rpm"]), rel=1e-9)


def test_critical_map_command_writes_the_figure_and_prints_the_numbers(tmp_path, capsys):
    path = tmp_path / "slender.toml"
    path.write_text(System.from_dict(slender_shaft()).to_toml(), encoding="utf-8")
    out = tmp_path / "map.png"
    assert main(["critical-map", str(path), "--k-min", "1e4", "--k-max", "1e6", "--points", "2", "--count", "1",
                 "--out", str(out), "--json"]) == 0
    numbers = json.loads(capsys.readouterr().out)
    assert out.stat().st_size > 0 and out.with_suffix(".nc").exists()
    assert numbers["stiffness_n_per_m"] == [1e4, 1e6]
    exact_rpm = [exact_frequencies(k, 1)[0] * 60 / (2 * np.pi) for k in (1e4, 1e6)]
    np.testing.assert_allclose(numbers["critical_speed_rpm"]["1"], exact_rpm, rtol=3e-3)
    # the bearings' constant 1e5 N/m lies between: one crossing of mode 1, bearing 1 (bearing 2 the same)
    assert [(c["bearing"], c["mode"]) for c in numbers["crossings"]] == [(1, 1), (2, 1)]
