"""The rub kernels on a compact state: the DOFs they read and write, and the geometry renumbered into them.

The harmonic balance evaluates the kernels of :mod:`.law` at thousands of samples of a state it knows on a few
rub coordinates only (studies.steady): on the compressor 16 of its 567 DOFs are read or written. Run on the
full vector, each sample moves the whole state through memory; on the compact one the same kernels, unchanged,
give the same numbers bit for bit.
"""

from __future__ import annotations

from dataclasses import fields, replace

import numpy as np

from .law import AXIAL_BENDING, RubGeometry, rub_samples


def kernel_dofs(geometry: RubGeometry, touched: np.ndarray) -> np.ndarray:
    """The DOFs that the rub kernels read or write, sorted: ``touched`` (the rub coordinates'), each blade's disk X,
    Y, θZ and casing X, Y on a stage with a casing, each rubbing blade's bending blocks whole (a u_j whose φ_j(L) is
    0 is none of C's), so that they stay contiguous in the compact vector."""
    casing = geometry.blade_dofs[:, 3] >= 0
    n_fields = np.where(geometry.blade_real[:, AXIAL_BENDING] != 0.0, 3, 2)   # u, V (and W)
    blocks = [geometry.blade_start[b] + np.arange(geometry.blade_modes[b] * n_fields[b])
              for b in np.flatnonzero(casing & (geometry.rubbing != 0))]
    disks = geometry.blade_dofs[casing].ravel()
    return np.unique(np.concatenate([touched, disks[disks >= 0], *blocks])).astype(np.int64)


def compact_geometry(geometry: RubGeometry, dofs: np.ndarray, n_dof: int, blades: np.ndarray) -> RubGeometry:
    """``geometry``'s rows of ``blades`` on the compact vector q[dofs] (:func:`kernel_dofs`), its DOF indices
    renumbered into it: the unchanged kernels give the full vector's force and Jacobian there, and these blades'
    diagnostics (in the order of ``blades``). A blade on a stage without a casing is skipped before a DOF is read:
    its DOFs all -1. One that cannot rub has its penetration taken, no force: its bending block is none of the
    rub coordinates', so C⁺z is zero there and φ(L)·u = 0, as with no bending coordinates (blade_modes 0) read."""
    index = np.full(n_dof, -1, dtype=np.int64)
    index[dofs] = np.arange(dofs.size)
    rows = {f.name: getattr(geometry, f.name)[blades] for f in fields(geometry) if f.name != "lining_depth"}
    casing = rows["blade_dofs"][:, 3] >= 0
    rubbing = casing & (rows["rubbing"] != 0)
    rows["blade_dofs"] = np.where(casing[:, None] & (rows["blade_dofs"] >= 0), index[rows["blade_dofs"]], -1)
    rows["blade_start"] = np.where(rubbing, index[rows["blade_start"]], 0)
    rows["blade_modes"] = np.where(rubbing, rows["blade_modes"], 0)
    return replace(geometry, **rows)


def compact_rub_samples(theta: np.ndarray, speed: float, q: np.ndarray, geometry: tuple,
                        position: np.ndarray | None):
    """:func:`~.law.rub_samples` on compact states q (N, n_kernel), ``geometry`` a :func:`compact_geometry`'s arrays:
    the force (N, n_kernel), the Jacobian on the DOFs that ``position`` maps to rows (None: none, (N, 0, 0)) and
    the diagnostics (N, 3, the geometry's blades)."""
    n_jac = 0 if position is None else int(position.max()) + 1
    if position is None:
        position = np.full(q.shape[1], -1, dtype=np.int64)
    force = np.empty(q.shape)
    jacobian = np.empty((theta.size, n_jac, n_jac))
    diagnostics = np.empty((theta.size, 3, geometry[1].size))
    rub_samples(theta, speed, q, geometry, position, force, jacobian, diagnostics)
    return force, jacobian, diagnostics
