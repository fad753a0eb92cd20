"""What to run: a case (system, speed, initial penetration, rubbing blades) and the run options.

A case is plain, validated data; the built-in cases are Table 6 of the paper, read as in the
project's notes on it. Case files are TOML with the keys of :data:`CASE_KEYS`.
"""

from __future__ import annotations

import json
import numbers
import os
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..errors import ConfigError
from ..store.presets import names as preset_names
from . import keys
from .system import System, load_system
from .validate import (as_integer, as_table, field_name, finite_number, no_unknown_keys, non_negative, parse_toml,
                       positive_number)


INTEGRATORS = ("compiled", "reference")
# the fewest samples per revolution a record may have: orders 1 to 3 below Nyquist (the CLI's --samples-per-rev too)
MIN_SAMPLES_PER_REVOLUTION = 8


@dataclass(frozen=True)
class ModelRange:
    """Where the blade model is trusted; a run past any of these is warned about (output, features.json).

    The blades are linear Timoshenko beams on assumed modes: small deflections and section rotations,
    and an axial load well below buckling. The defaults: a tip deflection |v(L)| of 5 % of the blade
    length, a section rotation |ψ(L)| of 0.1 rad, a compressive (normal) rub force of 25 % of the
    clamped-free Euler load π²EI/(4L²). Case files set them in a ``[model_range]`` table.
    """

    tip_deflection_share: float = 0.05      # of the blade's length
    section_rotation_rad: float = 0.1
    euler_load_share: float = 0.25          # of π²EI/(4L²), E I of the bending direction
    # The root bending stress against the material's yield_strength belongs here too, once materials
    # carry that key (another issue adds it); studies.result and post.features leave it marked unchecked.

    @classmethod
    def from_dict(cls, path: str, d) -> "ModelRange":
        d = as_table(path, d)
        no_unknown_keys(path, d, set(keys.MODEL_RANGE))
        default = cls()
        return cls(**{name: positive_number(f"{path}.{name}", d.get(name, getattr(default, name)), unit)
                      for name, unit in (("tip_deflection_share", "share of the blade length"),
                                         ("section_rotation_rad", "rad"),
                                         ("euler_load_share", "share of the Euler load"))})


@dataclass(frozen=True)
class RunOptions:
    """How a case is integrated and recorded; checked as it is made (``ConfigError`` naming the field)."""

    duration: float = 1.0     # recorded time (s), rounded to whole revolutions
    # integrated and discarded first (s); None: until the slowest decaying mode at the running speed has
    # fallen to 1e-4 of its start (studies/settling.py), at most max_transient
    transient: float | None = None
    max_transient: float = 5.0
    dt: float = 4.0e-5        # the largest time step; see samples_per_revolution
    # A constant-speed run records this many samples per revolution, the time step shortened
    # (to dt at most) so that a revolution is a whole number of steps and the transient whole
    # revolutions: every order below half of it lies on a bin at any speed, and the samples at
    # θ = 0 are a Poincaré section. None: every output_every-th step at dt (run-ups always).
    samples_per_revolution: int | None = 256
    output_every: int = 5     # record every n-th step (5 kHz at the default dt)
    gamma: float = 0.5
    beta: float = 0.25
    integrator: str = "compiled"  # or "reference": dense matrices and a dense solve every step
    checkpoint_every: int = 250_000  # steps between checkpoints of a run that has a folder
    divergence_limit: float = 1.0    # a run whose |q_i| exceeds this (m, rad) has diverged
    model_range: ModelRange = field(default_factory=ModelRange)   # warned about past these, not stopped

    def __post_init__(self):
        for name, value in _checked_run_options(self).items():
            object.__setattr__(self, name, value)


def _checked_run_options(run: RunOptions) -> dict:
    """The run options' values, checked (the one set of checks: the CLI's options come through here too)."""
    out = {"duration": positive_number("duration", run.duration, "s"),
           "transient": None if run.transient is None else non_negative("transient", run.transient, "s"),
           "max_transient": positive_number("max_transient", run.max_transient, "s"),
           "dt": positive_number("dt", run.dt, "s")}
    if not isinstance(run.model_range, ModelRange):
        raise ConfigError("model_range", None, "a ModelRange (or a [model_range] table in a case file)")
    per_rev = run.samples_per_revolution
    if per_rev is not None and (isinstance(per_rev, bool) or not isinstance(per_rev, numbers.Integral)
                                or per_rev < MIN_SAMPLES_PER_REVOLUTION):
        raise ConfigError("samples_per_revolution", per_rev, f"a whole number of samples per revolution from "
                                                             f"{MIN_SAMPLES_PER_REVOLUTION} (fewer put the low harmonics "
                                                             "at or past Nyquist), or None for every output_every-th step")
    out["samples_per_revolution"] = None if per_rev is None else int(per_rev)
    out["output_every"] = as_integer("output_every", run.output_every, 1)
    gamma, beta = finite_number("gamma", run.gamma), finite_number("beta", run.beta)
    if not 0.5 <= gamma <= 1.0:
        raise ConfigError("gamma", run.gamma, "a Newmark γ from 1/2 to 1")
    if not 0.0 <= beta <= 0.5:
        raise ConfigError("beta", run.beta, "a Newmark β from 0 to 1/2")
    out["gamma"], out["beta"] = gamma, beta
    if run.integrator not in INTEGRATORS:
        raise ConfigError("integrator", run.integrator, f"one of {', '.join(INTEGRATORS)}")
    out["checkpoint_every"] = as_integer("checkpoint_every", run.checkpoint_every, 1)
    limit = run.divergence_limit
    if isinstance(limit, bool) or not isinstance(limit, numbers.Real) or not limit > 0:
        raise ConfigError("divergence_limit", limit, "a bound > 0 on |q| (m, rad), or inf for none")
    out["divergence_limit"] = float(limit)
    return out


@dataclass(frozen=True)
class Case:
    """One simulation: a system, a speed, an initial penetration and which blades may rub.

    Checked as it is made, by the same checks a case file goes through (:func:`load_case` builds
    its Case from the file's values), so that the same values give the same Case or the same
    ``ConfigError``. ``rubbing_blades`` takes what a case file does: blade numbers, ``"all"``, or a
    table by stage (``{2: "all"}``, ``{1: [3]}``), kept as the tuple of blade numbers it names.
    ``delta0_um`` is one δ0 for every stage whose blades may rub, or a table by stage (``{2: 40}``),
    kept as ((stage, µm), ...) in stage order; :func:`stage_delta0_um` gives each stage's
    (docs/input-files.md, "The rub geometry").
    """

    name: str
    system: str | System                 # preset name, TOML path, or the System itself
    speed_rpm: float
    delta0_um: float | tuple[tuple[int, float], ...]
    rubbing_blades: tuple[int, ...]      # 1-based, stage by stage; () for no rubbing
    output_node: int | None = None       # the main output node; None: the system's (see output_nodes)
    output_nodes: tuple[int, ...] = ()   # further shaft nodes to record
    friction_coefficient: float | None = None   # overrides the system's casing.friction_coefficient
    run: RunOptions = field(default_factory=RunOptions)

    def __post_init__(self):
        for name, value in _checked_case(self).items():
            object.__setattr__(self, name, value)



def stage_delta0_um(case: Case, system: System, delta0_um=None) -> tuple[float | None, ...]:
    """Each stage's δ0 (µm): the case's (its one number, or its table's entry; ``delta0_um`` instead, where given)
    for a stage whose blades may rub, None for a stage none of whose blades may (its casing sits concentric)."""
    delta0_um = case.delta0_um if delta0_um is None else delta0_um
    stages = system.blade_stages
    rubbing = {stages[b - 1] for b in case.rubbing_blades if b <= len(stages)}
    table = dict(delta0_um) if isinstance(delta0_um, tuple) else None
    return tuple(None if k not in rubbing else table[k] if table is not None else float(delta0_um)
                 for k in range(1, len(system.stages) + 1))


def delta0_text(delta0_um) -> str:
    """δ0 in words: "50 µm", or by stage "40 µm at stage 2"."""
    if isinstance(delta0_um, tuple):
        return ", ".join(f"{v:g} µm at stage {k}" for k, v in delta0_um) or "none"
    return f"{delta0_um:g} µm"


def delta0_attribute(delta0_um) -> float | str:
    """δ0 as a result's attribute: the number, or the table by stage as JSON ({"2": 40.0})."""
    return json.dumps({str(k): v for k, v in delta0_um}) if isinstance(delta0_um, tuple) else delta0_um


def casing_stage(case: Case, system: System) -> int:
    """The stage whose casing a result shows as casing_x …: the first whose blades may rub, else 1."""
    stages = system.blade_stages
    return min((stages[b - 1] for b in case.rubbing_blades if b <= len(stages)), default=1)


def output_nodes(case: Case, system: System) -> tuple[int, tuple[int, ...]]:
    """The main output node and every recorded node (ascending, the main one among them).

    The main node is the case's ``output_node``, else the system's, else the first bladed disk's
    node, else the first disk's, else node 1.
    """
    main = case.output_node or system.output_node
    if main is None:
        disk = system.bladed_disk or (system.disks[0] if system.disks else None)
        main = disk.node if disk is not None else 1
    n = system.shaft.n_nodes
    field = "output_node" if case.output_node is not None else "system output_node"
    if not 1 <= main <= n:
        raise ConfigError(field, main, f"a node number from 1 to {n}")
    for node in case.output_nodes:
        if not 1 <= node <= n:
            raise ConfigError("output_nodes", node, f"node numbers from 1 to {n}")
    return main, tuple(sorted({main, *case.output_nodes}))


# A δ0 this deep is far past the model's small deformations (docs/rubbing.md: on case 4 at 3,000 rev/min
# a blade's section rotation passes 1 rad from about 2.2 mm) but inside the stability studies made there
# (to 3.7 mm); the rub law's own limit, δ*/2, is checked against each rubbing blade before a run.
MAX_DELTA0_UM = keys.CASE["delta0_um"].maximum


def checked_delta0_um(field_name: str, value) -> float:
    """An initial penetration in µm, refusing values that look like metres (5e-5) or are out of range."""
    value = finite_number(field_name, value)
    if abs(value) > MAX_DELTA0_UM or 0 < abs(value) < 1e-3:
        raise ConfigError(field_name, value, f"a penetration in micrometres, 0.001 to {MAX_DELTA0_UM:g} µm in size "
                                             "(was it given in metres or millimetres?)")
    return value


MAX_SPEED_RPM = keys.MAX_SPEED_RPM

CASE_KEYS = set(keys.CASE)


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
    system = d.get("system", "test-rig")
    if isinstance(system, str) and system not in preset_names() and not Path(system).is_absolute():
        system = str(Path(source).parent / system)   # a relative path is the case file's neighbour
    # what the file gives, checked by Case itself: the checks a Case made in Python goes through
    run = RunOptions()
    if "model_range" in d:
        run = RunOptions(model_range=ModelRange.from_dict("model_range", d["model_range"]))
    return Case(name=d.get("name", Path(source).stem), system=system, speed_rpm=d.get("speed_rpm"),
                delta0_um=d.get("delta0_um", 0.0), rubbing_blades=d.get("rubbing_blades", []),
                output_node=d.get("output_node"), output_nodes=d.get("output_nodes", []),
                friction_coefficient=d.get("friction_coefficient"), run=run)


def _listed(value):
    """A tuple given in Python as the list a TOML array is (so that both read, and print, alike)."""
    return list(value) if isinstance(value, tuple) else value


def _checked_case(case: Case) -> dict:
    """The case's values, checked and normalised: the one set of checks of case files and of Cases made in Python."""
    speed = positive_number("speed_rpm", case.speed_rpm, "rev/min")
    if speed > MAX_SPEED_RPM:
        raise ConfigError("speed_rpm", speed, f"a speed up to {MAX_SPEED_RPM:g} rev/min")
    system = case.system
    if isinstance(system, os.PathLike):
        system = os.fspath(system)
    if not isinstance(system, (str, System)):
        raise ConfigError("system", system, "a preset name or the path of a system TOML file (in Python, or a System)")
    blades = _listed(case.rubbing_blades)
    if blades == "all" or isinstance(blades, dict):
        blades = _rubbing_blades(blades, load_system(system))
    if not isinstance(blades, list) or not all(_is_whole_number_from_1(b) for b in blades):
        raise ConfigError("rubbing_blades", blades if isinstance(blades, (list, str)) else None,
                          'a list of blade numbers (from 1), "all", or a table by stage such as {1 = "all", 2 = [3]}')
    delta = _checked_delta0(case.delta0_um, blades, system)
    node = case.output_node
    if node is not None and not _is_whole_number_from_1(node):
        raise ConfigError("output_node", None if isinstance(node, numbers.Integral) and not isinstance(node, bool)
                          else node, "a shaft node number (from 1)")
    nodes = _listed(case.output_nodes)
    if not isinstance(nodes, list) or not all(_is_whole_number_from_1(x) for x in nodes):
        raise ConfigError("output_nodes", nodes if isinstance(nodes, (list, str)) else None,
                          "a list of shaft node numbers (from 1)")
    mu = case.friction_coefficient
    if mu is not None:
        mu = finite_number("friction_coefficient", mu)
        if not 0 <= mu <= 2:
            raise ConfigError("friction_coefficient", mu, "a friction coefficient between 0 and 2")
    if not isinstance(case.name, str):
        raise ConfigError("name", case.name, "a string")
    if not isinstance(case.run, RunOptions):
        raise ConfigError("run", case.run, "RunOptions")
    return {"system": system, "speed_rpm": speed, "delta0_um": delta, "rubbing_blades": tuple(int(b) for b in blades),
            "output_node": None if node is None else int(node), "output_nodes": tuple(int(x) for x in nodes),
            "friction_coefficient": mu}


def _checked_delta0(value, blades: list[int], system) -> float | tuple[tuple[int, float], ...]:
    """One δ0 (µm), or a table by stage {stage: µm}, naming each stage whose blades may rub and no other."""
    if isinstance(value, tuple):        # the form a Case keeps a table in, ((stage, µm), ...)
        if all(isinstance(pair, tuple) and len(pair) == 2 for pair in value):
            value = dict(value)
    if not isinstance(value, dict):
        return checked_delta0_um("delta0_um", value)
    system = load_system(system)
    stages = system.blade_stages
    rubbing = sorted({stages[b - 1] for b in blades if b <= len(stages)})
    out = {}
    for key, given in value.items():
        field = f"delta0_um.{key}"
        stage = _stage_number(key)
        if stage is None or not 1 <= stage <= len(system.stages):
            raise ConfigError(field, None, f"a stage number from 1 to {len(system.stages)} as the key")
        delta = checked_delta0_um(field, given)
        if stage not in rubbing:
            raise ConfigError(field, delta, f"a stage whose blades may rub (rubbing_blades names none of stage "
                                            f"{stage}'s; its casing sits concentric)")
        out[stage] = delta
    missing = [k for k in rubbing if k not in out]
    if missing:
        raise ConfigError("delta0_um", {str(k): v for k, v in sorted(out.items())},
                          f"a δ0 for each stage whose blades may rub (stage {missing[0]}'s is missing)")
    return tuple(sorted(out.items()))


def _stage_number(key) -> int | None:
    """A stage number given as a table's key: its text in TOML ("2"), the number itself in Python."""
    if _is_whole_number_from_1(key):
        return int(key)
    return int(key) if isinstance(key, str) and key.isdigit() else None


def _rubbing_blades(value, system: System) -> list[int]:
    """Blade numbers (stage by stage, from 1) of "all" or of a table {stage = "all" or [blades of that stage]}."""
    counts = [stage.blades.count for stage in system.stages]
    if value == "all":
        if not sum(counts):
            raise ConfigError("rubbing_blades", "all", f"blades that can rub; the system {system.name!r} has none "
                                                       "(rubbing_blades = [] for none)")
        return list(range(1, 1 + sum(counts)))
    out = []
    for key, chosen in value.items():
        field = f"rubbing_blades.{key}"
        stage = _stage_number(key)
        if stage is None or not 1 <= stage <= len(counts):
            raise ConfigError(field, None, f"a stage number from 1 to {len(counts)} as the key")
        first, count = sum(counts[:stage - 1]), counts[stage - 1]
        chosen = _listed(chosen)
        if chosen == "all":
            chosen = list(range(1, count + 1))
        if not isinstance(chosen, list) or not all(_is_whole_number_from_1(b) and b <= count for b in chosen):
            raise ConfigError(field, chosen if isinstance(chosen, (list, str)) else None,
                              f'"all" or a list of stage {stage}\'s blade numbers, 1 to {count}')
        out.extend(first + b for b in chosen)
    return sorted(set(out))


def _is_whole_number_from_1(value) -> bool:
    return isinstance(value, numbers.Integral) and not isinstance(value, bool) and 1 <= value <= 10**6


# Table 6 of the paper, read as in NOTES.md
# (node 9, beside the right bearing, is where the paper reads the rotor's response)
BUILTIN_CASES = {
    "case1": Case("case1", "test-rig", 986.4, 0.0, (), output_node=9),
    "case2": Case("case2", "test-rig", 986.4, 50.0, (1,), output_node=9),
    "case3": Case("case3", "test-rig", 1478.4, 50.0, (1,), output_node=9),
    "case4": Case("case4", "test-rig", 986.4, 50.0, (1, 2, 3, 4), output_node=9),
    "case5": Case("case5", "test-rig", 1478.4, 50.0, (1, 2, 3, 4), output_node=9),
}


def recording_interval(run: RunOptions, speed_rpm: float) -> tuple[float, int]:
    """(time step, steps between samples) of a constant-speed run.

    With ``samples_per_revolution``, the step is the largest at most ``dt`` that makes a
    revolution a whole number of recording intervals of whole steps.
    """
    if not run.samples_per_revolution:
        return run.dt, run.output_every
    period = 60.0 / speed_rpm
    every = max(1, int(np.ceil(period / (run.samples_per_revolution * run.dt) - 1e-9)))
    return period / (run.samples_per_revolution * every), every


def recording_steps(run: RunOptions, speed_rpm: float) -> tuple[float, int, int]:
    """(time step, steps between samples, transient steps) of a constant-speed run whose transient is known
    (``studies.settling.resolved_run`` sizes a default one).

    With ``samples_per_revolution`` the transient is rounded up to whole revolutions, so that the
    record starts at θ = 0.
    """
    if run.transient is None:
        raise ValueError("the run's transient is not sized yet (studies.settling.resolved_run sizes it)")
    dt, every = recording_interval(run, speed_rpm)
    if not run.samples_per_revolution:
        return dt, every, int(round(run.transient / dt))
    period = 60.0 / speed_rpm
    steps_per_revolution = run.samples_per_revolution * every
    return dt, every, int(np.ceil(run.transient / period - 1e-9)) * steps_per_revolution


def with_run_options(case: Case, **changes) -> Case:
    changes = {k: v for k, v in changes.items() if v is not None}
    return replace(case, run=replace(case.run, **changes))
