"""The shape of the code: the import graph of the package has no circle, the physics floor
(``problems/``, installed as ``metaopt.problems``) never imports the toolkit above it, and only the UAV
plug-in (``metaopt.uav``) imports the UAV physics.

Edges are the modules named by ``import`` and ``from ... import`` statements anywhere in a module (inside
functions too), as an import-graph tool such as grimp counts them; a package's ``__init__`` executed on
the way to one of its submodules is not an edge, nor is ``importlib.import_module`` of a plug-in by name
(the registry loads the built-in plug-ins that way, as it loads a user's).
"""

from __future__ import annotations

import ast
from pathlib import Path

from repo_paths import ROOT

FOLDERS = {"metaopt": ROOT / "metaopt", "metaopt.problems": ROOT / "problems"}


def _modules() -> dict[str, Path]:
    out: dict[str, Path] = {}
    for prefix, folder in FOLDERS.items():
        for path in folder.rglob("*.py"):
            parts = list(path.relative_to(folder).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join([prefix, *parts])] = path
    return out


def _resolve(name: str, modules: dict[str, Path]) -> str | None:
    """The module a dotted name refers to (the name itself, or the module that defines it)."""
    while name and name not in modules:
        name = name.rpartition(".")[0]
    return name or None


def _edges(modules: dict[str, Path]) -> dict[str, set[str]]:
    graph: dict[str, set[str]] = {m: set() for m in modules}
    for mod, path in modules.items():
        package = mod if path.name == "__init__.py" else mod.rpartition(".")[0]
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            names: list[str] = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    anchor = package.split(".")
                    anchor = anchor[:len(anchor) - node.level + 1]
                    base = ".".join([*anchor, base] if base else anchor)
                # ``from package import submodule`` names the submodule, ``from module import x`` the module
                names = [f"{base}.{a.name}" if f"{base}.{a.name}" in modules else base for a in node.names]
            for n in names:
                target = _resolve(n, modules)
                if target is not None and target != mod:
                    graph[mod].add(target)
    return graph


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []
    counter = [0]

    def visit(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph[v]:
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
                out.append(sorted(comp))

    for v in graph:
        if v not in index:
            visit(v)
    return out


def test_the_import_graph_has_no_circle():
    assert _cycles(_edges(_modules())) == []


def test_the_physics_floor_imports_nothing_of_the_toolkit():
    graph = _edges(_modules())
    up = sorted((m, t) for m, ts in graph.items() if m.startswith("metaopt.problems")
                for t in ts if not t.startswith("metaopt.problems"))
    assert up == []


def test_only_the_uav_plugin_knows_the_uav_physics():
    graph = _edges(_modules())
    knows = sorted(m for m, ts in graph.items() if not m.startswith(("metaopt.problems", "metaopt.uav"))
                   and any(t.startswith("metaopt.problems.uav") for t in ts))
    assert knows == []


def test_no_module_is_over_500_lines():
    long = {m: n for m, p in _modules().items() if (n := len(p.read_text().splitlines())) > 500}
    assert long == {}
