"""The rigid disk: mass, diametral and polar inertia, gyroscopic terms and its unbalance."""

from __future__ import annotations

import numpy as np

from .parts import Disk
from .kinematics import CONST, TX, TY, TZ, RotatingBody, rigid_rotating_terms


def disk_body(disk: Disk) -> RotatingBody:
    """The disk as a spinning body on its node's 6 DOFs.

    The mass centre sits at ``eccentricity`` from the axis, at angle ``eccentricity_phase_deg``
    from blade 1; J_d and J_p are taken about the mass centre. The unbalance force of the paper
    (e m_d θ̇² cos θ, ...) and the Jp gyroscopic coupling follow from these energy terms.
    """
    e = disk.eccentricity
    M, N, g = rigid_rotating_terms(6, disk.mass, disk.mass * e, disk.mass * e**2, 0.0, 0.0)
    M[CONST, TX, TX] += disk.diametral_inertia
    M[CONST, TY, TY] += disk.diametral_inertia
    M[CONST, TZ, TZ] += disk.polar_inertia
    N[CONST, TX, TY] -= disk.polar_inertia
    g[CONST, TZ] += disk.polar_inertia
    zero = np.zeros((6, 6))
    return RotatingBody(angle=np.deg2rad(disk.eccentricity_phase_deg), mass=M, coupling=N, g=g,
                        spin_softening=zero, f=np.zeros(6), stiffness=zero, centrifugal_stiffening=zero)
