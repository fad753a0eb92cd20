"""Studies: what a user runs on a system, built from the model, the contact and the solvers.

Natural modes and the Campbell diagram (``modes``), constant-speed simulation (``simulate``,
with what it records in ``result`` and why a run failed in ``diagnosis``), parameter sweeps
(``sweep``), bifurcation diagrams on them (``bifurcation``), run-ups (``runup``), the linear
unbalance response (``unbalance``) and the undamped critical speed map (``critical_map``). They may import every layer below them (model, contact,
solvers, store, post); the CLI and the package's top level sit above them.
"""
