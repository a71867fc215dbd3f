"""The package's layering, enforced as a graph: which layer may import which, and never.

The layers, lowest first, and the layers each may import directly (:data:`ALLOWED`; it
may also import itself and whatever those may, transitively)::

    base         errors, _version, _atomic, _backend
    page         (one page writer: HTML, Markdown, PNG)  <- base
    inputs       registry, limits, _cost, io, outputs, _parse  <- base
    envmap                                              <- inputs
    sh                                                  <- envmap
    models                                              <- sh
    conventions                                         <- sh
    export                                              <- conventions
    reference                                           <- sh
    occlusion                                           <- reference
    measure                                             <- models, occlusion, export
    report                                              <- measure, page
    sweep                                               <- measure, page
    decide                                              <- report, sweep
    bench                                               <- sweep
    cli          cli, __main__                          <- decide, bench

that is ``envmap -> sh -> {models | conventions -> export | reference -> occlusion} ->
measure -> {report, sweep} -> decide -> cli`` (issue 19). A measurement reads engine bakes
through ``export`` (``RunSettings.bakes``: ``shref.export.bakes`` imports them into
shref's convention) and never touches an engine's convention itself (:data:`NEVER`: the
rules are about direct imports).

:data:`ALLOWED` states the edges as data, :data:`NEVER` the rules that must hold whatever
edge is added later (each is checked against the closure of :data:`ALLOWED` too, so the
data cannot contradict them). Every import counts, at module level or inside a function
(a deferred import is still a dependency), and so does importing the package root
``shref`` (the public facade, which loads layers lazily): no module inside the package
may use it. A failure names the importing module, its line and the edge.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "shref"

#: layer -> module prefixes (the first dotted name below ``shref``)
LAYERS = {
    "base": ["errors", "_version", "_atomic", "_backend"],
    "page": ["page"],
    "inputs": ["registry", "limits", "_cost", "io", "outputs", "_parse"],
    "envmap": ["envmap"],
    "sh": ["sh"],
    "models": ["models"],
    "conventions": ["conventions"],
    "export": ["export"],
    "reference": ["reference"],
    "occlusion": ["occlusion"],
    "measure": ["measure"],
    "report": ["report"],
    "sweep": ["sweep"],
    "decide": ["decide"],
    "bench": ["bench"],
    "cli": ["cli", "__main__"],
}

#: layer -> the layers it may import directly (and, through them, what they may)
ALLOWED = {
    "base": [],
    "page": ["base"],
    "inputs": ["base"],
    "envmap": ["inputs"],
    "sh": ["envmap"],
    "models": ["sh"],
    "conventions": ["sh"],
    "export": ["conventions"],
    "reference": ["sh"],
    "occlusion": ["reference"],
    "measure": ["models", "occlusion", "export"],
    "report": ["measure", "page"],
    "sweep": ["measure", "page"],
    "decide": ["report", "sweep"],
    "bench": ["sweep"],
    "cli": ["decide", "bench"],
}

#: (importer, imported, why never): rules of the shape, whatever edges ALLOWED gains
NEVER = [
    ("measure", "conventions", "a measurement is in shref's convention (Mitsuba's world); "
                               "engines' conventions are read and written above it"),
    ("page", "measure", "the page writer lays out what it is given; it decides nothing"),
    ("report", "sweep", "a report is one measurement, a sweep many: siblings; what both "
                        "need (one page writer, issue 19) lives in a layer both import"),
    ("sweep", "report", "a sweep is many measurements, a report one: siblings; what both "
                        "need (one page writer, issue 19) lives in a layer both import"),
    ("models", "reference", "a lighting model is fitted from the map alone, never a render"),
    ("models", "occlusion", "nor from a scene's occlusion (treatments go on top, in measure)"),
    ("reference", "models", "the reference knows nothing of the predictions it judges"),
    ("occlusion", "models", "occlusion treatments apply to any prediction, from measure"),
    ("conventions", "reference", "a convention is a convention of coefficients, not of "
                                 "renders"),
    ("envmap", "sh", "a map is radiance; its projection is the layer above"),
]

#: (importer module, imported module) edges that break the graph today, each with the
#: issue that removes it; none.
EXCEPTIONS: dict[tuple[str, str], str] = {}


def _modules() -> dict[str, Path]:
    out = {}
    for path in PACKAGE.rglob("*.py"):
        parts = list(path.relative_to(PACKAGE).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(["shref", *parts])] = path
    return out


MODULES = _modules()


def _layer(module: str) -> str | None:
    """The layer of a ``shref.*`` module; None for the root package."""
    rest = module.split(".")[1:]
    if not rest:
        return None
    for layer, prefixes in LAYERS.items():
        if rest[0] in prefixes:
            return layer
    raise AssertionError(f"{module} belongs to no layer: add it to LAYERS in {__file__}")


def _reachable(layer: str) -> set[str]:
    """The layers ``layer`` may import: itself and the closure of :data:`ALLOWED`."""
    seen, todo = {layer}, [layer]
    while todo:
        for below in ALLOWED[todo.pop()]:
            if below not in seen:
                seen.add(below)
                todo.append(below)
    return seen


def _resolve(module: str, node: ast.ImportFrom | ast.Import) -> list[str]:
    """The shref modules an import statement in ``module`` loads."""
    is_package = MODULES[module].name == "__init__.py"
    if isinstance(node, ast.Import):
        return [a.name for a in node.names if a.name.split(".")[0] == "shref"]
    if node.level:
        base = module.split(".")
        base = base if is_package else base[:-1]
        base = base[: len(base) - (node.level - 1)]
        target = ".".join(base + ([node.module] if node.module else []))
    else:
        target = node.module or ""
    if target.split(".")[0] != "shref":
        return []
    out = []
    for alias in node.names:
        sub = f"{target}.{alias.name}"
        out.append(sub if sub in MODULES else target)
    return out


def _imports() -> dict[str, dict[str, int]]:
    """module -> {imported module: line of its first import}."""
    graph: dict[str, dict[str, int]] = {}
    for module, path in MODULES.items():
        tree = ast.parse(path.read_text(encoding="utf-8"))
        targets: dict[str, int] = {}
        for node in ast.walk(tree):
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                for target in _resolve(module, node):
                    if target != module:
                        targets[target] = min(targets.get(target, node.lineno), node.lineno)
        graph[module] = targets
    return graph


GRAPH = _imports()


def _where(module: str, target: str) -> str:
    path = MODULES[module].relative_to(PACKAGE.parent)
    return f"{path}:{GRAPH[module][target]}: {module} imports {target}"


def test_the_graph_data_is_consistent():
    """Every layer is in ALLOWED, the layer graph has no cycle, and no NEVER rule is one
    of its edges (NEVER rules are about direct imports: measure reaches conventions only
    through export, which imports bakes into shref's convention)."""
    assert set(ALLOWED) == set(LAYERS)
    assert all(below in LAYERS for belows in ALLOWED.values() for below in belows)
    for layer in LAYERS:
        for below in ALLOWED[layer]:
            assert layer not in _reachable(below), f"layer cycle through {layer} -> {below}"
    contradicted = [f"{a} -> {b}" for a, b, _ in NEVER if b in ALLOWED[a]]
    assert contradicted == [], "ALLOWED reaches what NEVER forbids: " + ", ".join(contradicted)
    for module, target in EXCEPTIONS:
        assert target in GRAPH.get(module, {}), f"stale exception {module} -> {target}"


def test_every_module_has_a_layer():
    for module in MODULES:
        _layer(module)


def test_no_module_imports_the_package_root():
    offenders = sorted(_where(m, "shref") for m, targets in GRAPH.items()
                       if m != "shref" and "shref" in targets)
    assert offenders == [], "use shref._version / the layer modules, not `shref`:\n" + \
        "\n".join(offenders)


def test_every_import_is_an_allowed_edge():
    bad = []
    for module, targets in GRAPH.items():
        own = _layer(module)
        if own is None:
            continue
        allowed = _reachable(own)
        for target in targets:
            layer = _layer(target)
            if layer is not None and layer not in allowed \
                    and (module, target) not in EXCEPTIONS:
                bad.append(f"{_where(module, target)} ({own} -> {layer} is not an edge of "
                           "ALLOWED)")
    assert bad == [], "imports outside the layer graph:\n" + "\n".join(sorted(bad))


def test_no_import_breaks_a_never_rule():
    never = {(a, b): why for a, b, why in NEVER}
    bad = []
    for module, targets in GRAPH.items():
        for target in targets:
            why = never.get((_layer(module), _layer(target)))
            if why is not None and (module, target) not in EXCEPTIONS:
                bad.append(f"{_where(module, target)}: {why}")
    assert bad == [], "imports a NEVER rule forbids:\n" + "\n".join(sorted(bad))


def test_no_import_cycle():
    """Tarjan's strongly connected components of the module graph: all of size one."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    cycles = []
    counter = [0]

    def visit(v):  # iterative depth-first search (no recursion limit)
        work = [(v, iter(sorted(GRAPH.get(v, ()))))]
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is None:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[node])
                if low[node] == index[node]:
                    component = []
                    while True:
                        w = stack.pop()
                        on_stack.discard(w)
                        component.append(w)
                        if w == node:
                            break
                    if len(component) > 1:
                        cycles.append(sorted(component))
                continue
            if child not in MODULES:
                continue
            if child not in index:
                index[child] = low[child] = counter[0]
                counter[0] += 1
                stack.append(child)
                on_stack.add(child)
                work.append((child, iter(sorted(GRAPH.get(child, ())))))
            elif child in on_stack:
                low[node] = min(low[node], index[child])

    for module in sorted(MODULES):
        if module not in index:
            visit(module)
    assert cycles == [], "import cycles:\n" + "\n".join(" <-> ".join(c) for c in cycles)


@pytest.mark.parametrize("module", ["shref.sh.basis", "shref.envmap", "shref.measure",
                                    "shref.export"])
def test_importing_a_layer_loads_only_what_it_may_import(module):
    """``import shref.sh.basis`` must not load report/decide (the root is lazy)."""
    import subprocess
    import sys

    code = (f"import sys, {module}; "
            "print(' '.join(sorted(m for m in sys.modules if m.startswith('shref.'))))")
    loaded = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            check=True).stdout.split()
    allowed = _reachable(_layer(module))
    outside = [m for m in loaded if m in MODULES and _layer(m) not in allowed]
    assert outside == [], f"import {module} loaded {outside}"
