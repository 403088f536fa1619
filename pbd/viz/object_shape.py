"""The instrumented object of a demo, drawn under its sensors (``sensors/object``).

* A layout whose ``object`` is a ``hexagonal_prism`` (Matsuo's device, axis z, faces normal to the
  pads as :func:`pbd.sensing.matsuo_prism` and the MuJoCo replica place them): that prism, from its
  ``circumradius`` and ``height`` [m].
* Any other layout with sensors spread in 3-D (another object): the convex hull of the sensor
  positions, a stand-in for a surface the layout does not describe.
* Sensors on a plane (a glove's flat map, a pressure mat): nothing.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pbd.sensing import SensorLayout

__all__ = ["log_object_shape", "object_mesh", "outward_hull", "vertex_normals"]

OBJECT_COLOR = (200, 170, 90, 110)
"""RGBA of the drawn object (translucent, the sensors show through)."""


def vertex_normals(v: NDArray[np.float64], f: NDArray[np.int32]) -> NDArray[np.float64]:
    """Area-weighted unit vertex normals (V, 3) of triangles ``f`` (F, 3) over vertices ``v`` (V, 3)."""
    fn = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])  # length = 2 x area
    n = np.zeros_like(v)
    for k in range(3):
        np.add.at(n, f[:, k], fn)
    return n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)


def outward_hull(points: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.int32]] | None:
    """Convex hull (vertices, triangles wound outward) of points (P, 3); None if they span no volume."""
    from scipy.spatial import ConvexHull, QhullError

    p = np.asarray(points, dtype=np.float64)
    if p.shape[0] < 4:
        return None
    try:
        hull = ConvexHull(p)
    except QhullError:
        return None
    if hull.volume <= 1e-12:
        return None
    used = np.unique(hull.simplices)
    remap = np.full(p.shape[0], -1)
    remap[used] = np.arange(used.size)
    v = p[used]
    f = remap[hull.simplices].astype(np.int32)
    centre = v.mean(axis=0)
    normal = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    inward = np.einsum("ij,ij->i", normal, v[f].mean(axis=1) - centre) < 0
    f[inward] = f[inward][:, ::-1]
    return v, f


def object_mesh(layout: SensorLayout) -> tuple[NDArray[np.float64], NDArray[np.int32]] | None:
    """Vertices (V, 3) [m] and outward triangles (F, 3) of the object to draw, or None (module docstring)."""
    obj = layout.object or {}
    if obj.get("kind") == "hexagonal_prism" and np.allclose(obj.get("axis", [0, 0, 1]), [0, 0, 1]):
        r, h = float(obj["circumradius"]), float(obj["height"])
        ring = [
            (r * math.cos(math.pi / 3 * k + math.pi / 6), r * math.sin(math.pi / 3 * k + math.pi / 6)) for k in range(6)
        ]
        corners = np.array([(x, y, z) for z in (-h / 2, h / 2) for x, y in ring])
        return outward_hull(corners)
    return outward_hull(layout.positions)


def log_object_shape(rec: Any, rr: Any, entity: str, layout: SensorLayout) -> int:
    """Log the object's mesh on ``entity`` (static); return its number of triangles (0 if none)."""
    mesh = object_mesh(layout)
    if mesh is None:
        return 0
    v, f = mesh
    rec.log(
        entity,
        rr.Mesh3D(
            vertex_positions=v, triangle_indices=f, vertex_normals=vertex_normals(v, f), albedo_factor=OBJECT_COLOR
        ),
        static=True,
    )
    return int(f.shape[0])
