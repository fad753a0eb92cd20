"""Periodic steady states of a rubbing case by harmonic balance, and their stability.

The rubbing rotor's M, D, K and f are Fourier series in the disk angle θ (up to 2θ,
:class:`~bladerub.contact.rubbing_rotor.RubbingRotor`), so at constant speed its steady state
is periodic in θ and :mod:`bladerub.solvers.periodic.harmonic_balance` applies. The rub forces act on,
and depend on, only a few combinations of the DOFs (see :func:`rub_coordinates`), on which the
linear part is condensed (through the hubs' Schur complement, :mod:`bladerub.solvers.periodic.hub_balance`,
on the θ-harmonics assembled once by :class:`~bladerub.model.at_speed.RotorAtSpeed`). The forces and
their exact Jacobian come from the compiled law at the time samples (:func:`bladerub.contact.law.rub_samples`),
run on the compact vector of the DOFs it reads and writes (:mod:`bladerub.contact.compact_state`).

Stability: the Floquet multipliers of the one-period map of the same compiled Newmark
integrator that ``simulate`` runs, started on the harmonic-balance solution.
"""

from __future__ import annotations

import warnings
from dataclasses import replace
from functools import cached_property

import numpy as np
import xarray as xr

from ..contact.compact_state import compact_geometry, compact_rub_samples, kernel_dofs
from ..contact.law import AXIAL_BENDING, rubbing_blades
from ..errors import ConfigError
from ..contact.rubbing_rotor import RubbingRotor
from ..model.at_speed import RotorAtSpeed
from ..model.case import Case, RunOptions, casing_stage, recording_steps
from ..model.casing import casing_matrices
from ..model.kinematics import CONST
from ..model.lining import refuse_lining
from ..model.system import load_system
from ..solvers.periodic.forced_response import HubHill
from ..solvers.periodic.harmonic_balance import (HarmonicBalance, condense, derivative_matrix, forcing_vector,
                                        harmonic_amplitudes, linear_operator, periodic_hub, top_energy_fraction)
from ..solvers.periodic.hub_balance import condense_on_hubs
from ..units import RPM
from .result import ROOT_STRESSES, recorded_channels, result_dataset, result_modes
from .settling import resolved_run

DEFAULT_HARMONICS = 40
# the share of a signal's oscillating energy in its top three harmonics above which H is called too small
TOP_ENERGY_WARNING = 1e-3
# condensed problems kept by SteadyProblem.at: a branch point's own and the one of its ∂R/∂λ difference, so
# that the point's signals are taken without condensing it again
KEPT_PROBLEMS = 2


def rub_coordinates(rotor: RubbingRotor) -> np.ndarray:
    """C (n_z × n): the combinations of DOFs that the rub forces depend on, and act along.

    Each stage's disk X and Y relative to its casing's, the disk's twist, and for each rubbing blade its
    tip elongation φ(L)·q_u and its bending coordinates q_v (which the normal force softens; a pretwisted
    blade's q_W too). The
    forces are Cᵀ φ(θ, C q): the casing takes the disk's reaction, the tip force acts along φ(L).
    The rows are orthogonal, so C⁺ = Cᵀ (C Cᵀ)⁻¹ is cheap.
    """
    geo = rotor.geometry
    n = rotor.n_dof
    rows = []
    # each stage's disk against its own casing (the stages' rows touch different DOFs)
    for d in np.unique(geo.blade_dofs[geo.blade_dofs[:, 3] >= 0], axis=0):
        for disk, casing in ((d[0], d[3]), (d[1], d[4])):
            r = np.zeros(n)
            r[disk], r[casing] = 1.0, -1.0
            rows.append(r)
        if d[2] >= 0:
            r = np.zeros(n)
            r[d[2]] = 1.0
            rows.append(r)
    for b in np.flatnonzero(geo.rubbing):
        start, m = geo.blade_start[b], geo.blade_modes[b]
        r = np.zeros(n)
        r[start:start + m] = geo.tip[b, :m]
        rows.append(r)
        fields = 2 if geo.blade_real[b, AXIAL_BENDING] else 1     # V, and a pretwisted blade's W
        for j in range(fields * m):
            r = np.zeros(n)
            r[start + m + j] = 1.0
            rows.append(r)
    return np.array(rows)


class SteadyProblem:
    """One case's harmonic balance at a chosen speed and δ0, with H harmonics and N time samples.

    The linear part is condensed through the hubs' Schur complement (solvers.periodic.hub_balance) on the
    rotor's θ-harmonics assembled once (RotorAtSpeed, good to about ``top_speed_rpm``, the case's speed
    unless given), the hubs being the disks' nodes (the contact's other DOFs, on the blades and casings, ride
    along as extra loads of the block solves); ``dense``: main's
    earlier path instead, the dense harmonics rebuilt at each speed and A_OO factorised whole per harmonic
    (the reference the structured one is checked and timed against).
    """

    def __init__(self, case: Case, n_harmonics: int = DEFAULT_HARMONICS, n_samples: int | None = None,
                 top_speed_rpm: float | None = None, dense: bool = False):
        self.case = case
        self.system = load_system(case.system)
        if any(stage.casing is not None and stage.casing.ring is not None for stage in self.system.stages):
            raise ConfigError("casing.ring", "given", "a 2-DOF casing: harmonic balance does not take a ring casing "
                                                      "yet (simulate does)")
        refuse_lining(self.system, "harmonic balance")
        self.rotor = RubbingRotor(self.system, case)
        self.n_harmonics = n_harmonics
        # the contact lasts a few per cent of a revolution: oversample it well beyond 2H + 1
        self.n_samples = n_samples or int(2 ** np.ceil(np.log2(16 * (2 * n_harmonics + 1))))
        self.coupling = rub_coordinates(self.rotor)
        self.pseudo_inverse = self.coupling.T @ np.linalg.inv(self.coupling @ self.coupling.T)
        self.touched = np.flatnonzero(np.any(self.coupling != 0.0, axis=0))
        self.position = np.full(self.rotor.n_dof, -1, dtype=np.int64)
        self.position[self.touched] = np.arange(self.touched.size)
        # the rub kernels run on the DOFs they read and write only (16 of the compressor's 567): q = C⁺z there
        self.kernel_dofs = kernel_dofs(self.rotor.geometry, self.touched)
        self.kernel_inverse = self.pseudo_inverse[self.kernel_dofs]
        self.kernel_position = self.position[self.kernel_dofs]
        self.dense = dense
        if dense:
            self.hub = periodic_hub(self.rotor.mass_h, self.rotor.damping_h, self.rotor.stiffness_h)
        else:
            self.equations = RotorAtSpeed(self.rotor.model, case.speed_rpm if top_speed_rpm is None else top_speed_rpm)
            rows, cols = self.rotor.model.harmonic_pattern
            # each stage's casing: its own constant 2 × 2 block after the rotor's DOFs
            casings = [(casing, dofs) for casing, dofs in zip(self.rotor.stage_casings, self.rotor.stage_casing_dofs)
                       if casing is not None]
            self.casing_rows = np.concatenate([np.repeat(dofs, 2) for _, dofs in casings] or [np.zeros(0, int)])
            self.casing_cols = np.concatenate([np.tile(dofs, 2) for _, dofs in casings] or [np.zeros(0, int)])
            self.casings = [casing for casing, _ in casings]
            disks = np.concatenate([hubs for hubs in self.rotor.hub_structure()[0]] or [np.zeros(0, int)])
            self.hill = HubHill(np.r_[rows, self.casing_rows], np.r_[cols, self.casing_cols], self.rotor.n_dof,
                                disks)
        self._cache, self._condensed = {}, None

    def at(self, speed_rpm: float | None = None, delta0_um: float | None = None) -> HarmonicBalance:
        """The condensed problem at this speed and δ0 (the last KEPT_PROBLEMS are kept)."""
        speed_rpm = self.case.speed_rpm if speed_rpm is None else float(speed_rpm)
        delta0_um = self.case.delta0_um if delta0_um is None else delta0_um   # one number, or the case's table
        key = (speed_rpm, delta0_um)
        if key not in self._cache:
            if len(self._cache) >= KEPT_PROBLEMS:
                del self._cache[next(iter(self._cache))]
            self._cache[key] = self._build(speed_rpm, delta0_um)
        return self._cache[key]

    def harmonic_entries(self, speed_rpm: float):
        """M, D, K's harmonics on the hub solver's pattern ((5, entries) each: the rotor's, then the casings')
        and the force (5, n), at this speed."""
        mass, damping, stiffness, force = self.equations.harmonic_entries(speed_rpm)
        rayleigh = self.equations.model(speed_rpm).rayleigh
        extra = np.zeros((3, 5, self.casing_rows.size))
        for c, casing in enumerate(self.casings):
            extra[:, CONST, 4 * c:4 * c + 4] = np.array(casing_matrices(casing, rayleigh)).reshape(3, 4)
        casings = np.zeros((5, self.rotor.n_dof - force.shape[1]))
        casings[CONST] = self.rotor.casing_weights()
        force = np.concatenate([force, casings], axis=1)
        return (*(np.concatenate([x, e], axis=1) for x, e in zip((mass, damping, stiffness), extra)), force)

    def condensed(self, speed_rpm: float):
        """The linear part condensed on the contact coordinates at this speed (the last one is kept: a
        branch over δ0 stays at one speed)."""
        if self._condensed is None or self._condensed[0] != speed_rpm:
            speed, h = speed_rpm * RPM, self.n_harmonics
            if self.dense:
                m, d, k, f = self.rotor.equation_harmonics(speed, 0.0, self.rotor.model.with_bearings_at(speed_rpm))
                condensed = condense(linear_operator(m, d, k, speed, h), forcing_vector(f, h), self.coupling, self.hub)
            else:
                condensed = condense_on_hubs(self.hill, *self.harmonic_entries(speed_rpm), self.coupling, speed, h)
            self._condensed = (speed_rpm, condensed)
        return self._condensed[1]

    def _build(self, speed_rpm: float, delta0_um: float) -> HarmonicBalance:
        speed, rotor = speed_rpm * RPM, self.rotor
        geometry = replace(rotor.geometry, eccentricity=rotor.eccentricity_at(delta0_um))
        # Newton's force needs the rubbing blades only (the others' penetrations cost a sine and cosine each, twice);
        # contact_samples (the record, a branch point's peaks) every blade's diagnostics: hb.kernel_geometry
        compact = [compact_geometry(geometry, self.kernel_dofs, rotor.n_dof, blades).arrays()
                   for blades in (rubbing_blades(geometry.arrays()), np.arange(len(rotor.blade_slices)))]
        hb = HarmonicBalance(self.condensed(speed_rpm), self._force(compact[0], speed), self.n_harmonics,
                             self.n_samples)
        hb.speed, hb.geometry, hb.kernel_geometry = speed, geometry, compact[1]
        return hb

    def _force(self, geometry: tuple, speed: float):
        # the closure holds arrays, not self: the problem keeps its HarmonicBalance, whose force this is, and a cycle
        # through it would keep each condensation (50 MB at H = 40 on case 4) until the cyclic collector ran
        pinv_kernel, pinv_touched, position = self.kernel_inverse, self.pseudo_inverse[self.touched], self.kernel_position

        def force(theta, z, jacobian=True):
            g, jac, _ = compact_rub_samples(theta, speed, z @ pinv_kernel.T, geometry, position if jacobian else None)
            if not jacobian:
                return g @ pinv_kernel, None
            dphi = np.zeros((theta.size, z.shape[1], z.shape[1]))
            touching = np.flatnonzero(np.any(jac != 0.0, axis=(1, 2)))
            dphi[touching] = pinv_touched.T @ jac[touching] @ pinv_touched
            return g @ pinv_kernel, dphi
        return force

    def solve(self, speed_rpm=None, delta0_um=None, start=None, on_step=None):
        """(Z, Newton iterations, the condensed problem) at this speed and δ0 (``on_step``: HarmonicBalance.solve's)."""
        hb = self.at(speed_rpm, delta0_um)
        z, iterations = hb.solve(start) if on_step is None else hb.solve(start, on_step=on_step)
        return z, iterations, hb

    def contact_samples(self, hb: HarmonicBalance, z: np.ndarray, theta: np.ndarray | None = None) -> np.ndarray:
        """Each blade's penetration, F_n and F_t (rows of contact.law) at the angles θ (None: the harmonic
        balance's own samples, its kept basis), shape (N, 3, n_blades)."""
        z_t = hb.samples(z) if theta is None else basis_at(theta, self.n_harmonics) @ z.reshape(-1, hb.nz)
        theta = hb.theta if theta is None else theta
        return compact_rub_samples(theta, hb.speed, z_t @ self.kernel_inverse.T, hb.kernel_geometry, None)[2]

    def channel_coefficients(self, hb: HarmonicBalance, q_coef: np.ndarray):
        """(names, labels, coefficients (2H+1, channels)) of simulate's recorded channels, from the
        response's coefficients ``q_coef`` = ``hb.full_response(z)``.

        A label names one channel: ``rotor_x`` at the main output node, ``node4_x`` elsewhere,
        ``casing_x_acc`` for the casing of the first rubbing stage (stage 1's where none rubs), ``blade3_bending``, ``bearing2_reaction_y``, ...
        """
        channels, labels = self._channels
        d1 = derivative_matrix(self.n_harmonics)
        v_coef = hb.speed * (d1 @ q_coef)
        coef = q_coef @ channels.on_q.T + v_coef @ channels.on_v.T + hb.speed * (d1 @ v_coef) @ channels.on_acc.T
        return channels.names, labels, coef

    @cached_property
    def _channels(self):
        """simulate's recorded channels of this rotor and their labels (the same at every speed)."""
        channels = recorded_channels(self.rotor)
        return channels, channel_labels(channels.names, self.rotor)

    def signals_at(self, hb: HarmonicBalance, z: np.ndarray, q_coef: np.ndarray, times: np.ndarray):
        """The rows ``simulate`` records (its channels, then the rub diagnostics) at these times."""
        names, labels, coef = self.channel_coefficients(hb, q_coef)
        theta = hb.speed * times
        diagnostics = self.contact_samples(hb, z, theta)
        rows = np.hstack([basis_at(theta, self.n_harmonics) @ coef, diagnostics.reshape(times.size, -1)])
        return names, labels, rows, coef

    def state_at(self, hb: HarmonicBalance, z: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
        """q and q̇ of the periodic solution at time t."""
        q_coef = hb.full_response(z)
        e = basis_at(np.array([hb.speed * t]), self.n_harmonics)[0]
        return e @ q_coef, hb.speed * (e @ (derivative_matrix(self.n_harmonics) @ q_coef))


def channel_labels(names, rotor: RubbingRotor) -> list[str]:
    """One label per recorded channel (a name repeats once per node, stage, bearing or blade)."""
    shown = casing_stage(rotor.case, rotor.system) - 1   # the casing the result shows as casing_x …
    labels, seen = [], {}
    for name in names:
        i = seen[name] = seen.get(name, -1) + 1
        if name.startswith("node_"):
            node = rotor.output_nodes[i]
            labels.append(f"rotor_{name[5:]}" if node == rotor.main_node else f"node{node}_{name[5:]}")
        elif name.startswith("stage_casing_"):
            labels.append(name[6:] if i == shown else f"stage{i + 1}_{name[6:]}")
        elif name.startswith("disk_"):
            labels.append(f"stage{i + 1}_{name}")
        elif name.startswith("bearing_reaction_"):
            labels.append(f"bearing{i + 1}_reaction_{name[17:]}")
        elif name.startswith("blade_"):
            labels.append(f"blade{i + 1}_{name[6:]}")
        else:
            labels.append(name)
    return labels


def largest_coordinate(q_coef: np.ndarray, n_harmonics: int) -> tuple[float, int]:
    """(max over the period of the largest |q_i|, its DOF i) of the coefficients q_coef, sampled at 4H + 4 angles."""
    n = 4 * n_harmonics + 4
    peak = np.abs(basis_at(2 * np.pi * np.arange(n) / n, n_harmonics) @ q_coef).max(axis=0)
    return float(peak.max()), int(peak.argmax())


def basis_at(theta: np.ndarray, n_harmonics: int) -> np.ndarray:
    """The real harmonic basis (0, c1, s1, ...) at arbitrary angles."""
    k = np.arange(1, n_harmonics + 1)
    out = np.empty((theta.size, 2 * n_harmonics + 1))
    out[:, 0] = 1.0
    out[:, 1::2] = np.cos(np.outer(theta, k))
    out[:, 2::2] = np.sin(np.outer(theta, k))
    return out


def steady_state(case: Case, n_harmonics: int = DEFAULT_HARMONICS, n_samples: int | None = None,
                 run: RunOptions | None = None, on_step=None, progress: bool = False) -> xr.Dataset:
    """The periodic steady state as a Dataset in ``simulate``'s layout, synthesised at its record's times.
    ``on_step(iteration, |G|, goal)`` is called after each Newton step (HarmonicBalance.solve).

    Attributes add the solver's: ``harmonics``, ``time_samples``, ``newton_iterations``,
    ``top_energy_fraction`` (the largest share, over the recorded signals, of the energy in the
    top three harmonics; a warning is given when it exceeds TOP_ENERGY_WARNING),
    ``largest_coordinate`` (the largest |q_i| over the period; a warning is given when it exceeds
    ``run.divergence_limit``, at which ``simulate`` would stop the run as diverged).
    ``progress``: a bar over the three stages (the harmonic balance, the modes at the speed, the record).
    """
    if not progress:
        return _steady_state(case, n_harmonics, n_samples, run or case.run, None, on_step)
    from tqdm import tqdm
    with tqdm(total=3, unit="stage", desc=f"{case.name}: steady") as bar:
        bar.set_postfix_str(f"harmonic balance, H = {n_harmonics}")
        return _steady_state(case, n_harmonics, n_samples, run or case.run, bar, on_step)


def _steady_state(case: Case, n_harmonics: int, n_samples: int | None, run: RunOptions, bar,
                  on_step) -> xr.Dataset:
    problem = SteadyProblem(case, n_harmonics, n_samples)
    z, iterations, hb = problem.solve(on_step=on_step)
    f_r = case.speed_rpm / 60.0
    n_rev = max(1, int(round(run.duration * f_r)))
    if bar is not None:
        bar.set_postfix_str(f"{iterations} Newton steps; modes at {case.speed_rpm:g} rev/min")
        bar.update(1)
    modes = result_modes(problem.rotor.model, case.speed_rpm)
    if bar is not None:
        bar.set_postfix_str("the record")
        bar.update(1)
    # the record at the times simulate's would hold, after the transient simulate would take
    run, _ = resolved_run(run, problem.rotor.model, case.speed_rpm, problem.rotor.stage_casings, modes)
    dt, every, n_transient = recording_steps(run, case.speed_rpm)
    run = replace(run, dt=dt, output_every=every)    # simulate's steps and samples, as its result records them
    n_out = int(round(n_rev / f_r / run.dt / run.output_every))
    times = run.dt * (n_transient + run.output_every * np.arange(1, n_out + 1))
    q_coef = hb.full_response(z)
    names, labels, rows, coef = record_rows(problem, hb, z, q_coef, times, run.samples_per_revolution)
    top = check_harmonics(coef, n_harmonics, names)
    reach, dof = largest_coordinate(q_coef, n_harmonics)
    if reach > run.divergence_limit:
        warnings.warn(beyond_model_message(reach, problem.rotor.dof_name(dof), run.divergence_limit), stacklevel=2)
    channels = recorded_channels(problem.rotor)
    ds = result_dataset(case, run, problem.system, problem.rotor, channels, channels.point_rows(rows), times, n_rev,
                        modes, run.samples_per_revolution or None)
    ds.attrs.update(status="complete", method="harmonic balance", harmonics=n_harmonics,
                    time_samples=problem.n_samples, newton_iterations=iterations, top_energy_fraction=top,
                    largest_coordinate=reach)
    ds["order_amplitude"] = (("channel", "order"), harmonic_amplitudes(coef).T,
                             {"units": "SI of each channel", "long_name": "amplitude of each order of f_r (0: mean)"})
    ds = ds.assign_coords(channel=labels, order=np.arange(n_harmonics + 1))
    if bar is not None:
        bar.update(1)
    return ds


def record_rows(problem: SteadyProblem, hb: HarmonicBalance, z: np.ndarray, q_coef: np.ndarray, times: np.ndarray,
                per_revolution: int | None):
    """``problem.signals_at`` these times. A record of whole revolutions from θ = 0 (``per_revolution``
    samples each) repeats its first revolution's rows, so those are synthesised once and repeated: the record
    costs one revolution whatever its length (on the compressor's 1 s, 175 revolutions, 2.2 of 4.9 s before)."""
    if not per_revolution or times.size <= per_revolution or times.size % per_revolution:
        return problem.signals_at(hb, z, q_coef, times)
    names, labels, rows, coef = problem.signals_at(hb, z, q_coef, times[:per_revolution])
    return names, labels, np.tile(rows, (times.size // per_revolution, 1)), coef


def beyond_model_message(reach: float, name: str, limit: float) -> str:
    return (f"the steady state reaches |q| = {reach:.3g} (m or rad) on {name}, past the limit {limit:g} at which "
            f"simulate calls a run diverged: deformations this large are beyond the model's small-deformation "
            f"equations, so the solution is a property of the equations, not of the machine")


ROOT_STRESS_NAMES = tuple(name for name, _ in ROOT_STRESSES)


def check_harmonics(coef: np.ndarray, n_harmonics: int, names) -> float:
    """The largest share, over the channels (``names``, one per column), of the oscillating energy in the top three
    harmonics; warns if not small. The root stresses are left out: they are the blades' own coordinates, whose tip
    signals are counted, and the figure stays what it was before they were recorded."""
    counted = [i for i in range(coef.shape[1]) if np.any(coef[1:, i]) and names[i] not in ROOT_STRESS_NAMES]
    top = max((top_energy_fraction(coef[:, [i]]) for i in counted), default=0.0)
    if top > TOP_ENERGY_WARNING:
        warnings.warn(f"harmonic balance with H = {n_harmonics}: the top three harmonics hold {top:.2g} of a "
                      f"signal's energy; more harmonics (--harmonics) would change the result", stacklevel=3)
    return top
