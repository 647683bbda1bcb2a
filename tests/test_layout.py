"""The package's shape: no module imports another that imports it back (directly or round a
longer circle), lazy imports inside functions included."""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "wbqp"


def import_graph() -> dict[str, set[str]]:
    """Module -> the package's modules it imports (``from .x import y``, at any depth of the
    file), the package's ``__init__`` files left out (they only re-export)."""
    mods: dict[str, Path] = {}
    for path in PACKAGE.rglob("*.py"):
        parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
        mods[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    graph: dict[str, set[str]] = {}
    for name, path in mods.items():
        if path.name == "__init__.py":
            continue
        package = name.rsplit(".", 1)[0]
        out: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
                for t in [target, *(f"{target}.{a.name}" for a in node.names)]:
                    if t in mods and t != name and mods[t].name != "__init__.py":
                        out.add(t)
        graph[name] = out
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                found.append(sorted(comp))

    for v in graph:
        if v not in index:
            visit(v)
    return found


def test_the_package_has_no_import_cycles():
    graph = import_graph()
    assert len(graph) >= 30  # (the walk found the package's modules)
    assert "wbqp.cascade" in graph["wbqp.warmup"]  # (and sees imports inside functions)
    assert cycles(graph) == []


def test_the_cycle_check_finds_a_cycle():
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_the_workspace_fields_are_distinct():
    """Every float field of the fused tick's workspace has its own index, 0 .. N_FLOAT_FIELDS-1;
    the integer header's slots, the integer arrays' offset slots and the task table's columns
    each have their own index too (wbqp._kernels defines them all in one place)."""
    from wbqp import _kernels as k

    names = vars(k)
    floats = sorted(v for n, v in names.items() if n.startswith("F_"))
    assert floats == list(range(k.N_FLOAT_FIELDS))
    ints = sorted(v for n, v in names.items() if n.startswith("I_"))
    assert len(ints) == len(set(ints)) == 26 and max(ints) < k.N_INT_HEADER
    cols = sorted(v for n, v in names.items() if n.startswith("T_"))
    assert cols == list(range(k.TASK_COLS))
