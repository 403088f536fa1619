"""The convex hull of a set of points (the pads of an object no simpler shape explains).

:func:`convex_hull` builds a :class:`Polytope` of kind ``hull`` from points (K, 3): triangles of
scipy's Qhull, outward-oriented, coplanar triangles merged into one face ``facet{k}``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from pbd.errors import LayoutError
from pbd.objects.polytope import Polytope

__all__ = ["ConvexHullShape", "convex_hull"]


@dataclass(eq=False, repr=False)
class ConvexHullShape(Polytope):
    """A convex polytope given by its hull vertices (local frame)."""

    kind = "hull"

    def params(self) -> dict[str, Any]:
        """The shape's own parameters (JSON-ready), without pose and mass."""
        return {"vertices": self.vertices.tolist()}


def convex_hull(points: ArrayLike, *, name: str = "object", mass: float | None = None) -> ConvexHullShape:
    """Convex hull of points (K, 3) [m] (K >= 4, not all in one plane).

    Its local frame is the layout frame translated to the points' centroid.
    """
    from scipy.spatial import ConvexHull, QhullError

    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    centre = pts.mean(axis=0)
    local = pts - centre
    if len(pts) < 4 or np.linalg.svd(local, compute_uv=False)[-1] < 1e-4 * max(np.ptp(local), 1e-9):
        raise LayoutError(
            f"object {name!r}: its {len(pts)} points lie in (nearly) one plane; a solid cannot be inferred from them "
            "(give the layout an 'object' entry)"
        )
    try:
        hull = ConvexHull(local)
    except QhullError as exc:
        raise LayoutError(
            f"object {name!r}: the convex hull of its points failed: {str(exc).splitlines()[0]}"
        ) from None
    used = np.unique(hull.simplices)
    remap = -np.ones(len(local), dtype=np.int64)
    remap[used] = np.arange(len(used))
    verts = local[used]
    tris = remap[hull.simplices]
    eq = hull.equations  # (F, 4): n·x + c <= 0 inside
    a, b, c = verts[tris[:, 0]], verts[tris[:, 1]], verts[tris[:, 2]]
    flip = np.einsum("ij,ij->i", np.cross(b - a, c - a), eq[:, :3]) < 0
    tris[flip] = tris[flip][:, [0, 2, 1]]
    # merge coplanar triangles (same plane equation) into one labelled face
    labels = -np.ones(len(tris), dtype=np.int64)
    planes: list[np.ndarray] = []
    for t, e in enumerate(eq):
        for k, pl in enumerate(planes):
            if np.dot(pl[:3], e[:3]) > 1 - 1e-6 and abs(pl[3] - e[3]) < 1e-7:
                labels[t] = k
                break
        else:
            labels[t] = len(planes)
            planes.append(e)
    return ConvexHullShape(
        centre=centre,
        vertices=verts,
        faces=tris,
        face_of_triangle=labels,
        face_names=tuple(f"facet{k}" for k in range(len(planes))),
        mass=mass,
        name=name,
    )
