"""The package's layers import downwards only.

Every ``import`` in the package (at module level or inside a function) is parsed and resolved,
and the target's layer must be one that the source's layer may use. The rules are the ones the
subpackages' docstrings state.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import bladerub

PACKAGE = Path(bladerub.__file__).parent
BASE = {"bladerub", "bladerub.errors", "bladerub.units", "bladerub.jit"}   # anyone may import these

# layer -> the layers (or single modules) it may import, besides itself and the base modules
MAY_IMPORT = {
    "store": set(),
    "post": set(),
    "model": {"store"},
    "contact": {"model", "store"},
    # the compiled step loop calls the rub kernel inside each step; nothing else of the model
    "solvers": {"contact.law"},
    "studies": {"model", "contact", "solvers", "store", "post"},
    "cli": {"model", "contact", "solvers", "store", "post", "studies"},
}
# a module that the rules above let a lower layer import must itself stay low
ONLY_BASE = {"contact.law"}
# the solvers' families (subpackages) import none of each other: only their own modules and the shared kernels
SOLVER_FAMILIES = {"timestep", "modal", "periodic"}
SOLVER_SHARED = {"bladerub.solvers", "bladerub.solvers.dense_kernels"}


def module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def imported_modules(path: Path) -> list[tuple[int, str]]:
    """(line, absolute module) of every import of a bladerub module in the file."""
    name = module_name(path)
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    found = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found += [(node.lineno, a.name) for a in node.names if a.name.split(".")[0] == "bladerub"]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[:len(base) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target.split(".")[0] != "bladerub":
                continue
            # `from .pkg import module` names a module; `from .module import name` names a member
            for alias in node.names:
                candidate = f"{target}.{alias.name}"
                is_module = (PACKAGE.parent / Path(*candidate.split("."))).with_suffix(".py").exists() or \
                    (PACKAGE.parent / Path(*candidate.split(".")) / "__init__.py").exists()
                found.append((node.lineno, candidate if is_module else target))
    return found


def layer_of(module: str) -> str | None:
    """'model', 'contact.law', 'cli', ... or None for the base modules and the package itself."""
    if module in BASE:
        return None
    parts = module.split(".")[1:]
    return parts[0]


def allowed(source: str, target: str) -> bool:
    if target in BASE:
        return True
    src, dst = layer_of(source), layer_of(target)
    short_target = target[len("bladerub."):]
    if source[len("bladerub."):] in ONLY_BASE:
        return False
    if src is None:             # a base module imports no layer (the package's lazy API is strings)
        return False
    if src == dst == "solvers":
        return solver_family(source) == solver_family(target) or target in SOLVER_SHARED
    if src == dst:
        return True
    rules = MAY_IMPORT[src]
    return dst in rules or any(short_target == r or short_target.startswith(r + ".") for r in rules)


def solver_family(module: str) -> str | None:
    """'timestep', 'modal' or 'periodic' for a module of a solvers family; None for the shared ones."""
    parts = module.split(".")
    return parts[2] if len(parts) > 2 and parts[2] in SOLVER_FAMILIES else None


SOURCES = sorted(PACKAGE.rglob("*.py"))


def test_every_module_is_in_a_known_layer():
    for path in SOURCES:
        name = module_name(path)
        layer = layer_of(name)
        assert layer is None or layer in MAY_IMPORT, f"{name} sits in no layer the rules know"


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: str(p.relative_to(PACKAGE)))
def test_imports_point_down(path):
    source = module_name(path)
    bad = [f"line {line}: {source} imports {target}" for line, target in imported_modules(path)
           if not allowed(source, target)]
    assert not bad, "\n".join(bad)


def test_the_rules_catch_an_upward_import():
    # the checker itself: a model module importing a study, a solver importing the model
    assert not allowed("bladerub.model.shaft", "bladerub.studies.simulate")
    assert not allowed("bladerub.solvers.timestep.newmark", "bladerub.model.system")
    assert not allowed("bladerub.post.signals", "bladerub.studies.modes")
    assert not allowed("bladerub.contact.law", "bladerub.model.system")
    assert allowed("bladerub.solvers.timestep.fast_newmark", "bladerub.contact.law")
    assert allowed("bladerub.studies.simulate", "bladerub.solvers.timestep.newmark")


def import_graph() -> dict[str, set[str]]:
    """Module -> the package modules it imports (at module level or inside a function)."""
    return {module_name(path): {target for _, target in imported_modules(path) if target != module_name(path)}
            for path in SOURCES}


def import_cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan), each sorted."""
    index, low, on_stack, stack, found = {}, {}, set(), [], []

    def visit(node):
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for nxt in graph.get(node, ()):
            if nxt not in index:
                visit(nxt)
                low[node] = min(low[node], low[nxt])
            elif nxt in on_stack:
                low[node] = min(low[node], index[nxt])
        if low[node] == index[node]:
            component = []
            while True:
                member = stack.pop()
                on_stack.discard(member)
                component.append(member)
                if member == node:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for node in sorted(graph):
        if node not in index:
            visit(node)
    return found


def test_no_import_cycle():
    cycles = import_cycles(import_graph())
    assert not cycles, "modules that import each other (imports inside functions count): " + \
        "; ".join(" <-> ".join(c) for c in cycles)


def test_the_cycle_check_finds_a_cycle():
    assert import_cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert import_cycles({"a": {"b"}, "b": set()}) == []


def test_solver_families_stay_apart():
    assert not allowed("bladerub.solvers.timestep.newmark", "bladerub.solvers.modal.eigen")
    assert not allowed("bladerub.solvers.periodic.harmonic_balance", "bladerub.solvers.timestep.hub_solve")
    assert allowed("bladerub.solvers.modal.follow_kernels", "bladerub.solvers.dense_kernels")
    assert allowed("bladerub.solvers.modal.floquet", "bladerub.solvers.modal.eigen")


MAX_LINES = 400


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: str(p.relative_to(PACKAGE)))
def test_a_long_module_says_why(path):
    """A module over MAX_LINES lines must say in its opening docstring why it is one ("one module" and the reason)."""
    text = path.read_text(encoding="utf-8")
    if text.count("\n") <= MAX_LINES:
        return
    doc = ast.get_docstring(ast.parse(text)) or ""
    assert "Why one module" in doc, f"{path.name}: {text.count(chr(10))} lines and no 'Why one module' paragraph"


# the floors of the modes at a speed (studies/modes/__init__.py): each imports only those below it
MODE_FLOORS = ["solve", "content", "mode_set", "diagram", "at_speed"]


def test_the_modes_floors_point_down():
    graph = import_graph()
    prefix = "bladerub.studies.modes."
    assert sorted(m[len(prefix):] for m in graph if m.startswith(prefix)) == sorted(MODE_FLOORS)
    for level, floor in enumerate(MODE_FLOORS):
        above = {prefix + f for f in MODE_FLOORS[level:]}
        upward = sorted(t for t in graph[prefix + floor] if t in above or t == "bladerub.studies.modes")
        assert not upward, f"{floor} imports {upward}, on its own floor or above"
    # nothing outside the subpackage climbs into it except through its floors' modules
    assert "bladerub.studies.campbell" not in {t for f in MODE_FLOORS for t in graph[prefix + f]}
