"""What to run: a case (system, speed, initial penetration, rubbing blades) and the run options.

A case is plain, validated data; the built-in cases are Table 6 of the paper, read as in the
project's notes on it. Case files are TOML with the keys of :data:`CASE_KEYS`.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..errors import ConfigError
from ..store.presets import names as preset_names
from . import keys
from .system import System, load_system
from .validate import as_table, field_name, finite_number, no_unknown_keys, parse_toml, positive_number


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


@dataclass(frozen=True)
class Case:
    """One simulation: a system, a speed, an initial penetration and which blades may rub."""

    name: str
    system: str | System                 # preset name, TOML path, or the System itself
    speed_rpm: float
    delta0_um: float
    rubbing_blades: tuple[int, ...]      # 1-based; () for no rubbing
    output_node: int | None = None       # the main output node; None: the system's (see output_nodes)
    output_nodes: tuple[int, ...] = ()   # further shaft nodes to record
    friction_coefficient: float | None = None   # overrides the system's casing.friction_coefficient
    run: RunOptions = field(default_factory=RunOptions)

    @property
    def delta0(self) -> float:
        return self.delta0_um * 1e-6


# Table 6 of the paper, read as in NOTES.md
# (node 9, beside the right bearing, is where the paper reads the rotor's response)
BUILTIN_CASES = {
    "case1": Case("case1", "test-rig", 986.4, 0.0, (), output_node=9),
    "case2": Case("case2", "test-rig", 986.4, 50.0, (1,), output_node=9),
    "case3": Case("case3", "test-rig", 1478.4, 50.0, (1,), output_node=9),
    "case4": Case("case4", "test-rig", 986.4, 50.0, (1, 2, 3, 4), output_node=9),
    "case5": Case("case5", "test-rig", 1478.4, 50.0, (1, 2, 3, 4), output_node=9),
}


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


def checked_delta0_um(field_name: str, value) -> float:
    """An initial penetration in µm, refusing values that look like metres (5e-5) or are out of range."""
    value = finite_number(field_name, value)
    if abs(value) > 2000 or 0 < abs(value) < 1e-3:
        raise ConfigError(field_name, value, "a penetration in micrometres, 0.001 to 2000 µm in size "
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
    speed = positive_number("speed_rpm", d.get("speed_rpm"), "rev/min")
    if speed > MAX_SPEED_RPM:
        raise ConfigError("speed_rpm", speed, f"a speed up to {MAX_SPEED_RPM:g} rev/min")
    delta = checked_delta0_um("delta0_um", d.get("delta0_um", 0.0))
    system = d.get("system", "test-rig")
    if not isinstance(system, str):
        raise ConfigError("system", system, "a preset name or the path of a system TOML file")
    if system not in preset_names() and not Path(system).is_absolute():
        system = str(Path(source).parent / system)   # a relative path is the case file's neighbour
    blades = d.get("rubbing_blades", [])
    if blades == "all" or isinstance(blades, dict):
        blades = _rubbing_blades(blades, load_system(system))
    if not isinstance(blades, list) or not all(isinstance(b, int) and not isinstance(b, bool) and 1 <= b <= 10**6
                                               for b in blades):
        raise ConfigError("rubbing_blades", blades if isinstance(blades, (list, str)) else None,
                          'a list of blade numbers (from 1), "all", or a table by stage such as {1 = "all", 2 = [3]}')
    node = d.get("output_node")
    if node is not None and not _is_whole_number_from_1(node):
        raise ConfigError("output_node", None if isinstance(node, int) and not isinstance(node, bool) else node,
                          "a shaft node number (from 1)")
    nodes = d.get("output_nodes", [])
    if not isinstance(nodes, list) or not all(_is_whole_number_from_1(x) for x in nodes):
        raise ConfigError("output_nodes", nodes if isinstance(nodes, (list, str)) else None,
                          "a list of shaft node numbers (from 1)")
    mu = d.get("friction_coefficient")
    if mu is not None:
        mu = finite_number("friction_coefficient", mu)
        if not 0 <= mu <= 2:
            raise ConfigError("friction_coefficient", mu, "a friction coefficient between 0 and 2")
    run = RunOptions()
    if "model_range" in d:
        run = RunOptions(model_range=ModelRange.from_dict("model_range", d["model_range"]))
    return Case(name=str(d.get("name", Path(source).stem)), system=system, speed_rpm=speed, delta0_um=delta,
                rubbing_blades=tuple(blades), output_node=node, output_nodes=tuple(nodes),
                friction_coefficient=mu, run=run)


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
        if not (key.isdigit() and 1 <= int(key) <= len(counts)):
            raise ConfigError(field, None, f"a stage number from 1 to {len(counts)} as the key")
        stage = int(key)
        first, count = sum(counts[:stage - 1]), counts[stage - 1]
        if chosen == "all":
            chosen = list(range(1, count + 1))
        if not isinstance(chosen, list) or not all(_is_whole_number_from_1(b) and b <= count for b in chosen):
            raise ConfigError(field, chosen if isinstance(chosen, (list, str)) else None,
                              f'"all" or a list of stage {stage}\'s blade numbers, 1 to {count}')
        out.extend(first + b for b in chosen)
    return sorted(set(out))


def _is_whole_number_from_1(value) -> bool:
    return isinstance(value, int) and not isinstance(value, bool) and 1 <= value <= 10**6


# the fewest samples per revolution a record may have: orders 1 to 3 below Nyquist (the CLI's --samples-per-rev too)
MIN_SAMPLES_PER_REVOLUTION = 8


def recording_interval(run: RunOptions, speed_rpm: float) -> tuple[float, int]:
    """(time step, steps between samples) of a constant-speed run.

    With ``samples_per_revolution``, the step is the largest at most ``dt`` that makes a
    revolution a whole number of recording intervals of whole steps.
    """
    if not run.samples_per_revolution:
        return run.dt, run.output_every
    per_rev = run.samples_per_revolution
    if isinstance(per_rev, bool) or not isinstance(per_rev, (int, np.integer)) or per_rev < MIN_SAMPLES_PER_REVOLUTION:
        raise ConfigError("samples_per_revolution", per_rev, f"a whole number of samples per revolution from "
                                                             f"{MIN_SAMPLES_PER_REVOLUTION} (fewer put the low harmonics "
                                                             "at or past Nyquist), or None or 0 for every "
                                                             "output_every-th step")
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
