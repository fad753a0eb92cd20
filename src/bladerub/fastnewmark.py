"""The compiled Newmark loop for angle-periodic systems with rub contact.

The same algorithm as :func:`bladerub.newmark.newmark_step` (predictor, acceleration solve at
t_{n+1}, contact force iterated at fixed matrices, same convergence test), with three changes
that make it fast and leave its results equal to round-off:

- the effective matrix M + γ dt D + β dt² K is solved by the hub-leaf condensation of
  :mod:`bladerub.hubsolve`, factorised once but for a 6 × 6 block per step;
- the right-hand side f − D v − K q is a sparse product over the harmonic terms;
- the whole loop, the rub forces (:func:`bladerub.rub.rub_forces`) and the recording of the
  outputs at the decimated rate run compiled, in chunks of steps between which the caller
  reports progress, checks and checkpoints.

:func:`linear_channels` describes outputs as rows applied to q and to the acceleration; the
rub diagnostics (penetration, F_n, F_t of every blade) follow them in each recorded row.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from .hubsolve import FAST, factor_at, harmonic_basis_into, hub_leaf_solver, solve, workspace
from .rub import rub_forces

OK, DIVERGED, CONTACT_NOT_CONVERGED = range(3)


@dataclass(frozen=True)
class SparseHarmonicResidual:
    """f(θ) − D(θ) v − K(θ) q with D, K, f harmonic in θ, stored as dense row segments.

    Each segment is a run of one row's columns (gaps of up to ``MAX_GAP`` zeros filled in), so
    that the products run over contiguous memory, which the compiler vectorises; D and K share
    the pattern.
    """

    harmonic: np.ndarray  # int64 (n_segments,)
    row: np.ndarray       # int64
    col: np.ndarray       # int64: first column
    length: np.ndarray    # int64
    offset: np.ndarray    # int64: where the segment's values start
    damping: np.ndarray   # float64 (Σ length,)
    stiffness: np.ndarray  # float64 (Σ length,)
    force: np.ndarray     # (5, n)

    MAX_GAP = 32

    @classmethod
    def from_harmonics(cls, damping_h: np.ndarray, stiffness_h: np.ndarray, force_h: np.ndarray):
        segments, damping, stiffness = [], [], []
        offset = 0
        for h in range(damping_h.shape[0]):
            for i in range(damping_h.shape[1]):
                cols = np.flatnonzero((damping_h[h, i] != 0.0) | (stiffness_h[h, i] != 0.0))
                if cols.size == 0:
                    continue
                breaks = np.flatnonzero(np.diff(cols) > cls.MAX_GAP + 1)
                for first, last in zip(np.r_[cols[0], cols[breaks + 1]], np.r_[cols[breaks], cols[-1]]):
                    length = last - first + 1
                    segments.append((h, i, first, length, offset))
                    damping.append(damping_h[h, i, first:last + 1])
                    stiffness.append(stiffness_h[h, i, first:last + 1])
                    offset += length
        seg = np.array(segments, dtype=np.int64).reshape(-1, 5)
        return cls(*(np.ascontiguousarray(seg[:, k]) for k in range(5)), np.concatenate(damping),
                   np.concatenate(stiffness), np.ascontiguousarray(force_h))

    def arrays(self) -> tuple:
        return (self.harmonic, self.row, self.col, self.length, self.offset, self.damping, self.stiffness,
                self.force)


@njit(cache=True, fastmath=FAST)
def residual_into(basis, q, v, arrays, out):
    harmonic, row, col, length, offset, damping, stiffness, force = arrays
    for i in range(out.size):
        acc = 0.0
        for h in range(5):
            acc += basis[h] * force[h, i]
        out[i] = acc
    for s in range(harmonic.size):
        # slices, so that the loop index starts at 0: no wrap-around checks, and it vectorises
        o, c, m = offset[s], col[s], length[s]
        d, k, vs, qs = damping[o:o + m], stiffness[o:o + m], v[c:c + m], q[c:c + m]
        acc = 0.0
        for j in range(m):
            acc += d[j] * vs[j] + k[j] * qs[j]
        out[row[s]] -= basis[harmonic[s]] * acc


@dataclass(frozen=True)
class Recording:
    """What to record: rows on q and on the acceleration, every ``every`` steps after ``first_step``."""

    first_step: int
    every: int
    on_q: np.ndarray   # (n_q, n)
    on_acc: np.ndarray  # (n_a, n)


@njit(cache=True, fastmath=FAST)
def _record(row, q, a, on_q, on_acc, diagnostics):
    k = 0
    for c in range(on_q.shape[0]):
        acc = 0.0
        for j in range(q.size):
            acc += on_q[c, j] * q[j]
        row[k] = acc
        k += 1
    for c in range(on_acc.shape[0]):
        acc = 0.0
        for j in range(a.size):
            acc += on_acc[c, j] * a[j]
        row[k] = acc
        k += 1
    for r in range(diagnostics.shape[0]):
        for b in range(diagnostics.shape[1]):
            row[k] = diagnostics[r, b]
            k += 1


@njit(cache=True, fastmath=FAST)
def advance(q, v, a, clock, step, n_steps, dt, gamma, beta, speed, tol, max_iter, limit, residual, solver, work,
            geometry, n_blades, first_step, every, on_q, on_acc, out):
    """Take up to n_steps Newmark steps in place on (q, v, a, clock[0] = t, step[0]); returns a status.

    DIVERGED as soon as q or v is not finite or some |q_i| exceeds ``limit``.
    """
    n = q.size
    basis = np.zeros(5)
    q_pred, v_pred = np.zeros(n), np.zeros(n)
    rhs, x_base, x_g = np.zeros(n), np.zeros(n), np.zeros(n)
    g, g_new = np.zeros(n), np.zeros(n)
    diagnostics = np.zeros((3, n_blades))
    c_q = beta * dt * dt
    c_v = gamma * dt
    for _ in range(n_steps):
        t = clock[0] + dt
        theta = speed * t
        for i in range(n):
            q_pred[i] = q[i] + dt * v[i] + dt * dt * (0.5 - beta) * a[i]
            v_pred[i] = v[i] + dt * (1.0 - gamma) * a[i]
        harmonic_basis_into(theta, basis)
        residual_into(basis, q_pred, v_pred, residual, rhs)
        factor_at(basis, solver, work)
        solve(rhs, x_base, solver, work)
        touching = rub_forces(theta, speed, q_pred, geometry, g, diagnostics) if n_blades > 0 else False
        converged = False
        for _it in range(max_iter):
            if touching:
                solve(g, x_g, solver, work)
                for i in range(n):
                    a[i] = x_base[i] + x_g[i]
            else:
                for i in range(n):
                    a[i] = x_base[i]
            for i in range(n):
                q[i] = q_pred[i] + c_q * a[i]
                v[i] = v_pred[i] + c_v * a[i]
            touching = rub_forces(theta, speed, q, geometry, g_new, diagnostics) if n_blades > 0 else False
            change, size = 0.0, 0.0
            for i in range(n):
                change = max(change, abs(g_new[i] - g[i]))
                size = max(size, abs(g_new[i]))
                g[i] = g_new[i]
            if change <= tol * max(1.0, size):
                converged = True
                break
        if not converged:
            return CONTACT_NOT_CONVERGED
        if touching:
            solve(g, x_g, solver, work)
            for i in range(n):
                a[i] = x_base[i] + x_g[i]
        else:
            for i in range(n):
                a[i] = x_base[i]
        total, size = 0.0, 0.0
        for i in range(n):
            q[i] = q_pred[i] + c_q * a[i]
            v[i] = v_pred[i] + c_v * a[i]
            total += q[i] + v[i]
            size = max(size, abs(q[i]))
        clock[0] = t
        step[0] += 1
        if not (np.isfinite(total) and size <= limit):
            return DIVERGED
        k = step[0] - first_step
        if k > 0 and k % every == 0 and k // every - 1 < out.shape[0]:
            if n_blades > 0:
                rub_forces(theta, speed, q, geometry, g_new, diagnostics)
            _record(out[k // every - 1], q, a, on_q, on_acc, diagnostics)
    return OK


class CompiledNewmark:
    """Newmark steps of M(θ) q̈ + D(θ) q̇ + K(θ) q = f(θ) + rub forces, θ = Ω t, compiled.

    Built from the harmonic arrays of a system (5, n, n) and its rub geometry; the solver raises
    :class:`bladerub.hubsolve.StructureError` if the matrices lack the hub-leaf structure.
    """

    def __init__(self, mass_h, damping_h, stiffness_h, force_h, hub, leaves, geometry: tuple, n_blades: int,
                 speed: float, dt: float, gamma: float = 0.5, beta: float = 0.25, tol: float = 1e-10,
                 max_iter: int = 50, limit: float = np.inf):
        effective = mass_h + gamma * dt * damping_h + beta * dt**2 * stiffness_h
        self.solver = hub_leaf_solver(effective, hub, leaves)
        self.residual = SparseHarmonicResidual.from_harmonics(damping_h, stiffness_h, force_h)
        self.work = workspace(self.solver)
        self.geometry, self.n_blades = geometry, n_blades
        self.speed, self.dt, self.gamma, self.beta, self.tol, self.max_iter = speed, dt, gamma, beta, tol, max_iter
        self.limit = limit

    def advance(self, q, v, a, clock, step, n_steps: int, recording: Recording, out: np.ndarray) -> int:
        return advance(q, v, a, clock, step, n_steps, self.dt, self.gamma, self.beta, self.speed, self.tol,
                       self.max_iter, self.limit, self.residual.arrays(), self.solver.arrays(), self.work, self.geometry,
                       self.n_blades, recording.first_step, recording.every, recording.on_q, recording.on_acc, out)
