"""The object package sits below both halves: robot/ and targets/ no longer import each other, and
objects/, sensing/, synth/ are in no import cycle (lazy imports inside functions count: the AST is
read, not sys.modules)."""

from __future__ import annotations

import ast
from collections import defaultdict
from pathlib import Path

import pbd

ROOT = Path(pbd.__file__).parent


def package_imports() -> dict[str, set[str]]:
    """Package -> packages it imports (top-level modules of pbd count as their own package)."""
    edges: dict[str, set[str]] = defaultdict(set)
    for f in ROOT.rglob("*.py"):
        src = f.relative_to(ROOT).with_suffix("").parts[0]
        for node in ast.walk(ast.parse(f.read_text(encoding="utf-8"))):
            names = []
            if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("pbd."):
                names = [node.module]
            elif isinstance(node, ast.Import):
                names = [a.name for a in node.names if a.name.startswith("pbd.")]
            for name in names:
                dst = name.split(".")[1]
                if dst != src:
                    edges[src].add(dst)
    return edges


def test_objects_robot_targets_import_one_way() -> None:
    edges = package_imports()
    assert "targets" not in edges["robot"]  # the object's geometry is in objects/, not targets/
    # no simulator, no robot, no planner (_command_io: the CLI's input/output guard of `pbd object`)
    assert edges["objects"] <= {"errors", "sensing", "_io", "logs", "_command_io"}
    assert "objects" not in edges["sensing"]
    assert "robot" not in edges["objects"] and "objects" in edges["robot"] and "objects" in edges["targets"]
    # (execution <-> robot / targets / pipeline are issue 16's, outside this object package's concern)
    for pkg in ("objects", "sensing", "synth"):
        cyclic = sorted(p for p in edges[pkg] if pkg in edges.get(p, set()))
        assert not cyclic, f"{pkg} <-> {cyclic}"


def import_cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    """Every group of packages that import each other: the strongly connected components of more than one
    package (Tarjan's algorithm), each sorted, the groups in order. Every import between two packages of
    one group is on a cycle."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    groups: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in sorted(edges.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            group = []
            while True:
                w = stack.pop()
                group.append(w)
                if w == v:
                    break
            if len(group) > 1:
                groups.append(sorted(group))

    for v in sorted(set(edges) | {w for ws in edges.values() for w in ws}):
        if v not in index:
            visit(v)
    return sorted(groups)


def describe_cycles(edges: dict[str, set[str]]) -> list[str]:
    """One line per group of :func:`import_cycles`: its packages, the pairs that import each other, then the
    other imports inside the group (each on a longer cycle)."""
    lines = []
    for group in import_cycles(edges):
        inside = [(a, b) for a in group for b in sorted(edges.get(a, set()) & set(group))]
        both = [f"{a} <-> {b}" for a, b in inside if a < b and (b, a) in inside]
        one = [f"{a} -> {b}" for a, b in inside if (b, a) not in inside]
        lines.append(f"{{{', '.join(group)}}}: {', '.join(both + one)}")
    return lines


def test_import_cycles_are_found() -> None:
    """The cycle finder on a small graph: two groups, a chain and a self-contained package."""
    edges = {"a": {"b"}, "b": {"c"}, "c": {"a", "d"}, "d": set(), "e": {"f"}, "f": {"e"}}
    assert import_cycles(edges) == [["a", "b", "c"], ["e", "f"]]
    assert describe_cycles(edges) == ["{a, b, c}: a -> b, b -> c, c -> a", "{e, f}: e <-> f"]
    assert import_cycles({"a": {"b"}, "b": {"c"}}) == []


def test_no_import_cycle_between_packages() -> None:
    """Issue 16: the packages of pbd import one way (lazy imports inside functions count; top-level
    modules are their own package)."""
    cycles = describe_cycles(package_imports())
    assert cycles == [], "import cycles: " + "; ".join(cycles)
