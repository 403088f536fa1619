"""The object's surface from its sensor layout alone (private: ``pbd.objects`` will replace it).

The planner (:mod:`pbd.targets.placement`, :mod:`pbd.targets.contact_selection`) needs only two
queries on the object's surface, object frame:

* ``closest_point(p) -> (point, outward normal)`` for points (..., 3) [m];
* ``sample_surface(n, rng) -> (points (n, 3), outward normals (n, 3))``.

Until the objects package lands, :class:`LayoutSurface` implements them for objects whose pads lie
on planar faces (the reference prism and its kin): the pads' outward normals are clustered into
faces (normals within 10° of each other), each face is the plane through its pads, bounded by the
rectangle of its pad centres (face frame) grown by the pad radius. A point's closest surface point
is the nearest of the faces' closest points (clamped into their rectangles).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pbd.errors import LayoutError
from pbd.sensing.layout import SensorLayout

__all__ = ["LayoutSurface"]


@dataclass(frozen=True, eq=False)
class LayoutSurface:
    """Planar faces through a layout's pads (object frame).

    Attributes
    ----------
    normals : ndarray (F, 3)
        Outward unit normal of each face.
    offsets : ndarray (F,) [m]
        ``n · x = offset`` on face f.
    axes_u, axes_v : ndarray (F, 3)
        In-plane unit axes of each face.
    origins : ndarray (F, 3) [m]
        A point of each face plane (its pads' centroid).
    lower, upper : ndarray (F, 2) [m]
        Face rectangle in (u, v) about ``origins``.
    pad_face : ndarray (N,) int
        Face of each pad of the layout.
    layout : SensorLayout
    pad_radius : float [m]
    """

    normals: NDArray[np.float64]
    offsets: NDArray[np.float64]
    axes_u: NDArray[np.float64]
    axes_v: NDArray[np.float64]
    origins: NDArray[np.float64]
    lower: NDArray[np.float64]
    upper: NDArray[np.float64]
    pad_face: NDArray[np.intp]
    layout: SensorLayout
    pad_radius: float

    @classmethod
    def from_layout(cls, layout: SensorLayout, *, angle_deg: float = 10.0) -> LayoutSurface:
        """Faces from the clustering of the pads' normals (greedy, within ``angle_deg``)."""
        pos = np.asarray(layout.positions, dtype=np.float64)
        nrm = np.asarray(layout.normals, dtype=np.float64)
        if len(pos) < 3:
            raise LayoutError(f"layout {layout.name!r}: {len(pos)} pads are too few to infer the object's surface")
        cos_tol = np.cos(np.radians(angle_deg))
        face = np.full(len(pos), -1, dtype=np.intp)
        centres: list[NDArray[np.float64]] = []
        for i in range(len(pos)):
            for f, c in enumerate(centres):
                if float(nrm[i] @ c) >= cos_tol:
                    face[i] = f
                    break
            else:
                face[i] = len(centres)
                centres.append(nrm[i])
        d = np.linalg.norm(pos[:, None] - pos[None], axis=-1)
        np.fill_diagonal(d, np.inf)
        spacing = float(np.median(d.min(axis=1)))
        diameter = float((layout.object or {}).get("pad_diameter", 0.45 * spacing))
        pad_radius = 0.5 * diameter
        n_f = len(centres)
        normals, offsets = np.zeros((n_f, 3)), np.zeros(n_f)
        au, av, origins = np.zeros((n_f, 3)), np.zeros((n_f, 3)), np.zeros((n_f, 3))
        lower, upper = np.zeros((n_f, 2)), np.zeros((n_f, 2))
        for f in range(n_f):
            idx = np.flatnonzero(face == f)
            n = nrm[idx].mean(axis=0)
            n /= np.linalg.norm(n)
            o = pos[idx].mean(axis=0)
            rel = pos[idx] - o
            rel_plane = rel - np.outer(rel @ n, n)
            if len(idx) >= 2 and np.linalg.norm(rel_plane) > 1e-9:
                _, _, vt = np.linalg.svd(rel_plane, full_matrices=False)
                u = vt[0] - (vt[0] @ n) * n
            else:
                u = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
            u /= np.linalg.norm(u)
            v = np.cross(n, u)
            uv = np.stack([rel @ u, rel @ v], axis=1)
            normals[f], offsets[f], au[f], av[f], origins[f] = n, float(np.median(pos[idx] @ n)), u, v, o
            origins[f] = o + (offsets[f] - o @ n) * n
            lower[f] = uv.min(axis=0) - pad_radius
            upper[f] = uv.max(axis=0) + pad_radius
        return cls(normals, offsets, au, av, origins, lower, upper, face, layout, pad_radius)

    @property
    def n_faces(self) -> int:
        return len(self.offsets)

    def _face_points(self, p: NDArray[np.float64]) -> NDArray[np.float64]:
        """Closest point of every face rectangle to each point: (K, F, 3)."""
        rel = p[:, None, :] - self.origins[None]  # (K, F, 3)
        u = np.clip(np.einsum("kfj,fj->kf", rel, self.axes_u), self.lower[:, 0], self.upper[:, 0])
        v = np.clip(np.einsum("kfj,fj->kf", rel, self.axes_v), self.lower[:, 1], self.upper[:, 1])
        return self.origins[None] + u[..., None] * self.axes_u[None] + v[..., None] * self.axes_v[None]

    def closest_point(self, p: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Closest surface point and its outward unit normal, for points (..., 3) [m] (object frame)."""
        arr = np.asarray(p, dtype=np.float64)
        flat = arr.reshape(-1, 3)
        cand = self._face_points(flat)
        dist = np.linalg.norm(cand - flat[:, None], axis=-1)
        best = np.argmin(dist, axis=1)
        pts = cand[np.arange(len(flat)), best]
        return pts.reshape(arr.shape), self.normals[best].reshape(arr.shape)

    def face_of(self, points: ArrayLike) -> NDArray[np.intp]:
        """Face index (...,) of surface points (the nearest face rectangle)."""
        arr = np.asarray(points, dtype=np.float64)
        flat = arr.reshape(-1, 3)
        dist = np.linalg.norm(self._face_points(flat) - flat[:, None], axis=-1)
        return np.argmin(dist, axis=1).reshape(arr.shape[:-1])

    def sample_surface(self, n: int, rng: np.random.Generator) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``n`` points uniformly on the faces (by area) and their outward normals."""
        area = np.prod(self.upper - self.lower, axis=1)
        f = rng.choice(self.n_faces, size=n, p=area / area.sum())
        t = rng.uniform(size=(n, 2))
        uv = self.lower[f] + t * (self.upper[f] - self.lower[f])
        pts = self.origins[f] + uv[:, :1] * self.axes_u[f] + uv[:, 1:] * self.axes_v[f]
        return pts, self.normals[f].copy()

    def grid(self, spacing: float) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.intp]]:
        """Regular points on every face rectangle, ``spacing`` [m] apart (edges kept a pad radius
        inside): points (K, 3), outward normals (K, 3), face (K,). Deterministic."""
        pts, nrm, fac = [], [], []
        for f in range(self.n_faces):
            lo, hi = self.lower[f] + self.pad_radius, self.upper[f] - self.pad_radius
            nu = max(1, int(np.floor((hi[0] - lo[0]) / spacing)) + 1)
            nv = max(1, int(np.floor((hi[1] - lo[1]) / spacing)) + 1)
            us = np.linspace(lo[0], hi[0], nu) if nu > 1 else np.array([0.5 * (lo[0] + hi[0])])
            vs = np.linspace(lo[1], hi[1], nv) if nv > 1 else np.array([0.5 * (lo[1] + hi[1])])
            uu, vv = np.meshgrid(us, vs, indexing="ij")
            p = self.origins[f] + uu.reshape(-1, 1) * self.axes_u[f] + vv.reshape(-1, 1) * self.axes_v[f]
            pts.append(p)
            nrm.append(np.repeat(self.normals[f][None], len(p), axis=0))
            fac.append(np.full(len(p), f, dtype=np.intp))
        return np.concatenate(pts), np.concatenate(nrm), np.concatenate(fac)

    def nearest_pad(self, point: ArrayLike) -> str | None:
        """Name of the pad whose disc contains ``point`` (3,) (within the pad radius), else None."""
        pos = np.asarray(self.layout.positions, dtype=np.float64)
        d = np.linalg.norm(pos - np.asarray(point, dtype=np.float64), axis=1)
        i = int(np.argmin(d))
        return self.layout.names[i] if d[i] <= self.pad_radius else None

    def describe(self, point: ArrayLike) -> str:
        """'face f (u, v) mm' or the pad's name, for reports."""
        pad = self.nearest_pad(point)
        f = int(self.face_of(np.asarray(point, dtype=np.float64)[None])[0])
        rel = np.asarray(point, dtype=np.float64) - self.origins[f]
        loc = f"face {f} at (u {rel @ self.axes_u[f] * 1e3:+.1f}, v {rel @ self.axes_v[f] * 1e3:+.1f}) mm"
        return f"{loc} (pad {pad})" if pad else loc
