"""The import graph of the packages: no cycle, and evaluation/ never imports pipeline/.

Every import counts, also one inside a function: a cycle that only a lazy import hides still
ties the modules together (neither can be read, tested or moved without the other).
"""

from __future__ import annotations

import ast
from pathlib import Path

from pipeline import PROJECT_ROOT

PACKAGES = ("pipeline", "evaluation")
#: The root package's face (``PROJECT_ROOT``, ``__version__``): every module may read it, and it
#: imports one module only to register config resolvers, so an edge into it ties nothing.
FACES = {"pipeline"}


def _modules() -> dict[str, Path]:
    out = {}
    for pkg in PACKAGES:
        for path in sorted((PROJECT_ROOT / pkg).rglob("*.py")):
            parts = list(path.relative_to(PROJECT_ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join(parts)] = path
    return out


def import_graph() -> dict[str, set[str]]:
    """Module -> the project modules it imports (``from a import b`` is ``a.b`` when that is a
    module, else ``a``)."""
    modules = _modules()
    graph: dict[str, set[str]] = {m: set() for m in modules}
    for name, path in modules.items():
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            targets = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                targets = [f"{node.module}.{a.name}" if f"{node.module}.{a.name}" in modules else node.module
                           for a in node.names]
            for t in targets:
                if t in modules and t != name and t not in FACES:
                    graph[name].add(t)
    return graph


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One cycle of ``graph`` as a list of modules (first = last), or None."""
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(n):
        state[n] = 1
        stack.append(n)
        for m in sorted(graph[n]):
            if state.get(m) == 1:
                return stack[stack.index(m):] + [m]
            if m not in state:
                found = visit(m)
                if found:
                    return found
        stack.pop()
        state[n] = 2
        return None

    for n in sorted(graph):
        if n not in state:
            found = visit(n)
            if found:
                return found
    return None


def test_no_import_cycle():
    cycle = find_cycle(import_graph())
    assert cycle is None, "import cycle: " + " -> ".join(cycle)


def test_find_cycle_finds_one():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": set()}) is None


def test_evaluation_never_imports_pipeline():
    graph = import_graph()
    bad = {m: sorted(t for t in ts if t.startswith("pipeline")) for m, ts in graph.items()
           if m.startswith("evaluation")}
    assert not {m: ts for m, ts in bad.items() if ts}
    for path in (PROJECT_ROOT / "evaluation").rglob("*.py"):  # not even the package's face
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.module:
                assert not node.module.startswith("pipeline"), f"{path}: imports {node.module}"
            if isinstance(node, ast.Import):
                assert not any(a.name.startswith("pipeline") for a in node.names), path
