"""An object given as a triangle mesh (STL or OBJ file, or inline vertices and faces).

The mesh must be closed and outward-oriented for its mass properties (a mesh that is not gets
them from its convex hull, which is also what MuJoCo collides with). Files are read with
trimesh (a dependency); a path in a layout's ``object`` is relative to the layout file.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pbd.errors import LayoutError
from pbd.objects.polytope import Polytope

__all__ = ["MESH_SUFFIXES", "MeshShape", "read_mesh"]

MESH_SUFFIXES = (".stl", ".obj")


@dataclass(eq=False, repr=False)
class MeshShape(Polytope):
    """A triangle mesh (local frame = layout frame); ``file`` the path it was read from, if any."""

    file: str | None = None

    kind = "mesh"

    def __post_init__(self) -> None:
        super().__post_init__()
        if len(self.faces) < 4:
            raise LayoutError(f"mesh object {self.name!r}: needs >= 4 triangles, got {len(self.faces)}")
        if not self._mass_props[0] > 0:  # open or inward mesh: the hull's mass properties
            from pbd.objects.hull import convex_hull

            hull = convex_hull(self.vertices)
            vol, com, inertia = hull._mass_properties_local()
            self._mass_props = (vol, com + hull.centre, inertia)

    def params(self) -> dict[str, Any]:
        d: dict[str, Any] = {"vertices": self.vertices.tolist(), "faces": self.faces.tolist()}
        if self.file is not None:
            d["file"] = self.file
        return d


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
