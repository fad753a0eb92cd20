"""Linear bearings: 2×2 lateral stiffness and damping (cross-coupling included), axial spring and damper."""

from __future__ import annotations

import numpy as np

from .parts import Bearing


def bearing_matrices(bearing: Bearing, speed_rpm: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Stiffness and damping (6×6) on the bearing node's DOFs (X, Y, Z, θX, θY, θZ) at a speed (rev/min)."""
    c = bearing.coefficients_at(speed_rpm)
    k = np.zeros((6, 6))
    d = np.zeros((6, 6))
    for m, prefix in ((k, "k"), (d, "c")):
        m[:2, :2] = [[c[prefix + "xx"], c[prefix + "xy"]], [c[prefix + "yx"], c[prefix + "yy"]]]
        m[2, 2] = c[prefix + "z"]
    return k, d
