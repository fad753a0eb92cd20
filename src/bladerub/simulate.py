"""Time response of the rotor-blade-casing system with blade-tip rubbing.

Builds the time-varying equations from the assembled model (constant parts, rotating bodies
with their parametric terms, casing) and the rub forces, integrates them with Newmark past a
transient, and records the signals at a decimated rate into an xarray Dataset.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np
import scipy.linalg
import xarray as xr

from . import __version__
from .assembly import RotorModel, build_model, node_dofs
from .casing import casing_matrices
from .config import System, field_name, finite_number, load_system, parse_toml, positive_number
from .errors import ConfigError
from .kinematics import CONST, TZ, X, Y, harmonic_basis, shift_harmonics
from .fastnewmark import CONTACT_NOT_CONVERGED, DIVERGED, CompiledNewmark, Recording
from .modal import state_matrix
from .modes import RPM, natural_modes
from .newmark import ContactIterationError, Diverged, IntegrationError, NewmarkState, initial_state, integrate
from .presets import read_text
from .rub import (BENDING_STIFFNESS, CASING_STIFFNESS, FRICTION, GAP, LENGTH, MASS_PER_LENGTH, NORMAL, PENETRATION,
                  ROOT_RADIUS, TANGENTIAL, RubGeometry, RubLaw, law_limit, rub_forces)
from .runstore import RunStore, inputs_hash


@dataclass(frozen=True)
class RunOptions:
    duration: float = 1.0     # recorded time (s), rounded to whole revolutions
    transient: float = 0.4    # integrated and discarded first (s)
    dt: float = 4.0e-5
    output_every: int = 5     # record every n-th step (5 kHz at the default dt)
    gamma: float = 0.5
    beta: float = 0.25
    integrator: str = "compiled"  # or "reference": dense matrices and a dense solve every step
    checkpoint_every: int = 250_000  # steps between checkpoints of a run that has a folder
    divergence_limit: float = 1.0    # a run whose |q_i| exceeds this (m, rad) has diverged


@dataclass(frozen=True)
class Case:
    """One simulation: a system, a speed, an initial penetration and which blades may rub."""

    name: str
    system: str                          # preset name or TOML path
    speed_rpm: float
    delta0_um: float
    rubbing_blades: tuple[int, ...]      # 1-based; () for no rubbing
    output_node: int = 9
    friction_coefficient: float | None = None   # overrides the system's casing.friction_coefficient
    run: RunOptions = field(default_factory=RunOptions)

    @property
    def delta0(self) -> float:
        return self.delta0_um * 1e-6


# Table 6 of the paper, read as in NOTES.md
BUILTIN_CASES = {
    "case1": Case("case1", "test-rig", 986.4, 0.0, ()),
    "case2": Case("case2", "test-rig", 986.4, 50.0, (1,)),
    "case3": Case("case3", "test-rig", 1478.4, 50.0, (1,)),
    "case4": Case("case4", "test-rig", 986.4, 50.0, (1, 2, 3, 4)),
    "case5": Case("case5", "test-rig", 1478.4, 50.0, (1, 2, 3, 4)),
}


def checked_delta0_um(field_name: str, value) -> float:
    """An initial penetration in µm, refusing values that look like metres (5e-5) or are out of range."""
    value = finite_number(field_name, value)
    if abs(value) > 2000 or 0 < abs(value) < 1e-3:
        raise ConfigError(field_name, value, "a penetration in micrometres, 0.001 to 2000 µm in size "
                                             "(was it given in metres or millimetres?)")
    return value


CASE_KEYS = {"name", "system", "speed_rpm", "delta0_um", "rubbing_blades", "output_node", "friction_coefficient"}


def load_case(source: str) -> Case:
    """A built-in case (case1 … case5) or a TOML file with system, speed_rpm, delta0_um, rubbing_blades."""
    if source in BUILTIN_CASES:
        return BUILTIN_CASES[source]
    try:
        text = Path(source).read_text(encoding="utf-8") if Path(source).is_file() else None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError("case", source, f"a readable UTF-8 case TOML file ({exc})") from None
    if text is None:
        raise ConfigError("case", source, f"one of {', '.join(BUILTIN_CASES)} or the path of a case TOML file")
    d = parse_toml(text, source)
    for key in d:
        if key not in CASE_KEYS:
            raise ConfigError(field_name("", key), None,
                              f"no such key; known keys here: {', '.join(sorted(CASE_KEYS))}")
    speed = positive_number("speed_rpm", d.get("speed_rpm"), "rev/min")
    delta = checked_delta0_um("delta0_um", d.get("delta0_um", 0.0))
    system = d.get("system", "test-rig")
    if not isinstance(system, str):
        raise ConfigError("system", system, "a preset name or the path of a system TOML file")
    blades = d.get("rubbing_blades", [])
    if blades == "all":
        blades = list(range(1, 1 + (load_system(system).blades.count)))
    if not isinstance(blades, list) or not all(isinstance(b, int) and not isinstance(b, bool) and 1 <= b <= 10**6
                                               for b in blades):
        raise ConfigError("rubbing_blades", blades if isinstance(blades, (list, str)) else None,
                          'a list of blade numbers (from 1), or "all"')
    node = d.get("output_node", 9)
    if isinstance(node, bool) or not isinstance(node, int) or not 1 <= node <= 10**6:
        raise ConfigError("output_node", None if isinstance(node, int) and not isinstance(node, bool) else node,
                          "a shaft node number (from 1)")
    mu = d.get("friction_coefficient")
    if mu is not None:
        mu = finite_number("friction_coefficient", mu)
        if not 0 <= mu <= 2:
            raise ConfigError("friction_coefficient", mu, "a friction coefficient between 0 and 2")
    return Case(name=str(d.get("name", Path(source).stem)), system=system, speed_rpm=speed, delta0_um=delta,
                rubbing_blades=tuple(blades), output_node=node, friction_coefficient=mu)


class RubbingRotor:
    """The equations of motion of one case, as a Newmark TimeVaryingSystem.

    Unknowns: the rotor's free DOFs, then the casing's (X_c, Y_c).
    """

    def __init__(self, system: System, case: Case, model: RotorModel | None = None):
        if system.casing is None:
            raise ConfigError("casing", None, "a [casing] table to simulate rubbing")
        if system.blades is None and case.rubbing_blades:
            raise ConfigError("rubbing_blades", list(case.rubbing_blades), "no blades: a system without blades cannot rub")
        n_blades = system.blades.count if system.blades else 0
        for b in case.rubbing_blades:
            if b > n_blades:
                raise ConfigError("rubbing_blades", b, f"blade numbers from 1 to {n_blades}")
        if not 1 <= case.output_node <= system.shaft.n_nodes:
            raise ConfigError("output_node", case.output_node, f"a node number from 1 to {system.shaft.n_nodes}")
        self.system, self.case = system, case
        self.model = model or build_model(system)
        self.speed = case.speed_rpm * RPM
        m = self.model
        nr = m.n_dof
        self.n_rotor = nr
        self.n_dof = nr + 2
        self.casing_dofs = np.array([nr, nr + 1])
        position = np.full(len(m.dofs_full), -1)
        position[m.free] = np.arange(nr)
        self._position = position

        self.mass_h, self.damping_h, self.stiffness_h, self.force_h = self.equation_harmonics(self.speed, 0.0)
        self._lhs_key, self._lhs_h = None, None

        disk = system.bladed_disk
        self.disk_dofs = position[node_dofs(disk.node)] if disk is not None else None
        self.blade_slices = []
        offset = 6 * system.shaft.n_nodes
        for bm in m.blade_models:
            self.blade_slices.append((int(position[offset]), bm))
            offset += bm.n_dof
        self.geometry = self._rub_geometry(case)
        self.last_contact = np.zeros((3, len(self.blade_slices)))  # penetration, F_n, F_t
        for b in case.rubbing_blades:
            limit = self.law_limit(b - 1, self.speed)
            if case.delta0 >= 0.5 * limit:
                raise ConfigError("delta0_um", case.delta0_um,
                                  f"a penetration well below δ* = {limit * 1e6:.4g} µm, where the rub law (Eq. 20) "
                                  f"of blade {b} against this casing ends")

    def rub_law(self, blade: int) -> RubLaw:
        """Eq. (20)'s parameters for a blade (from 0)."""
        r = self.geometry.blade_real[blade]
        return RubLaw(r[LENGTH], r[ROOT_RADIUS], r[BENDING_STIFFNESS], r[MASS_PER_LENGTH], r[CASING_STIFFNESS],
                      r[FRICTION])

    def law_limit(self, blade: int, speed: float) -> float:
        return law_limit(self.rub_law(blade), speed)

    def equation_harmonics(self, speed: float, acceleration: float):
        """M, D, K (n × n) and f as Fourier series in the disk angle θ, X(θ) = Σ_h b_h(θ) X_h, at Ω and Ω̇."""
        m, nr, n = self.model, self.n_rotor, self.n_dof
        zeta, eta = m.rayleigh
        mc, dc, kc = casing_matrices(self.system.casing, m.rayleigh)
        mass_h, damping_h, stiffness_h, force_h = np.zeros((5, n, n)), np.zeros((5, n, n)), np.zeros((5, n, n)), np.zeros((5, n))
        red = np.ix_(m.free, m.free)
        mass_h[CONST, :nr, :nr] = m.mass_const[red]
        stiffness_h[CONST, :nr, :nr] = m.stiffness_const[red]
        damping_h[CONST, :nr, :nr] = m.damping_const[red] + speed * m.gyroscopic_per_speed[red] + eta * m.stiffness(0.0)
        cs = np.ix_(self.casing_dofs, self.casing_dofs)
        mass_h[CONST][cs], damping_h[CONST][cs], stiffness_h[CONST][cs] = mc, dc, kc
        for body, idx in m.bodies:
            pos = self._position[idx]
            keep = np.flatnonzero(pos >= 0)
            grid = np.ix_(pos[keep], pos[keep])
            mh, dh, kh, fh = (shift_harmonics(x, body.angle) for x in body.equation_harmonics(speed, acceleration))
            sub = np.ix_(keep, keep)
            for h in range(5):
                mass_h[h][grid] += mh[h][sub]
                damping_h[h][grid] += dh[h][sub]
                stiffness_h[h][grid] += kh[h][sub]
                force_h[h][pos[keep]] += fh[h][keep]
        # Rayleigh's mass-proportional part follows the blade angle with the mass
        damping_h[:, :nr, :nr] += zeta * mass_h[:, :nr, :nr]
        return mass_h, damping_h, stiffness_h, force_h

    def _rub_geometry(self, case: Case) -> RubGeometry:
        system, casing = self.system, self.system.casing
        blades = system.blades.blades if system.blades else ()
        n_b = len(blades)
        n_max = max((bm.n_modes for _, bm in self.blade_slices), default=1)
        real = np.zeros((n_b, 9))
        tip = np.zeros((n_b, n_max))
        k_axial_force = np.zeros((n_b, n_max, n_max))
        disk_radius = system.bladed_disk.radius if n_b else 0.0
        for b, ((start, bm), blade) in enumerate(zip(self.blade_slices, blades)):
            mat = blade.material
            real[b] = (casing.radius - (disk_radius + blade.length), np.deg2rad(blade.angle_deg), np.cos(bm.stagger),
                       blade.length, disk_radius, mat.youngs_modulus * blade.width * blade.thickness**3 / 12.0,
                       mat.density * blade.width * blade.thickness, casing.kx,
                       casing.friction_coefficient if case.friction_coefficient is None else case.friction_coefficient)
            tip[b, :bm.n_modes] = bm.tip
            k_axial_force[b, :bm.n_modes, :bm.n_modes] = bm.k_axial_force
        g0 = real[:, GAP].min() if n_b else 0.0
        dd = self.disk_dofs if n_b else np.full(6, -1)
        rubbing = np.zeros(n_b, dtype=np.int64)
        rubbing[[b - 1 for b in case.rubbing_blades]] = 1
        return RubGeometry(
            dofs=np.array([dd[X], dd[Y], dd[TZ], *self.casing_dofs], dtype=np.int64),
            blade_start=np.array([s for s, _ in self.blade_slices], dtype=np.int64),
            blade_modes=np.array([bm.n_modes for _, bm in self.blade_slices], dtype=np.int64),
            rubbing=rubbing, blade_real=real, tip=tip, k_axial_force=k_axial_force,
            eccentricity=np.array([g0 + case.delta0, 0.0]), disk_radius=float(disk_radius))

    constant_speed = True   # a varying speed makes the compiled integrator refactorise as it goes

    def theta(self, t: float) -> float:
        return self.speed * t

    def speed_at(self, t: float) -> float:
        return self.speed

    def angular_acceleration(self, t: float) -> float:
        return 0.0

    def speed_terms(self) -> tuple[list, tuple]:
        """The equations as terms of (1, Ω, Ω², Ω̇) and the speed profile, for the compiled integrator."""
        return [(0, self.damping_h, self.stiffness_h, self.force_h)], (self.speed, 0.0, 0.0, 0.0)

    def matrices(self, t: float):
        basis = harmonic_basis(self.theta(t))
        return (np.tensordot(basis, self.mass_h, 1), np.tensordot(basis, self.damping_h, 1),
                np.tensordot(basis, self.stiffness_h, 1))

    def force(self, t: float) -> np.ndarray:
        return harmonic_basis(self.theta(t)) @ self.force_h

    def step_operator(self, t, q, v, c_d, c_k):
        basis = harmonic_basis(self.theta(t))
        if self._lhs_key != (c_d, c_k):
            self._lhs_h = (self.mass_h + c_d * self.damping_h + c_k * self.stiffness_h).reshape(5, -1)
            self._lhs_key = (c_d, c_k)
        lhs = (basis @ self._lhs_h).reshape(self.n_dof, self.n_dof)
        rhs = basis @ (self.force_h - self.damping_h @ v - self.stiffness_h @ q)
        return lhs, rhs

    def penetration(self, t: float, q: np.ndarray) -> np.ndarray:
        """δ_i of every blade (whether or not it may rub)."""
        self.contact_force(t, q, q)
        return self.last_contact[PENETRATION].copy()

    def contact_force(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        f = np.zeros(self.n_dof)
        if self.blade_slices:
            rub_forces(self.theta(t), self.speed_at(t), q, self.geometry.arrays(), f, self.last_contact)
        return f

    def static_state(self) -> tuple[np.ndarray, np.ndarray]:
        """Start from the centrifugal static deflection: the θ-mean stiffness against the mean force."""
        return np.linalg.solve(self.stiffness_h[CONST], self.force_h[CONST]), np.zeros(self.n_dof)


INTEGRATORS = ("compiled", "reference")
# with a varying speed the compiled solver is factorised anew at each chunk's middle speed
REFREEZE_STEPS = 500


def recorded_channels(rotor: RubbingRotor, node: int) -> tuple[list[str], np.ndarray, np.ndarray]:
    """Names and rows of the outputs that are linear in q (then in the acceleration)."""
    n = rotor.n_dof
    dofs = rotor._position[node_dofs(node)]
    names, rows = [], []

    def add(name, row):
        names.append(name)
        rows.append(row)

    for name, d in (("rotor_x", dofs[X]), ("rotor_y", dofs[Y]), ("rotor_theta_z", dofs[TZ]),
                    ("casing_x", rotor.casing_dofs[0]), ("casing_y", rotor.casing_dofs[1])):
        row = np.zeros(n)
        if d >= 0:
            row[d] = 1.0
        add(name, row)
    for kind, part in (("blade_elongation", 0), ("blade_bending", 1)):
        for start, bm in rotor.blade_slices:
            row = np.zeros(n)
            first = start + part * bm.n_modes
            row[first:first + bm.n_modes] = bm.tip
            add(kind, row)
    on_acc = np.zeros((1, n))
    on_acc[0, rotor.casing_dofs[0]] = 1.0
    return names + ["casing_x_acc"], np.array(rows), on_acc


def run_inputs(case: Case, run: RunOptions) -> dict:
    """Everything that determines a run's numbers (not how often it checkpoints)."""
    options = asdict(run)
    options.pop("checkpoint_every")
    case_fields = {k: v for k, v in asdict(case).items() if k != "run"}
    return {"case": case_fields, "run": options, "system_toml": read_text(case.system)[0],
            "bladerub_version": __version__}


def simulate(case: Case, run: RunOptions | None = None, progress: bool = False, folder: str | Path | None = None,
             resume: bool = False) -> xr.Dataset:
    """Integrate one case past its transient and return the recorded signals.

    With a ``folder``, the rows are written there as they are recorded, the state is checkpointed
    every ``run.checkpoint_every`` steps and the result lands in ``folder/result.nc``; ``resume``
    continues from the folder's checkpoint. A run that fails (diverges, or its contact does not
    converge) raises :class:`IntegrationError` with ``.dataset``, the rows recorded until then,
    and ``.cause``, the likely reason; with a folder that partial result is saved too.
    """
    run = run or case.run
    if run.integrator not in INTEGRATORS:
        raise ConfigError("integrator", run.integrator, f"one of {', '.join(INTEGRATORS)}")
    system = load_system(case.system)
    rotor = RubbingRotor(system, case)
    f_r = case.speed_rpm / 60.0
    n_rev = max(1, int(round(run.duration * f_r)))
    n_transient = int(round(run.transient / run.dt))
    n_out = int(round(n_rev / f_r / run.dt / run.output_every))
    n_steps = n_transient + n_out * run.output_every
    names, on_q, on_acc = recorded_channels(rotor, case.output_node)
    n_b = len(rotor.blade_slices)
    rows = np.zeros((n_out, on_q.shape[0] + on_acc.shape[0] + 3 * n_b))
    times = run.dt * (n_transient + run.output_every * np.arange(1, n_out + 1))
    recording = Recording(n_transient, run.output_every, on_q, on_acc)
    inputs = run_inputs(case, run)
    digest = inputs_hash(inputs)

    def rows_done(step: int) -> int:
        return int(np.clip((step - n_transient) // run.output_every, 0, n_out))

    store = RunStore(folder, digest, rows.shape[1]) if folder is not None else None
    if resume:
        if store is None:
            raise ConfigError("resume", True, "a run folder to resume from")
        state = store.resume(rows)
    else:
        if store is not None:
            store.start()
        state = initial_state(rotor, 0.0, *rotor.static_state())
    last = {"state": state, "checkpoint_step": state.step}
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=n_steps, initial=state.step, unit="step", unit_scale=True, desc=case.name, mininterval=0.5)

    def on_chunk(s: NewmarkState, done: int) -> None:
        last["state"] = s
        if bar is not None:
            bar.update(done)
        if store is not None and s.step - last["checkpoint_step"] >= run.checkpoint_every and s.step < n_steps:
            store.checkpoint(s, rows, rows_done(s.step))
            last["checkpoint_step"] = s.step

    def dataset(n_rows: int, status: str) -> xr.Dataset:
        ds = _result_dataset(case, run, system, rotor, names, rows[:n_rows], times[:n_rows], n_rev)
        ds.attrs.update(status=status, inputs=json.dumps(inputs), inputs_sha256=digest)
        return ds

    try:
        integrate_recorded(rotor, run, state, n_steps, recording, rows, on_chunk=on_chunk,
                           chunk=min(20000, run.checkpoint_every))
    except KeyboardInterrupt:
        if store is not None and last["state"].step > last["checkpoint_step"]:
            store.checkpoint(last["state"], rows, rows_done(last["state"].step))
        raise
    except IntegrationError as exc:
        exc.dataset = dataset(rows_done(exc.step - 1), f"failed: {exc}")
        exc.cause = divergence_cause(rotor, run, exc, exc.dataset)
        if store is not None:
            exc.saved_to = store.finish(exc.dataset)
        raise
    finally:
        if bar is not None:
            bar.close()
    ds = dataset(n_out, "complete")
    if store is not None:
        store.finish(ds)
    return ds


BUCKLING_SHARE = 0.5   # a rub force above this share of a blade's Euler load is named as the cause


def divergence_cause(rotor: RubbingRotor, run: RunOptions, error: IntegrationError,
                     recorded: xr.Dataset | None = None) -> str:
    """The likeliest reason a run failed, in words, from the system, the run options and the rows recorded."""
    if recorded is not None and recorded.sizes["time"] > 0 and recorded.sizes["blade"] > 0:
        real = rotor.geometry.blade_real
        # a cantilever's Euler load π² EI / (4 L²): the rub force compresses the blade along its length
        euler = np.pi**2 * real[:, BENDING_STIFFNESS] / (4 * real[:, LENGTH] ** 2)
        recent = recorded.normal_force.values[:, -20:].max(axis=1)
        reach = recorded.penetration.values[:, -20:].max(axis=1)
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
    return (f"a time step too large for the rub contact (dt = {run.dt:g} s), or a penetration far beyond the "
            f"blade's (δ0 = {rotor.case.delta0_um:g} µm); try a smaller dt, e.g. {run.dt / 4:g} s")


def integrate_recorded(rotor: RubbingRotor, run: RunOptions, state: NewmarkState, n_steps: int,
                       recording: Recording, rows: np.ndarray, on_chunk=None, chunk: int = 20000) -> NewmarkState:
    """Integrate up to step ``n_steps`` from ``state``, recording into ``rows``; returns the last state.

    ``on_chunk(state, steps_done)`` is called after each chunk of steps. ``run.integrator`` picks
    the compiled loop or the plain reference (dense matrices, dense solve every step); both
    record the same rows.
    """
    if run.integrator == "reference":
        return _integrate_reference(rotor, run, state, n_steps, recording, rows, on_chunk, chunk)
    terms, profile = rotor.speed_terms()
    stepper = CompiledNewmark(rotor.mass_h, terms, profile,
                              rotor.disk_dofs if rotor.disk_dofs is not None else np.zeros(0, dtype=np.int64),
                              [np.arange(s, s + bm.n_dof) for s, bm in rotor.blade_slices],
                              rotor.geometry.arrays(), len(rotor.blade_slices), run.dt,
                              run.gamma, run.beta, limit=run.divergence_limit)
    if not rotor.constant_speed:
        chunk = min(chunk, REFREEZE_STEPS)
    q, v, a = state.q.copy(), state.v.copy(), state.a.copy()
    clock, step = np.array([state.t]), np.array([state.step], dtype=np.int64)
    while step[0] < n_steps:
        before = int(step[0])
        n = min(chunk, n_steps - before)
        if not rotor.constant_speed:
            middle = clock[0] + 0.5 * n * run.dt
            stepper.freeze(rotor.speed_at(middle), rotor.angular_acceleration(middle))
        status = stepper.advance(q, v, a, clock, step, n, recording, rows)
        if status == CONTACT_NOT_CONVERGED:
            raise ContactIterationError(f"the contact force did not converge at t = {clock[0]:.6g} s "
                                        f"(step {int(step[0]) + 1})", int(step[0]) + 1, float(clock[0] + run.dt))
        if status == DIVERGED:
            raise Diverged(f"the solution diverged at t = {clock[0]:.6g} s (step {int(step[0])}): "
                           f"max |q| = {np.abs(q).max():.3g}", int(step[0]), float(clock[0]))
        state = NewmarkState(int(step[0]), float(clock[0]), q.copy(), v.copy(), a.copy())
        if on_chunk is not None:
            on_chunk(state, int(step[0]) - before)
    return state


def _integrate_reference(rotor, run, state, n_steps, recording, rows, on_chunk, chunk):
    on_q, on_acc = recording.on_q, recording.on_acc
    n_lin = on_q.shape[0] + on_acc.shape[0]

    def record(s: NewmarkState) -> None:
        k = s.step - recording.first_step
        if k > 0 and k % recording.every == 0 and k // recording.every <= rows.shape[0]:
            row = rows[k // recording.every - 1]
            row[:on_q.shape[0]] = on_q @ s.q
            row[on_q.shape[0]:n_lin] = on_acc @ s.a
            rotor.contact_force(s.t, s.q, s.v)
            row[n_lin:] = rotor.last_contact.ravel()

    while state.step < n_steps:
        before = state.step
        state = integrate(rotor, state, run.dt, min(chunk, n_steps - before), on_step=record, gamma=run.gamma,
                          beta=run.beta, limit=run.divergence_limit)
        if on_chunk is not None:
            on_chunk(state, state.step - before)
    return state


def _result_dataset(case, run, system, rotor, names, rows, times, n_rev) -> xr.Dataset:
    n_b = len(rotor.blade_slices)
    n_lin = len(names)
    column = {}
    for i, name in enumerate(names):
        column.setdefault(name, []).append(rows[:, i])
    diag = rows[:, n_lin:].reshape(-1, 3, n_b)
    signal = {name: np.array(cols) for name, cols in column.items()}
    text, _ = read_text(case.system)
    modes = natural_modes(rotor.model, case.speed_rpm, count=24)
    casing = system.casing
    blade_signal = {name: signal[name] if name in signal else np.zeros((0, len(times)))
                    for name in ("blade_bending", "blade_elongation")}
    ds = xr.Dataset(
        {
            "rotor_x": ("time", signal["rotor_x"][0], {"units": "m", "long_name": f"rotor X at node {case.output_node}"}),
            "rotor_y": ("time", signal["rotor_y"][0], {"units": "m", "long_name": f"rotor Y at node {case.output_node}"}),
            "rotor_theta_z": ("time", signal["rotor_theta_z"][0],
                              {"units": "rad", "long_name": f"rotor twist θZ at node {case.output_node}"}),
            "casing_x": ("time", signal["casing_x"][0], {"units": "m"}),
            "casing_y": ("time", signal["casing_y"][0], {"units": "m"}),
            "casing_x_acc": ("time", signal["casing_x_acc"][0], {"units": "m/s^2", "long_name": "casing X acceleration"}),
            "blade_bending": (("blade", "time"), blade_signal["blade_bending"],
                              {"units": "m", "long_name": "blade tip bending v(L)"}),
            "blade_elongation": (("blade", "time"), blade_signal["blade_elongation"],
                                 {"units": "m", "long_name": "blade tip longitudinal u(L)"}),
            "penetration": (("blade", "time"), diag[:, PENETRATION].T, {"units": "m"}),
            "normal_force": (("blade", "time"), diag[:, NORMAL].T, {"units": "N"}),
            "tangential_force": (("blade", "time"), diag[:, TANGENTIAL].T, {"units": "N"}),
            "natural_frequency_hz": ("mode", modes.frequency_hz.values,
                                     {"units": "Hz", "long_name": "rotor-blade natural frequencies at this speed"}),
            "natural_family": ("mode", modes.family.values),
            "casing_frequency_hz": ("casing_direction", np.sqrt([casing.kx / casing.mass, casing.ky / casing.mass])
                                    / (2 * np.pi), {"units": "Hz"}),
        },
        coords={"time": ("time", times, {"units": "s"}), "blade": np.arange(1, n_b + 1),
                "mode": modes.mode.values, "casing_direction": ["X", "Y"]},
        attrs={
            "case": case.name, "speed_rpm": case.speed_rpm, "f_r_hz": case.speed_rpm / 60.0,
            "delta0_um": case.delta0_um, "rubbing_blades": json.dumps(list(case.rubbing_blades)),
            "friction_coefficient": (casing.friction_coefficient if case.friction_coefficient is None
                                     else case.friction_coefficient),
            "output_node": case.output_node, "n_blades": n_b, "revolutions": n_rev,
            "run_options": json.dumps(asdict(run)), "system_toml": text, "bladerub_version": __version__,
        },
    )
    return ds


def with_run_options(case: Case, **changes) -> Case:
    changes = {k: v for k, v in changes.items() if v is not None}
    return replace(case, run=replace(case.run, **changes))
