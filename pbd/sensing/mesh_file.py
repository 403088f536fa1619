"""Mesh files (STL, OBJ) of instrumented objects, read when a layout file names one.

A layout's ``object = {"kind": "mesh", "file": "cup.stl", "scale": 0.001}`` names a file relative
to the layout file; :meth:`pbd.sensing.SensorLayout.load_json` reads it once with
:func:`embed_mesh`, so the layout (and a demo log that carries it) holds the mesh inline.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pbd.errors import LayoutError

__all__ = ["MESH_SUFFIXES", "embed_mesh", "read_mesh"]

MESH_SUFFIXES = (".stl", ".obj")


def read_mesh(path: str | os.PathLike[str], *, scale: float = 1.0) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Vertices (V, 3) [m] (file units x ``scale``) and faces (F, 3) of an STL or OBJ file."""
    p = Path(path)
    if p.suffix.lower() not in MESH_SUFFIXES:
        raise LayoutError(f"{p}: mesh files must be {' or '.join(MESH_SUFFIXES)}, got {p.suffix!r}")
    if not p.is_file():
        raise LayoutError(f"{p}: mesh file not found (a relative path is relative to the layout file)")
    import trimesh

    try:
        mesh = trimesh.load(p, force="mesh", process=True)
    except Exception as exc:  # trimesh raises many kinds
        raise LayoutError(f"{p}: cannot read the mesh: {exc}") from None
    v = np.asarray(getattr(mesh, "vertices", np.zeros((0, 3))), dtype=np.float64) * float(scale)
    f = np.asarray(getattr(mesh, "faces", np.zeros((0, 3))), dtype=np.int64)
    if len(f) < 4 or not np.all(np.isfinite(v)):
        raise LayoutError(f"{p}: the mesh has {len(f)} triangles (finite vertices needed, >= 4 triangles)")
    return v, f


def embed_mesh(obj: dict[str, Any], base_dir: Path, where: str) -> dict[str, Any]:
    """A copy of a ``mesh`` object entry with the file's vertices and faces inline (path relative to ``base_dir``)."""
    if obj.get("kind") != "mesh" or "vertices" in obj or "file" not in obj:
        return obj
    path = Path(str(obj["file"]))
    if not path.is_absolute():
        path = base_dir / path
    try:
        scale = float(obj.get("scale", 1.0))
    except (TypeError, ValueError):
        scale = float("nan")
    if not (math.isfinite(scale) and scale > 0):
        raise LayoutError(f"{where}: object mesh scale must be a positive number, got {obj.get('scale')!r}")
    try:
        v, f = read_mesh(path, scale=scale)
    except LayoutError as exc:
        raise LayoutError(f"{where}: object mesh: {exc}") from None
    return {**obj, "vertices": v.tolist(), "faces": f.tolist(), "scale": 1.0, "file_scale": scale}
