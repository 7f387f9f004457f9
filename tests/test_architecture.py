"""Architecture rules of the source tree, checked from the sources with `ast` (nothing is imported).

- no import cycle between the modules of `planner` and `companion`, counting
  imports inside functions and the package ``__init__`` that every import of
  a submodule runs;
- no module longer than `MAX_LINES` lines;
- fcl is imported only under ``planner/collision``;
- the companion's integrator side (``companion.files``, ``companion.mavlink``,
  ``companion.geo``) does not reach fcl through any chain of imports.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("planner", "companion")
MAX_LINES = 600
FCL_HOME = "planner.collision"
INTEGRATOR = ("companion.files", "companion.mavlink", "companion.geo")


def module_files() -> dict[str, Path]:
    """Module name -> source file, for every module of the packages (a package is its ``__init__``)."""
    out = {}
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            parts = list(path.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            out[".".join(parts)] = path
    return out


def _resolve(name: str, modules: dict[str, Path]) -> str | None:
    """The longest prefix of the dotted `name` that is one of our modules."""
    while name:
        if name in modules:
            return name
        name = name.rpartition(".")[0]
    return None


def _with_parents(name: str, modules: dict[str, Path]) -> list[str]:
    """`name` and every package above it: importing a submodule runs its packages' ``__init__`` first."""
    out = []
    parts = name.split(".")
    for k in range(1, len(parts) + 1):
        prefix = ".".join(parts[:k])
        if prefix in modules:
            out.append(prefix)
    return out


def imports_of(module: str, path: Path, modules: dict[str, Path]) -> tuple[set[str], set[str]]:
    """(our modules `module` imports anywhere in its body, third-party top-level names it imports)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    is_package = path.name == "__init__.py"
    package = module if is_package else module.rpartition(".")[0]
    ours: set[str] = set()
    external: set[str] = set()
    for node in ast.walk(tree):
        names: list[str] = []
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")
                anchor = anchor[: len(anchor) - (node.level - 1)]
                base = ".".join([*anchor, base] if base else anchor)
            names = [base] + [f"{base}.{alias.name}" for alias in node.names]
        for name in names:
            found = _resolve(name, modules)
            if found is not None:
                ours.update(_with_parents(found, modules))
            elif name.split(".")[0] not in PACKAGES:
                external.add(name.split(".")[0])
    ours.discard(module)
    # A package's own __init__ is run before its submodules: that edge is not a dependency of theirs.
    ours = {m for m in ours if not module.startswith(m + ".")}
    return ours, external


def import_graph() -> tuple[dict[str, set[str]], dict[str, set[str]]]:
    modules = module_files()
    graph, external = {}, {}
    for module, path in modules.items():
        graph[module], external[module] = imports_of(module, path, modules)
    return graph, external


def find_cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []
    counter = 0

    def visit(v: str) -> None:
        nonlocal counter
        index[v] = low[v] = counter
        counter += 1
        stack.append(v)
        on_stack.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                out.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def reachable(graph: dict[str, set[str]], start: str) -> set[str]:
    seen = {start}
    todo = [start]
    while todo:
        for w in graph.get(todo.pop(), ()):
            if w not in seen:
                seen.add(w)
                todo.append(w)
    return seen


def test_no_import_cycles():
    graph, _ = import_graph()
    assert find_cycles(graph) == []


def test_no_module_over_the_line_limit():
    long = {
        m: n
        for m, p in module_files().items()
        if (n := len(p.read_text(encoding="utf-8").splitlines())) > MAX_LINES
    }
    assert long == {}


def test_fcl_only_in_planner_collision():
    _, external = import_graph()
    users = sorted(m for m, names in external.items() if "fcl" in names)
    assert users and all(m == FCL_HOME or m.startswith(FCL_HOME + ".") for m in users), users


def test_integrator_side_does_not_reach_fcl():
    graph, external = import_graph()
    for root in INTEGRATOR:
        assert root in graph, root
        for module in reachable(graph, root) | {m for m in graph if m.startswith(root + ".")}:
            for dep in reachable(graph, module):
                assert "fcl" not in external[dep], f"{module} reaches fcl through {dep}"


if __name__ == "__main__":
    graph, _ = import_graph()
    for cycle in find_cycles(graph):
        print("cycle:", " ".join(cycle))
    for m, p in module_files().items():
        n = len(p.read_text(encoding="utf-8").splitlines())
        if n > MAX_LINES:
            print("long:", m, n)
