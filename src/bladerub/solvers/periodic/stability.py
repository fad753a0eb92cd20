"""Stability of a periodic solution from its Floquet multipliers, the eigenvalues of the monodromy.

The monodromy matrix is the derivative of the one-period map x(0) ↦ x(T) of the state at the
periodic solution; it is taken here by forward differences of any one-period map the caller
supplies (a time integration of the full nonlinear equations over one period), so that the
linearisation is that of the integrated equations themselves. A solution is unstable when a
multiplier leaves the unit circle; how it leaves names the bifurcation: through +1 a fold (or
branch point), through −1 a period doubling, as a complex pair a Neimark-Sacker point.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

# a multiplier counts as outside the unit circle beyond this: the integrator's and the
# differences' errors stay far below it, and a marginal (undamped, rigid-body) motion sits at 1
UNIT_CIRCLE_TOLERANCE = 1e-4


def monodromy(period_map: Callable[[np.ndarray], np.ndarray], x0: np.ndarray, scale: np.ndarray,
              relative_step: float = 1e-6) -> np.ndarray:
    """∂x(T)/∂x(0) at x0 by forward differences, the perturbation of x_i being relative_step × scale_i."""
    base = period_map(x0)
    columns = []
    for i in range(x0.size):
        h = relative_step * scale[i]
        x = x0.copy()
        x[i] += h
        columns.append((period_map(x) - base) / h)
    return np.array(columns).T


def floquet_multipliers(matrix: np.ndarray) -> np.ndarray:
    """The eigenvalues, largest modulus first."""
    mu = np.linalg.eigvals(matrix)
    return mu[np.argsort(-np.abs(mu))]


def is_stable(multipliers: np.ndarray, tolerance: float = UNIT_CIRCLE_TOLERANCE) -> bool:
    return bool(np.abs(multipliers).max() <= 1 + tolerance)


def crossing_kind(multiplier: complex, tolerance: float = 1e-3) -> str:
    """How a multiplier leaving the unit circle leaves it: fold, period-doubling or neimark-sacker."""
    if abs(multiplier.imag) > tolerance * abs(multiplier):
        return "neimark-sacker"
    return "fold" if multiplier.real > 0 else "period-doubling"


def bifurcations(parameter: np.ndarray, multipliers: list[np.ndarray],
                 tolerance: float = UNIT_CIRCLE_TOLERANCE) -> list[dict]:
    """Where the count of multipliers outside the unit circle changes along a branch, and how.

    Each entry: the parameter midway between the two points, their indices, the kind, and the
    multiplier that crossed (the one nearest the circle on the unstable side).
    """
    out = []
    outside = [int(np.sum(np.abs(m) > 1 + tolerance)) for m in multipliers]
    for i in range(1, len(multipliers)):
        if outside[i] == outside[i - 1]:
            continue
        unstable = multipliers[i] if outside[i] > outside[i - 1] else multipliers[i - 1]
        beyond = unstable[np.abs(unstable) > 1 + tolerance]
        mu = beyond[np.argmin(np.abs(beyond))]
        out.append({"parameter": 0.5 * (parameter[i - 1] + parameter[i]), "between": (i - 1, i),
                    "kind": crossing_kind(complex(mu)), "multiplier": complex(mu),
                    "direction": "loses stability" if outside[i] > outside[i - 1] else "regains stability"})
    return out
