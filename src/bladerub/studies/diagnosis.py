"""Why a run failed: the likeliest cause of a divergence, in words a user can act on."""

from __future__ import annotations

import numpy as np
import scipy.linalg
import xarray as xr

from ..contact.law import BENDING_STIFFNESS, LENGTH
from ..contact.rubbing_rotor import RubbingRotor
from ..model.case import RunOptions, delta0_text
from ..model.kinematics import CONST
from ..post.signals import largest
from ..solvers.modal.eigen import state_matrix
from ..solvers.timestep.newmark import ContactIterationError, Diverged, IntegrationError


BUCKLING_SHARE = 0.5   # a rub force above this share of a blade's Euler load is named as the cause


def divergence_cause(rotor: RubbingRotor, run: RunOptions, error: IntegrationError,
                     recorded: xr.Dataset | None = None) -> str:
    """The likeliest reason a run failed, in words, from the system, the run options and the rows recorded."""
    if recorded is not None and recorded.sizes["time"] > 0 and "normal_force" in recorded and recorded.sizes["blade"] > 0:
        real = rotor.geometry.blade_real
        # a cantilever's Euler load π² EI / (4 L²): the rub force compresses the blade along its length
        euler = np.pi**2 * real[:, BENDING_STIFFNESS] / (4 * real[:, LENGTH] ** 2)
        recent = largest(recorded, "normal_force").values[:, -20:].max(axis=1)
        reach = largest(recorded, "penetration").values[:, -20:].max(axis=1)
        for b in np.flatnonzero(rotor.geometry.rubbing):
            limit = rotor.law_limit(b, rotor.speed_at(error.t))
            if reach[b] > 0.5 * limit:
                return (f"blade {b + 1} penetrated the casing by {reach[b] * 1e6:.4g} µm, near δ* = {limit * 1e6:.4g} µm "
                        f"where the rub law (Eq. 20) ends and its force grows without bound; a smaller δ0 keeps "
                        f"the rub inside it")
        b = int(np.argmax(recent / euler))
        if recent[b] > BUCKLING_SHARE * euler[b]:
            return (f"the rub normal force on blade {b + 1} reached {recent[b]:.4g} N, near its Euler buckling load "
                    f"π²EI/(4L²) = {euler[b]:.4g} N: the compressed blade buckles (and leaves the model's small "
                    f"deflections); a smaller penetration δ0 or a lower speed keeps the rub below it")
    mass, damping, stiffness = (x[CONST] for x in (rotor.mass_h, rotor.damping_h, rotor.stiffness_h))
    if run.beta < 0.25 * (0.5 + run.gamma) ** 2:
        omega_max = float(np.sqrt(np.abs(scipy.linalg.eigvalsh(stiffness, mass)).max()))
        limit = 1.0 / np.sqrt(max(0.5 * run.gamma - run.beta, 1e-300)) / omega_max
        if run.dt > limit:
            return (f"Newmark γ = {run.gamma:g}, β = {run.beta:g} is only conditionally stable, and dt = {run.dt:g} s "
                    f"exceeds its limit {limit:.3g} s for the model's highest natural frequency "
                    f"{omega_max / 2 / np.pi:.4g} Hz; use β >= (γ + 1/2)²/4 (e.g. γ = 1/2, β = 1/4) or a smaller dt")
    # the θ-mean system; its growing roots, oscillating or not
    lam = scipy.linalg.eigvals(state_matrix(mass, damping, stiffness))
    if np.any(lam.real > 1e-9 * np.abs(lam).max()):
        worst = lam[np.argmax(lam.real)]
        return (f"the linearised system is unstable at {rotor.case.speed_rpm:g} rev/min: a mode at "
                f"{abs(worst.imag) / 2 / np.pi:.4g} Hz grows at {worst.real:.3g} 1/s")
    if isinstance(error, ContactIterationError):
        return (f"the rub contact is too stiff for dt = {run.dt:g} s (its iteration does not contract); "
                f"try a smaller dt, e.g. {run.dt / 4:g} s")
    if isinstance(error, Diverged) and error.finite:
        return (f"a time step too large for the rub contact (dt = {run.dt:g} s: try {run.dt / 4:g} s), or a response "
                f"beyond the model's small deformations (δ0 = {delta0_text(rotor.case.delta0_um)}), where no time step "
                f"helps: `bladerub steady` gives the periodic state's `largest_coordinate`, and a smaller δ0 or a "
                f"lower speed keeps the rub inside the model")
    return (f"a time step too large for the rub contact (dt = {run.dt:g} s), or a penetration far beyond the "
            f"blade's (δ0 = {delta0_text(rotor.case.delta0_um)}); try a smaller dt, e.g. {run.dt / 4:g} s")
