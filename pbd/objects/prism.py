"""A right prism over a convex polygon (any number of faces, any size); regular n-gons in one call.

Local frame: axis z through the polygon's origin, the solid between z = ±height/2. Side face k
is the polygon edge from vertex k to vertex k+1 (counter-clockwise), named ``face{k}``; the end
caps are ``bottom`` (z = -height/2) and ``top``. A regular prism (:meth:`ConvexPrism.regular`) has
face k's outward normal at azimuth ``phase + 2πk/n`` and the apothem ``a`` (axis-to-face
distance), so Matsuo's device is ``ConvexPrism.regular(6, 0.02165, 0.2)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pbd.errors import LayoutError
from pbd.objects.polytope import Polytope

__all__ = ["ConvexPrism", "polygon_from_lines", "regular_polygon"]


def regular_polygon(n: int, apothem: float, phase: float = 0.0) -> NDArray[np.float64]:
    """Vertices (n, 2) [m] of a regular n-gon whose edge k has outward normal at ``phase + 2πk/n``."""
    r = apothem / math.cos(math.pi / n)
    th = phase + 2.0 * math.pi * (np.arange(n) - 0.5) / n
    return np.column_stack([r * np.cos(th), r * np.sin(th)])


def polygon_from_lines(normals: ArrayLike, offsets: ArrayLike) -> NDArray[np.float64]:
    """Vertices (k, 2) of the convex polygon {x : n_k·x <= d_k}, edge k on line k.

    The lines are sorted by the azimuth of their normals; a LayoutError if a line is redundant
    (its edge would have no length) or the polygon is unbounded.
    """
    nrm = np.asarray(normals, dtype=np.float64).reshape(-1, 2)
    d = np.asarray(offsets, dtype=np.float64).reshape(-1)
    k = len(d)
    order = np.argsort(np.arctan2(nrm[:, 1], nrm[:, 0]))
    nrm, d = nrm[order], d[order]
    ang = np.arctan2(nrm[:, 1], nrm[:, 0])
    gaps = np.diff(np.concatenate([ang, [ang[0] + 2 * math.pi]]))
    if k < 3 or np.max(gaps) >= math.pi - 1e-9:
        raise LayoutError("the faces' normals do not enclose the axis: not a closed convex prism")
    verts = []
    for i in range(k):  # vertex between line i-1 and line i
        a = np.array([nrm[i - 1], nrm[i]])
        verts.append(np.linalg.solve(a, [d[i - 1], d[i]]))
    v = np.array(verts)
    # edge i runs from vertex i to vertex i+1; it must go counter-clockwise with positive length
    edges = np.roll(v, -1, axis=0) - v
    tangents = np.column_stack([-nrm[:, 1], nrm[:, 0]])
    if np.any(np.einsum("ij,ij->i", edges, tangents) <= 1e-6):
        raise LayoutError("a face of the prism has no extent (its plane lies outside the others)")
    return v


@dataclass(eq=False, repr=False)
class ConvexPrism(Polytope):
    """Right prism of height ``height`` [m] over a convex, counter-clockwise ``polygon`` (P, 2) [m]."""

    polygon: NDArray[np.float64] = field(default_factory=lambda: regular_polygon(6, 0.02165))
    height: float = 0.2

    kind = "prism"

    def __post_init__(self) -> None:
        poly = np.asarray(self.polygon, dtype=np.float64).reshape(-1, 2)
        if len(poly) < 3 or not np.all(np.isfinite(poly)):
            raise LayoutError(f"prism {self.name!r}: polygon needs >= 3 finite vertices, got {len(poly)}")
        edges = np.roll(poly, -1, axis=0) - poly
        nxt = np.roll(edges, -1, axis=0)
        if np.any(edges[:, 0] * nxt[:, 1] - edges[:, 1] * nxt[:, 0] <= 0):
            raise LayoutError(f"prism {self.name!r}: polygon must be convex and counter-clockwise")
        if not (math.isfinite(self.height) and self.height > 0):
            raise LayoutError(f"prism {self.name!r}: height must be a positive number [m], got {self.height!r}")
        self.polygon = poly
        p = len(poly)
        h = 0.5 * self.height
        verts = np.vstack([np.column_stack([poly, np.full(p, -h)]), np.column_stack([poly, np.full(p, h)])])
        tris, owner = [], []
        for k in range(p):  # side face k: bottom k, bottom k+1, top k+1, top k
            b0, b1, t0, t1 = k, (k + 1) % p, p + k, p + (k + 1) % p
            tris += [[b0, b1, t1], [b0, t1, t0]]
            owner += [k, k]
        for k in range(1, p - 1):  # caps as fans
            tris.append([0, k + 1, k])
            owner.append(p)
            tris.append([p, p + k, p + k + 1])
            owner.append(p + 1)
        self.vertices = verts
        self.faces = np.array(tris, dtype=np.int64)
        self.face_of_triangle = np.array(owner, dtype=np.int64)
        self.face_names = (*(f"face{k}" for k in range(p)), "bottom", "top")
        super().__post_init__()

    @classmethod
    def regular(cls, n_faces: int, apothem: float, height: float, *, phase: float = 0.0, **kw: Any) -> ConvexPrism:
        """A regular n-gon prism (n >= 3): face k's outward normal at azimuth ``phase + 2πk/n``."""
        if int(n_faces) != n_faces or n_faces < 3:
            raise LayoutError(f"prism: n_faces must be an integer >= 3, got {n_faces!r}")
        if not (math.isfinite(apothem) and apothem > 0):
            raise LayoutError(f"prism: apothem must be a positive number [m], got {apothem!r}")
        return cls(polygon=regular_polygon(int(n_faces), apothem, phase), height=height, **kw)

    @property
    def n_faces(self) -> int:
        """Number of side faces."""
        return len(self.polygon)

    @property
    def face_normals(self) -> NDArray[np.float64]:
        """Outward normals (n, 3) of the side faces, local frame."""
        e = np.roll(self.polygon, -1, axis=0) - self.polygon
        n = np.column_stack([e[:, 1], -e[:, 0], np.zeros(len(e))])
        return n / np.linalg.norm(n, axis=1, keepdims=True)

    @property
    def face_azimuths(self) -> NDArray[np.float64]:
        """Azimuth (n,) [rad] of each side face's outward normal about the local z."""
        n = self.face_normals
        return np.arctan2(n[:, 1], n[:, 0])

    @property
    def apothems(self) -> NDArray[np.float64]:
        """Distance (n,) [m] from the axis to each side face."""
        return np.einsum("ij,ij->i", self.face_normals[:, :2], self.polygon)

    def is_regular(self, tol: float = 1e-6) -> bool:
        """Equal apothems and equally spaced face normals."""
        az = np.unwrap(self.face_azimuths)
        step = np.diff(np.concatenate([az, [az[0] + 2 * math.pi]]))
        return bool(np.ptp(self.apothems) < tol and np.ptp(step) < 1e-6)

    def params(self) -> dict[str, Any]:
        """The shape's own parameters (JSON-ready), without pose and mass."""
        if self.is_regular():
            return {
                "n_faces": self.n_faces,
                "apothem": float(self.apothems.mean()),
                "height": self.height,
                "phase": float(self.face_azimuths[0]),
            }
        return {"polygon": self.polygon.tolist(), "height": self.height}
