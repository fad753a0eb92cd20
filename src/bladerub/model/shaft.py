"""Timoshenko shaft elements with 6 DOF per node and their assembly.

Node DOFs are (X, Y, Z, θX, θY, θZ), Z along the shaft. The rotations follow the kinematics of
Eq. (1) of the paper (R = R_Y(θY) R_X(θX) R_Z): θY = dX/dZ and θX = -dY/dZ for a slender shaft.

The element matrices are integrated from the energies with the interdependent interpolation
(Timoshenko) shape functions, cubic in deflection and quadratic in rotation with constant shear
strain; they reproduce the closed-form Timoshenko element of the paper's Appendix 4, which the
tests check. Axial and torsional fields are linear.
"""

from __future__ import annotations

import numpy as np

from .parts import Shaft

DOF_PER_NODE = 6
X, Y, Z, TX, TY, TZ = range(6)

_GAUSS_X, _GAUSS_W = np.polynomial.legendre.leggauss(4)
_GAUSS_XI = 0.5 * (_GAUSS_X + 1.0)
_GAUSS_W = 0.5 * _GAUSS_W


def cowper_shear_coefficient(inner_diameter: float, outer_diameter: float, poisson_ratio: float) -> float:
    """Cowper's shear coefficient of a hollow circular section (solid: 6(1+ν)/(7+6ν))."""
    m2 = (inner_diameter / outer_diameter) ** 2
    nu = poisson_ratio
    return 6.0 * (1.0 + nu) * (1.0 + m2) ** 2 / ((7.0 + 6.0 * nu) * (1.0 + m2) ** 2 + (20.0 + 12.0 * nu) * m2)


def _bending_shapes(xi: float, length: float, phi: float):
    """Deflection w and rotation ψ = dw/dz (EB limit) in terms of (w_a, ψ_a, w_b, ψ_b), with derivatives."""
    c = 1.0 / (1.0 + phi)
    l = length
    w = c * np.array([2 * xi**3 - 3 * xi**2 - phi * xi + 1 + phi,
                      l * (xi**3 - (2 + phi / 2) * xi**2 + (1 + phi / 2) * xi),
                      -2 * xi**3 + 3 * xi**2 + phi * xi,
                      l * (xi**3 - (1 - phi / 2) * xi**2 - (phi / 2) * xi)])
    dw = c / l * np.array([6 * xi**2 - 6 * xi - phi,
                           l * (3 * xi**2 - (4 + phi) * xi + 1 + phi / 2),
                           -6 * xi**2 + 6 * xi + phi,
                           l * (3 * xi**2 - (2 - phi) * xi - phi / 2)])
    psi = c * np.array([6 / l * (xi**2 - xi),
                        3 * xi**2 - (4 + phi) * xi + 1 + phi,
                        6 / l * (xi - xi**2),
                        3 * xi**2 - (2 - phi) * xi])
    dpsi = c / l * np.array([6 / l * (2 * xi - 1),
                             6 * xi - (4 + phi),
                             6 / l * (1 - 2 * xi),
                             6 * xi - (2 - phi)])
    return w, dw, psi, dpsi


def _element_rows(xi: float, length: float, phi: float) -> dict[str, np.ndarray]:
    """Rows (12,) giving each field and its z-derivative at ξ from the 12 element DOFs."""
    w, dw, psi, dpsi = _bending_shapes(xi, length, phi)
    rows = {k: np.zeros(12) for k in ("X", "dX", "Y", "dY", "TX", "dTX", "TY", "dTY", "Z", "dZ", "TZ", "dTZ")}
    xz = [X, TY, 6 + X, 6 + TY]          # (w, ψ) = (X, θY)
    yz = [Y, TX, 6 + Y, 6 + TX]          # (w, ψ) = (Y, -θX)
    sign = np.array([1.0, -1.0, 1.0, -1.0])
    rows["X"][xz], rows["dX"][xz] = w, dw
    rows["TY"][xz], rows["dTY"][xz] = psi, dpsi
    rows["Y"][yz], rows["dY"][yz] = w * sign, dw * sign
    rows["TX"][yz], rows["dTX"][yz] = -psi * sign, -dpsi * sign
    lin, dlin = np.array([1 - xi, xi]), np.array([-1.0, 1.0]) / length
    rows["Z"][[Z, 6 + Z]], rows["dZ"][[Z, 6 + Z]] = lin, dlin
    rows["TZ"][[TZ, 6 + TZ]], rows["dTZ"][[TZ, 6 + TZ]] = lin, dlin
    return rows


def element_matrices(length: float, outer_diameter: float, inner_diameter: float,
                     density: float, youngs_modulus: float, shear_modulus: float, poisson_ratio: float):
    """Mass, stiffness and gyroscopic-per-unit-speed matrices (12×12) of one element.

    The gyroscopic matrix G1 is skew-symmetric; the element's equations carry Ω·G1 q̇.
    """
    area = np.pi * (outer_diameter**2 - inner_diameter**2) / 4.0
    inertia = np.pi * (outer_diameter**4 - inner_diameter**4) / 64.0
    polar = 2.0 * inertia
    kappa = cowper_shear_coefficient(inner_diameter, outer_diameter, poisson_ratio)
    phi = 12.0 * youngs_modulus * inertia / (kappa * shear_modulus * area * length**2)
    m = np.zeros((12, 12))
    k = np.zeros((12, 12))
    n_gyro = np.zeros((12, 12))
    for xi, wq in zip(_GAUSS_XI, _GAUSS_W):
        r = _element_rows(xi, length, phi)
        dz = wq * length
        m += dz * density * (area * (np.outer(r["X"], r["X"]) + np.outer(r["Y"], r["Y"]) + np.outer(r["Z"], r["Z"]))
                             + inertia * (np.outer(r["TX"], r["TX"]) + np.outer(r["TY"], r["TY"]))
                             + polar * np.outer(r["TZ"], r["TZ"]))
        gx = r["dX"] - r["TY"]
        gy = r["dY"] + r["TX"]
        k += dz * (youngs_modulus * inertia * (np.outer(r["dTX"], r["dTX"]) + np.outer(r["dTY"], r["dTY"]))
                   + kappa * shear_modulus * area * (np.outer(gx, gx) + np.outer(gy, gy))
                   + youngs_modulus * area * np.outer(r["dZ"], r["dZ"])
                   + shear_modulus * polar * np.outer(r["dTZ"], r["dTZ"]))
        # kinetic energy of the spinning section: -Ω ρ I_p θX θ̇Y (same rotation sequence as the disk)
        n_gyro += dz * (-density * polar) * np.outer(r["TX"], r["TY"])
    return m, k, n_gyro.T - n_gyro


def shaft_matrices(shaft: Shaft) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Assembled M, K and G1 (gyroscopic per unit spin speed) of the shaft, 6 DOF per node."""
    n = DOF_PER_NODE * shaft.n_nodes
    mass, stiff, gyro = np.zeros((n, n)), np.zeros((n, n)), np.zeros((n, n))
    mat = shaft.material
    for e, (length, do, di) in enumerate(zip(shaft.element_lengths, shaft.outer_diameters, shaft.inner_diameters)):
        me, ke, ge = element_matrices(length, do, di, mat.density, mat.youngs_modulus, mat.shear_modulus,
                                      mat.poisson_ratio)
        sl = slice(DOF_PER_NODE * e, DOF_PER_NODE * e + 12)
        mass[sl, sl] += me
        stiff[sl, sl] += ke
        gyro[sl, sl] += ge
    return mass, stiff, gyro


def shaft_mass(shaft: Shaft) -> float:
    rho = shaft.material.density
    return float(sum(rho * np.pi * (do**2 - di**2) / 4.0 * length
                     for length, do, di in zip(shaft.element_lengths, shaft.outer_diameters, shaft.inner_diameters)))
