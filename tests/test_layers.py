"""The package's layers, read from its source: every import statement in src/smcarm
(those inside functions and ``if TYPE_CHECKING`` blocks included) is an edge of the
module graph, and

* the graph has no cycle;
* the thesis's layer (`smcarm.thesis`) is imported only by itself, the commands
  (``smcarm.cli*``) and the package root;
* the simulation and the study layers do not import the report layer (the commands,
  and the study's command `smcarm.study.cli`, write the reports).

An edge goes to the module an import names: ``from smcarm import metrics`` to
`smcarm.metrics`, ``from smcarm.study import sweep`` to `smcarm.study` (``sweep`` is no
module); a package's ``__init__`` is not counted as imported by its submodules."""

from __future__ import annotations

import ast
from pathlib import Path

import smcarm

SRC = Path(smcarm.__file__).resolve().parent
PACKAGE = "smcarm"


def module_name(path: Path) -> str:
    parts = list(path.relative_to(SRC.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


MODULES = {module_name(p): p for p in sorted(SRC.rglob("*.py"))}


def _resolve(name: str, package: str, level: int) -> str:
    if not level:
        return name
    base = package.split(".")[: len(package.split(".")) - level + 1]
    return ".".join(base + ([name] if name else []))


def imports(module: str) -> set[str]:
    """The package's modules that ``module`` imports anywhere in its source."""
    path = MODULES[module]
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    out = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = _resolve(node.module or "", package, node.level)
            names = [f"{base}.{a.name}" if f"{base}.{a.name}" in MODULES else base
                     for a in node.names]
        else:
            continue
        for name in names:
            while name and name not in MODULES:  # ``import smcarm.x.y`` names a module or above
                name = name.rpartition(".")[0]
            if name.split(".")[0] == PACKAGE and name != module:
                out.add(name)
    return out


GRAPH = {m: imports(m) for m in MODULES}


def cycles(graph: dict[str, set[str]]) -> list[tuple[list[str], list[str]]]:
    """The graph's strongly connected components with more than one module (Tarjan):
    for each, a cycle through it ([a, b, ..., a]) and all its modules."""
    index, low, stack, on, comps = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                comps.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return [(_cycle_through(graph, set(c)), c) for c in comps]


def _cycle_through(graph, comp: set[str]) -> list[str]:
    """One cycle inside a strongly connected component, from its first module."""
    start = min(comp)
    paths = {start: [start]}
    todo = [start]
    while todo:  # breadth first: the shortest way back to start
        v = todo.pop(0)
        for w in sorted(graph[v] & comp):
            if w == start:
                return paths[v] + [start]
            if w not in paths:
                paths[w] = paths[v] + [w]
                todo.append(w)
    return sorted(comp)


def _within(module: str, *layers: str) -> bool:
    return any(module == layer or module.startswith(layer + ".") for layer in layers)


def test_the_scan_sees_the_package():
    assert {"smcarm", "smcarm.cli", "smcarm.experiment", "smcarm.thesis",
            "smcarm.simulation.result", "smcarm.study.montecarlo"} <= set(MODULES)
    assert "smcarm.scenario.schema" in GRAPH["smcarm.experiment"]
    assert {"smcarm.thesis.tables", "smcarm.thesis.explain"} <= GRAPH.get("smcarm.thesis.reproduce",
                                                                         set())
    assert "smcarm.study.montecarlo" in GRAPH["smcarm.studies"]  # a function-level import


def test_no_import_cycles():
    found = cycles(GRAPH)
    assert not found, f"{len(found)} import cycles: " + "; ".join(
        " -> ".join(cycle) + ("" if len(comp) == len(cycle) - 1 else f" (all of {comp} import "
                                                                        f"each other)")
        for cycle, comp in found)


def test_only_the_commands_import_the_thesis():
    allowed = ("smcarm.thesis", "smcarm.__main__")
    bad = sorted((m, sorted(t for t in GRAPH[m] if _within(t, "smcarm.thesis")))
                 for m in GRAPH if m != PACKAGE and not _within(m, *allowed)
                 and not m.startswith("smcarm.cli")
                 and any(_within(t, "smcarm.thesis") for t in GRAPH[m]))
    assert not bad, f"modules outside the thesis's layer and the commands import it: {bad}"


def test_simulation_and_study_do_not_import_the_report():
    bad = sorted((m, sorted(t for t in GRAPH[m] if _within(t, "smcarm.report")))
                 for m in GRAPH if _within(m, "smcarm.simulation", "smcarm.study")
                 and m != "smcarm.study.cli"
                 and any(_within(t, "smcarm.report") for t in GRAPH[m]))
    assert not bad, f"the simulation or study layer imports the report: {bad}"


#: The layers of docs/api.md#layers, lowest first: a module imports only its own layer
#: and the ones before it. The commands (``smcarm.cli*``, ``smcarm.study.cli``,
#: ``smcarm.task.cli``), ``smcarm.__main__`` and the package root are above them all;
#: the underscore helpers (``smcarm._checks``, ``smcarm._jit``, ...) and
#: ``smcarm.cli_errors`` below them all.
LAYERS = (
    ("smcarm.model",),
    ("smcarm.control", "smcarm.plugins"),
    ("smcarm.metrics", "smcarm.simulation", "smcarm.deploy", "smcarm.backends", "smcarm.task"),
    ("smcarm.scenario", "smcarm.experiment", "smcarm.output_folder"),
    ("smcarm.study", "smcarm.validate", "smcarm.estimator_comparison", "smcarm.lyapunov",
     "smcarm.task.optimise"),
    ("smcarm.report",),
    ("smcarm.studies", "smcarm.thesis"),
)
COMMANDS = ("smcarm.cli", "smcarm.cli_hardware", "smcarm.study.cli", "smcarm.task.cli",
            "smcarm.__main__")


def layer_of(module: str) -> int | None:
    """The index in `LAYERS` of the most specific entry that holds ``module``; None for
    the commands, the root and the helpers below every layer."""
    if module == PACKAGE or _within(module, *COMMANDS):
        return None
    best = None
    for i, names in enumerate(LAYERS):
        for name in names:
            if _within(module, name) and (best is None or len(name) > len(best[1])):
                best = (i, name)
    return best[0] if best else None


def test_every_module_has_its_layer():
    helpers = {m for m in MODULES if m.partition(".")[2].startswith("_") or m == "smcarm.cli_errors"}
    placed = {m for m in MODULES if layer_of(m) is not None}
    commands = {m for m in MODULES if m == PACKAGE or _within(m, *COMMANDS)}
    assert placed | helpers | commands == set(MODULES), sorted(
        set(MODULES) - placed - helpers - commands)


def test_no_module_imports_a_layer_above_its_own():
    bad = sorted((m, t) for m in GRAPH for t in GRAPH[m]
                 if layer_of(m) is not None and layer_of(t) is not None
                 and layer_of(t) > layer_of(m))
    assert not bad, f"imports from a lower layer up to a higher one: {bad}"
