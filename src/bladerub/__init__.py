"""bladerub: vibration of rotor-blade-casing systems with blade-tip rubbing.

The public API is the names below, importable from the package itself
(``from bladerub import load_system, natural_modes, simulate``). The layers under it:

- ``bladerub.model``: the system and case descriptions, the physical parts, the assembly;
- ``bladerub.contact``: the rub law, the contact geometry, the rubbing rotor's equations;
- ``bladerub.solvers``: eigen, Newmark (reference and compiled), hub-leaf and harmonic solvers;
- ``bladerub.studies``: modes and Campbell diagrams, simulation, sweeps, bifurcation diagrams, run-ups,
  unbalance response;
- ``bladerub.post``: signal analysis, fault features, figures;
- ``bladerub.store``: presets, run store, checkpoints and result files;
- ``bladerub.cli``: the command line.

Each name is imported on first use, so that ``import bladerub`` stays quick and a command that
draws nothing never loads matplotlib.
"""

from __future__ import annotations

import importlib

__version__ = "0.1.0"

_PUBLIC = {
    "BladerubError": "errors", "ConfigError": "errors",
    "System": "model.system", "load_system": "model.system",
    "save_system": "model.serialise", "with_changes": "model.serialise",
    "Case": "model.case", "RunOptions": "model.case", "ModelRange": "model.case", "BUILTIN_CASES": "model.case",
    "load_case": "model.case",
    "natural_modes": "studies.modes", "modes_at": "studies.modes", "ModeSet": "studies.modes",
    "campbell": "studies.campbell", "engine_order_crossings": "studies.campbell",
    "simulate": "studies.simulate",
    "steady_state": "studies.steady", "continue_case": "studies.branch",
    "IntegrationError": "errors",
    "SweepGrid": "studies.sweep", "run_sweep": "studies.sweep",
    "SpeedRamp": "studies.runup", "run_up": "studies.runup",
    "BifurcationStudy": "studies.bifurcation", "run_bifurcation": "studies.bifurcation",
    "unbalance_response": "studies.unbalance",
    "poincare_section": "post.dynamics", "full_spectrum": "post.dynamics", "classify_result": "post.dynamics",
    "plot_bifurcation": "post.dynamics_plots", "plot_bode": "post.unbalance_plots", "plot_polar": "post.unbalance_plots",
    "fault_features": "post.features", "format_features": "post.features",
    "plot_campbell": "post.plotting", "plot_mode_shapes": "post.plotting", "plot_response": "post.plotting",
    "plot_waterfall": "post.study_plots", "plot_rub_map": "post.study_plots",
    "plot_spectrogram": "post.runup_plots", "plot_order_tracks": "post.runup_plots",
    "plot_branch": "post.branch_plots",
}

__all__ = sorted(_PUBLIC) + ["__version__"]


def __getattr__(name: str):
    if name not in _PUBLIC:
        raise AttributeError(f"module 'bladerub' has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{_PUBLIC[name]}", __name__), name)
    globals()[name] = value
    return value


def __dir__():
    return __all__
