"""Newton's step on the blades' penetrations, for the contact iteration of a Newmark step.

A step's acceleration solves a = T(a) = x_base + A⁻¹ g(q_pred + c_q a), g the rub force. Iterating
a ← T(a) contracts while the contact is soft beside the step's effective stiffness: its rate is
about c_q k_c times the compliance A⁻¹ between the tip and the casing, so a stiff casing, a large
contact stiffness or a long time step make it diverge. The rub force is Σ_b F_n(δ_b) u_b with δ_b
linear in q along w_b (:func:`bladerub.contact.law.rub_directions`), so T'(a) ≈ c_q Z D Wᵀ with
Z = A⁻¹ U (one restricted solve per rubbing blade) and D = diag(F_n'(δ_b)), of rank the number of
rubbing blades. Newton's step (I − T'(a)) Δ = T(a) − a is then, by Woodbury's identity,

    a ← T(a) + Z (D s + o),   (I − C D) s = c_q Wᵀ (T(a) − a) + C o,   C = c_q Wᵀ Z,

s being the step of the penetrations: Newton's method on δ = δ_free + C F_n(δ), each blade's F_n
taken as its tangent F_n(δ) + D (δ' − δ) + o. A touching blade has the law's tangent (o = 0). The
law is flat (zero) out of contact and steep where contact starts (k_c), then softens as the blade
bends, so a tangent taken out of contact would not see the contact and one taken in it overshoots
out of it, and the two would alternate: a blade out of contact that the fixed point's step would
take in is given the law's start instead, F ≈ k_c δ' (D = k_c, o = k_c δ), which lands short of
the root, from where the tangents of a softening law climb to it without overshooting.

U, W and so Z and C are taken once, where the iteration switches (the directions turn only with
the disk's twist and the tip's motion, slowly); D is taken at every iterate. The fixed point is
left for Newton where a change of the force is more than CONTRACTION times the one before it: at
the rig's stiffness the fixed point contracts faster and Newton is never called; where it is, both iterations stop by the same test on the force, or where Newton's
iterates have stalled at the force's rounding (STALLED). The reference integrator
(:func:`bladerub.solvers.timestep.newmark.newmark_step`) takes the same steps in NumPy.
"""

from __future__ import annotations

import numpy as np

from ...contact.law import PENETRATION, rub_directions, rub_slopes, rubbing_blades
from ...jit import NO_REFCOUNT, njit
from .contact_solve import solve_on_contact
from ..dense_kernels import FAST, lu_factor_in_place, lu_solve_in_place
from .hub_solve import solve
from .newmark import CONTRACTION, STALLED  # noqa: F401  (the reference integrator's switch and stall)


def newton_workspace(geometry: tuple, n: int) -> tuple:
    """What :func:`newton_setup` and :func:`newton_update` work on: loads and reads of every blade (n_blades, n);
    Z and W on the DOFs followed (up to n), C, the elimination's matrix, slopes, offsets, e, s, pivots of the
    rubbing blades; a vector of n; the rubbing blades."""
    blades = rubbing_blades(geometry)
    n_b, m = geometry[0].shape[0], blades.size
    return (np.zeros((n_b, n)), np.zeros((n_b, n)), np.zeros((m, n)), np.zeros((m, n)), np.zeros((m, m)),
            np.zeros((m, m)), np.zeros(m), np.zeros(m), np.zeros(m), np.zeros(m), np.zeros(m, dtype=np.int64),
            np.zeros(n), blades)


@njit(cache=True, fastmath=FAST, **NO_REFCOUNT)
def newton_setup(theta, q, geometry, c_q, solver, work, contact, contact_work, newton, rows, restricted):
    """Z = A⁻¹ U and W on the DOFs ``rows`` that the iteration follows, and C = c_q Wᵀ Z, at this angle and
    iterate: one solve a rubbing blade, restricted to the contact DOFs where ``restricted`` (rows: those)."""
    loads, reads, z, w, compliance = newton[:5]
    x, blades = newton[11], newton[12]
    rub_directions(theta, q, geometry, loads, reads)
    m = blades.size
    for r in range(m):
        b = blades[r]
        if restricted:
            solve_on_contact(loads[b], x, solver, work, contact, contact_work)
        else:
            solve(loads[b], x, solver, work)
        for i in range(rows.size):
            z[r, i] = x[rows[i]]
            w[r, i] = reads[b, rows[i]]
    for r in range(m):
        for p in range(m):
            acc = 0.0
            for i in range(rows.size):
                acc += w[r, i] * z[p, i]
            compliance[r, p] = c_q * acc


@njit(cache=True, fastmath=FAST, **NO_REFCOUNT)
def newton_update(a, x_base, x_g, speed, geometry, diagnostics, c_q, rows, newton):
    """a ← T(a) + Z (D s + o) on the DOFs ``rows``, T(a) = x_base + x_g there (see the module's docstring)."""
    _, _, z, w, compliance, matrix, slopes, offsets, e, s, pivot, _, blades = newton
    m = blades.size
    for r in range(m):
        acc = 0.0
        for i in range(rows.size):
            c = rows[i]
            acc += w[r, i] * (x_base[c] + x_g[c] - a[c])
        e[r] = c_q * acc
    rub_slopes(speed, geometry, diagnostics, blades, slopes)
    for r in range(m):
        slopes[r], offsets[r] = contact_model(diagnostics[PENETRATION, blades[r]], e[r], slopes[r])
    penetration_step(compliance, slopes, offsets, e, s, matrix, pivot, m)
    for r in range(m):
        s[r] = slopes[r] * s[r] + offsets[r]
    for i in range(rows.size):
        c = rows[i]
        acc = x_base[c] + x_g[c]
        for r in range(m):
            acc += z[r, i] * s[r]
        a[c] = acc


@njit(cache=True)
def contact_model(delta, change, slope):
    """(D, o) of a blade's linear model F ≈ F(δ) + D (δ' − δ) + o: the law's tangent where it touches; where it
    does not but the fixed point's step would take it in (δ + change > 0), the law's start F ≈ k_c δ' (``slope``
    is then k_c); else none."""
    if delta > 0.0:
        return slope, 0.0
    if delta + change > 0.0:
        return slope, slope * delta
    return 0.0, 0.0


@njit(cache=True, fastmath=FAST)
def penetration_step(compliance, slopes, offsets, e, s, matrix, pivot, m):
    """s = (I − C D)⁻¹ (e + C o) on the first m blades, D = diag(slopes)."""
    for i in range(m):
        acc = e[i]
        for j in range(m):
            matrix[i, j] = (1.0 if i == j else 0.0) - compliance[i, j] * slopes[j]
            acc += compliance[i, j] * offsets[j]
        s[i] = acc
    lu_factor_in_place(matrix, pivot, m)
    lu_solve_in_place(matrix, pivot, s, m)
