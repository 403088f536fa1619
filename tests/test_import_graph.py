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
