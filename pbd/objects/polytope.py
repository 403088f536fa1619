"""A solid bounded by a closed triangle mesh whose triangles are grouped into labelled faces.

Base of the convex prism, the box, the convex hull and the mesh shapes: closest points are exact
(:func:`pbd.objects.triangles.closest_on_triangles`), the outward normal is that of the face the
closest point lies on, mass properties come from the mesh (uniform density).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pbd.objects.shape import ObjectShape
from pbd.objects.triangles import closest_on_triangles, mesh_mass_properties, sample_triangles, triangle_normals

__all__ = ["Polytope"]


@dataclass(eq=False, repr=False)
class Polytope(ObjectShape):
    """A closed triangle mesh with labelled faces (local frame).

    Attributes
    ----------
    vertices : ndarray, (V, 3) [m], local frame.
    faces : ndarray of int, (F, 3), outward (counter-clockwise seen from outside).
    face_of_triangle : ndarray of int, (F,)
        Index into ``face_names`` of each triangle.
    face_names : tuple of str
    """

    vertices: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 3)))
    faces: NDArray[np.int64] = field(default_factory=lambda: np.zeros((0, 3), dtype=np.int64))
    face_of_triangle: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    face_names: tuple[str, ...] = ()

    kind = "polytope"

    def __post_init__(self) -> None:
        super().__post_init__()
        self.vertices = np.asarray(self.vertices, dtype=np.float64).reshape(-1, 3)
        self.faces = np.asarray(self.faces, dtype=np.int64).reshape(-1, 3)
        if len(self.face_of_triangle) == 0:
            self.face_of_triangle = np.arange(len(self.faces))
            self.face_names = tuple(f"tri{k}" for k in range(len(self.faces)))
        self.face_of_triangle = np.asarray(self.face_of_triangle, dtype=np.int64)
        self._normals, self._areas = triangle_normals(self.vertices, self.faces)
        self._mass_props = mesh_mass_properties(self.vertices, self.faces)

    def _closest_local(self, p: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        q, tri, _ = closest_on_triangles(p, self.vertices, self.faces)
        return q, self._normals[tri]

    def closest_face(self, p: NDArray[np.float64]) -> list[str]:
        """Name of the face (``face_names``) nearest to each layout-frame point (K, 3)."""
        _, tri, _ = closest_on_triangles(self.to_local(np.asarray(p).reshape(-1, 3)), self.vertices, self.faces)
        return [self.face_names[int(self.face_of_triangle[t])] for t in tri]

    def _triangles_local(self) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
        return self.vertices, self.faces

    def _mass_properties_local(self) -> tuple[float, NDArray[np.float64], NDArray[np.float64]]:
        return self._mass_props

    def _sample_local(self, n: int, rng: np.random.Generator) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        return sample_triangles(self.vertices, self.faces, n, rng)

    def params(self) -> dict[str, Any]:
        """The shape's own parameters (JSON-ready), without pose and mass."""
        return {"vertices": self.vertices.tolist(), "faces": self.faces.tolist()}
