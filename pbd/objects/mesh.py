"""An object given as a triangle mesh (STL or OBJ file, or inline vertices and faces).

The mesh must be closed and outward-oriented for its mass properties (a mesh that is not gets
them from its convex hull, which is also what MuJoCo collides with). Files are read with
trimesh (a dependency); a path in a layout's ``object`` is relative to the layout file.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from pbd.errors import LayoutError
from pbd.objects.polytope import Polytope
from pbd.sensing.mesh_file import MESH_SUFFIXES, read_mesh

__all__ = ["MESH_SUFFIXES", "MeshShape", "read_mesh"]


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
        """The shape's own parameters (JSON-ready), without pose and mass."""
        d: dict[str, Any] = {"vertices": self.vertices.tolist(), "faces": self.faces.tolist()}
        if self.file is not None:
            d["file"] = self.file
        return d
