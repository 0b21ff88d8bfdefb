"""No import cycle between the modules of src/gaitopt (issue 13: the layers import one way, down).

What counts as an edge A -> B (A imports B), read from the source with `ast`, not by importing:

- every `import` statement anywhere in A, inside functions and methods too (an import deferred
  into a function still ties A to B: neither can be understood, tested or moved without the other);
  only imports under `if TYPE_CHECKING:` are left out, since they never run;
- relative imports are resolved against A's package; `from pkg import name` is an edge to the
  module `pkg.name` when that is a module, else to `pkg` itself (a name defined or re-exported by
  pkg's `__init__`, which then runs);
- importing `a.b.c` also runs the `__init__` of `a` and `a.b`: edges to those packages too, except
  to packages that contain A. Python initialises a module's own parent packages before the module,
  so that implicit import never re-enters them.

A package's `__init__` importing its own submodules (the re-export pattern) is an ordinary edge
down, and with the rule above it closes no circle by itself. It does when a module explicitly
imports a name from a package `__init__` that (directly or not) imports that module back.

A real cycle is then a strongly connected component of this graph with more than one module: each
of its modules needs the others, and at module level whether it loads at all depends on which one
is imported first. The test fails and prints, for every
module on a circle, the shortest circle through it.
"""

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"
PACKAGE = "gaitopt"


def module_names(src: Path = SRC, package: str = PACKAGE) -> dict[str, Path]:
    """Dotted module name -> file, for every .py file of the package (a package is its __init__)."""
    out = {}
    for path in sorted((src / package).rglob("*.py")):
        parts = list(path.relative_to(src).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = path
    return out


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _imports(tree: ast.AST):
    """Every Import / ImportFrom node that can run (skips `if TYPE_CHECKING:` bodies)."""
    stack = [tree]
    while stack:
        node = stack.pop()
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            yield node
        children = list(ast.iter_child_nodes(node))
        if isinstance(node, ast.If) and _is_type_checking(node.test):
            children = node.orelse  # the body never runs
        stack.extend(children)


def _ancestors(name: str) -> list[str]:
    parts = name.split(".")
    return [".".join(parts[:k]) for k in range(1, len(parts))]


def import_graph(modules: dict[str, Path]) -> dict[str, set[str]]:
    """Module -> modules of the package it imports (see the module docstring for the rules)."""
    graph: dict[str, set[str]] = {name: set() for name in modules}
    for name, path in modules.items():
        is_package = path.name == "__init__.py"
        here = name if is_package else name.rpartition(".")[0]
        targets = []
        for node in _imports(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                targets += [alias.name for alias in node.names]
                continue
            if node.level:
                base = here.split(".")
                base = base[: len(base) - (node.level - 1)]
                pkg = ".".join(base + ([node.module] if node.module else []))
            else:
                pkg = node.module or ""
            for alias in node.names:
                sub = f"{pkg}.{alias.name}"
                targets.append(sub if sub in modules else pkg)
        own = set(_ancestors(name))
        for target in targets:
            if target in modules:
                graph[name].add(target)
            graph[name].update(a for a in _ancestors(target) if a in modules and a not in own)
        graph[name].discard(name)  # a package's __init__ naming itself: no second module involved
    return graph


def strongly_connected(graph: dict[str, set[str]]) -> list[list[str]]:
    """Tarjan's strongly connected components, iteratively (no recursion limit)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    on_stack: set[str] = set()
    stack: list[str] = []
    out: list[list[str]] = []
    counter = 0
    for root in sorted(graph):
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on_stack.add(root)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is not None:
                if child not in index:
                    index[child] = low[child] = counter
                    counter += 1
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(sorted(graph[child]))))
                elif child in on_stack:
                    low[node] = min(low[node], index[child])
                continue
            work.pop()
            if work:
                parent = work[-1][0]
                low[parent] = min(low[parent], low[node])
            if low[node] == index[node]:
                component = []
                while True:
                    member = stack.pop()
                    on_stack.discard(member)
                    component.append(member)
                    if member == node:
                        break
                out.append(sorted(component))
    return out


def shortest_cycle(graph: dict[str, set[str]], start: str, inside: set[str]) -> list[str]:
    """A shortest circle from `start` back to itself through the modules `inside` (breadth first)."""
    previous: dict[str, str | None] = {start: None}
    frontier = [start]
    while frontier:
        following = []
        for node in frontier:
            for child in sorted(graph[node] & inside):
                if child == start:
                    path = [node]
                    while previous[path[-1]] is not None:
                        path.append(previous[path[-1]])
                    return [*reversed(path), start]
                if child not in previous:
                    previous[child] = node
                    following.append(child)
        frontier = following
    raise AssertionError(f"no circle through {start}")


def import_cycles(src: Path = SRC, package: str = PACKAGE) -> list[list[str]]:
    """The shortest circle through each module that is on one, without repeats (rotated to start at
    its smallest name), for every strongly connected component of the import graph."""
    graph = import_graph(module_names(src, package))
    cycles = []
    for component in strongly_connected(graph):
        if len(component) < 2:
            continue
        for start in component:
            circle = shortest_cycle(graph, start, set(component))[:-1]
            k = circle.index(min(circle))
            circle = circle[k:] + circle[:k] + [circle[k]]
            if circle not in cycles:
                cycles.append(circle)
    return sorted(cycles, key=lambda c: (len(c), c))


def test_the_cycle_finder_finds_what_it_should(tmp_path):
    """On a toy package with known edges: a circle through a function-level import, a re-export
    that is no circle, an upward `from pkg import name` that is one, and a TYPE_CHECKING import."""
    files = {
        "toy/__init__.py": "from .a import f\n",  # re-export: down, no circle
        "toy/a.py": "from . import b\ndef f():\n    return b\n",
        "toy/b.py": "def g():\n    from .a import f\n    return f\n",  # a <-> b, the import inside a function
        "toy/sub/__init__.py": "from .c import VALUE\n",
        "toy/sub/c.py": "from typing import TYPE_CHECKING\nVALUE = 1\nif TYPE_CHECKING:\n    from ..d import D\n",
        "toy/d.py": "from .sub import VALUE\nD = VALUE\n",  # d -> toy.sub -> c; c -> d only for typing
        "toy/e.py": "from . import x\n",  # `from toy import x`, x a name of toy/__init__: e -> toy
        "toy/x.py": "",
    }
    for rel, text in files.items():
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / rel).write_text(text)
    graph = import_graph(module_names(tmp_path, "toy"))
    assert graph["toy"] == {"toy.a"}
    assert graph["toy.b"] == {"toy.a"} and graph["toy.a"] == {"toy.b"}
    assert graph["toy.d"] == {"toy.sub"} and graph["toy.sub.c"] == set()
    assert graph["toy.e"] == {"toy.x"}
    assert import_cycles(tmp_path, "toy") == [["toy.a", "toy.b", "toy.a"]]
    # An upward import of a name the package's __init__ defines, which the __init__ imports back.
    (tmp_path / "toy/__init__.py").write_text("VERSION = 1\nfrom .a import f\nfrom .e import E\n")
    (tmp_path / "toy/e.py").write_text("from . import VERSION\nE = VERSION\n")
    cycles = import_cycles(tmp_path, "toy")
    assert ["toy", "toy.e", "toy"] in cycles and ["toy.a", "toy.b", "toy.a"] in cycles


def test_no_import_cycle_between_modules():
    cycles = import_cycles()
    assert not cycles, "import cycles:\n" + "\n".join("  " + " -> ".join(c) for c in cycles)


def package_graph(graph: dict[str, set[str]], package: str = PACKAGE) -> dict[str, set[str]]:
    """The module graph with each sub-package of `package` (and each top-level module) drawn as one
    node; the package's own __init__, which hands names on from every layer, is left out."""
    def layer(name: str) -> str:
        return ".".join(name.split(".")[:2])

    out: dict[str, set[str]] = {}
    for name, targets in graph.items():
        if name == package:
            continue
        out.setdefault(layer(name), set()).update(layer(t) for t in targets if t != package and layer(t) != layer(name))
    return out


def test_the_package_graph_sees_a_circle_no_module_closes(tmp_path):
    """p.a imports q.b and q.c imports p.d: no module is on a circle, the packages p and q are."""
    files = {"toy/__init__.py": "", "toy/p/__init__.py": "", "toy/q/__init__.py": "",
             "toy/p/a.py": "from ..q import b\n", "toy/q/b.py": "", "toy/q/c.py": "from ..p import d\n",
             "toy/p/d.py": "", "toy/top.py": "from .p import a\n"}
    for rel, text in files.items():
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / rel).write_text(text)
    graph = import_graph(module_names(tmp_path, "toy"))
    assert import_cycles(tmp_path, "toy") == []
    layers = package_graph(graph, "toy")
    assert layers["toy.top"] == {"toy.p"}
    assert [c for c in strongly_connected(layers) if len(c) > 1] == [["toy.p", "toy.q"]]


def test_no_import_cycle_between_packages():
    """The layers (gait, zmp, simulation, problem, ...) import one way: no sub-package imports a
    sub-package that imports it back, through any of their modules."""
    layers = package_graph(import_graph(module_names()))
    circles = [c for c in strongly_connected(layers) if len(c) > 1]
    assert not circles, "packages that import each other: " + "; ".join(" <-> ".join(c) for c in circles)
