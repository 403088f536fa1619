"""Triangle-mesh geometry shared by the polytope and mesh shapes (numpy, vectorised).

* :func:`closest_on_triangles`: exact closest point of each query point on a set of triangles
  (Ericson, *Real-Time Collision Detection*, 5.1.5, the Voronoi-region test), (K, F) work;
* :func:`mesh_mass_properties`: volume, centre of mass and inertia of a closed, outward-oriented
  triangle mesh from signed tetrahedra (exact for uniform density);
* :func:`sample_triangles`: uniform area sampling.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["chunk_size", "closest_on_triangles", "mesh_mass_properties", "sample_triangles", "triangle_normals"]


def triangle_normals(v: NDArray[np.float64], f: NDArray[np.int64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Unit normals (F, 3) (right-hand rule) and areas (F,) [m^2] of triangles ``v[f]``."""
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    cr = np.cross(b - a, c - a)
    norm = np.linalg.norm(cr, axis=1)
    return cr / np.maximum(norm, 1e-300)[:, None], 0.5 * norm


def chunk_size(n_triangles: int, budget: int = 400_000) -> int:
    """Query points per chunk so that a (chunk, F, 3) work array stays near ``budget`` elements."""
    return max(1, budget // max(1, 3 * n_triangles))


def closest_on_triangles(
    p: NDArray[np.float64], v: NDArray[np.float64], f: NDArray[np.int64], chunk: int | None = None
) -> tuple[NDArray[np.float64], NDArray[np.intp], NDArray[np.float64]]:
    """Closest point on the triangles to each point.

    Parameters
    ----------
    p : (K, 3) query points; v : (V, 3) vertices; f : (F, 3) triangle vertex indices.

    Returns
    -------
    points : (K, 3) closest points; face : (K,) triangle index; dist : (K,) distance [m].
    """
    if len(f) > _TREE_ABOVE and chunk is None:
        return _closest_with_tree(p, v, f)
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    ab, ac = b - a, c - a
    out_q = np.empty((len(p), 3))
    out_f = np.empty(len(p), dtype=np.intp)
    out_d = np.empty(len(p))
    chunk = chunk or chunk_size(len(f))
    for s in range(0, len(p), chunk):
        q = _closest_chunk(p[s : s + chunk], a, b, c, ab, ac)  # (k, F, 3)
        d2 = np.sum((q - p[s : s + chunk, None, :]) ** 2, axis=2)
        j = np.argmin(d2, axis=1)
        rows = np.arange(len(j))
        out_q[s : s + chunk] = q[rows, j]
        out_f[s : s + chunk] = j
        out_d[s : s + chunk] = np.sqrt(d2[rows, j])
    return out_q, out_f, out_d


_TREE_ABOVE = 2000
"""Meshes with more triangles prefilter the candidates of each point with k-d trees."""


def _closest_with_tree(
    p: NDArray[np.float64], v: NDArray[np.float64], f: NDArray[np.int64]
) -> tuple[NDArray[np.float64], NDArray[np.intp], NDArray[np.float64]]:
    """Exact closest points on a large mesh.

    The nearest vertex bounds the distance from above, so only triangles whose bounding sphere comes
    that near can hold the closest point.
    """
    from scipy.spatial import cKDTree

    tri = v[f]  # (F, 3, 3)
    centre = tri.mean(axis=1)
    radius = np.max(np.linalg.norm(tri - centre[:, None, :], axis=2), axis=1)
    upper, _ = cKDTree(v).query(p)
    tree = cKDTree(centre)
    out_q = np.empty((len(p), 3))
    out_f = np.empty(len(p), dtype=np.intp)
    out_d = np.empty(len(p))
    r_max = float(radius.max())
    for i, (pt, ub) in enumerate(zip(p, upper, strict=True)):
        cand = np.asarray(tree.query_ball_point(pt, ub + r_max + 1e-12), dtype=np.intp)
        cand = cand[np.linalg.norm(centre[cand] - pt, axis=1) - radius[cand] <= ub + 1e-12]
        q, j, d = closest_on_triangles(pt[None], v, f[cand], chunk=1)
        out_q[i], out_f[i], out_d[i] = q[0], cand[j[0]], d[0]
    return out_q, out_f, out_d


def _closest_chunk(
    p: NDArray[np.float64],
    a: NDArray[np.float64],
    b: NDArray[np.float64],
    c: NDArray[np.float64],
    ab: NDArray[np.float64],
    ac: NDArray[np.float64],
) -> NDArray[np.float64]:
    """(k, F, 3) closest point of each point on each triangle (Ericson 5.1.5, all regions at once)."""
    p = p[:, None, :]
    ap = p - a
    d1 = np.sum(ab * ap, axis=2)
    d2 = np.sum(ac * ap, axis=2)
    bp = p - b
    d3 = np.sum(ab * bp, axis=2)
    d4 = np.sum(ac * bp, axis=2)
    cp = p - c
    d5 = np.sum(ab * cp, axis=2)
    d6 = np.sum(ac * cp, axis=2)
    va = d3 * d6 - d5 * d4
    vb = d5 * d2 - d1 * d6
    vc = d1 * d4 - d3 * d2
    with np.errstate(divide="ignore", invalid="ignore"):
        denom = 1.0 / (va + vb + vc)
        v_in = vb * denom
        w_in = vc * denom
        q = a + ab * v_in[..., None] + ac * w_in[..., None]  # inside the face
        t_ab = d1 / (d1 - d3)
        t_ac = d2 / (d2 - d6)
        t_bc = (d4 - d3) / ((d4 - d3) + (d5 - d6))
    bc = c - b
    e_ab = a + ab * t_ab[..., None]
    e_ac = a + ac * t_ac[..., None]
    e_bc = b + bc * t_bc[..., None]
    shape = q.shape
    a_full = np.broadcast_to(a, shape)
    b_full = np.broadcast_to(b, shape)
    c_full = np.broadcast_to(c, shape)
    # regions in Ericson's order of tests (later assignments must not override earlier returns)
    conds = [
        (d1 <= 0) & (d2 <= 0),
        (d3 >= 0) & (d4 <= d3),
        (vc <= 0) & (d1 >= 0) & (d3 <= 0),
        (d6 >= 0) & (d5 <= d6),
        (vb <= 0) & (d2 >= 0) & (d6 <= 0),
        (va <= 0) & ((d4 - d3) >= 0) & ((d5 - d6) >= 0),
    ]
    vals = [a_full, b_full, e_ab, c_full, e_ac, e_bc]
    out = q
    taken = np.zeros(shape[:2], dtype=bool)
    res = np.array(out)
    for cond, val in zip(conds, vals, strict=True):
        use = cond & ~taken
        res[use] = val[use]
        taken |= cond
    return res


def mesh_mass_properties(
    v: NDArray[np.float64], f: NDArray[np.int64]
) -> tuple[float, NDArray[np.float64], NDArray[np.float64]]:
    """Volume, centre of mass and inertia of the solid bounded by a closed, outward-oriented mesh.

    Volume [m^3], centre of mass (3,) [m] and inertia per unit mass (3, 3) [m^2] about the centre
    of mass, for a uniform density.

    Each triangle (a, b, c) and the origin span a signed tetrahedron of volume ``a·(b×c)/6``; its
    second moment is ``V/20 (Σ x xᵀ + (Σ x)(Σ x)ᵀ)`` over its vertices (the origin included, zero).
    """
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    vol = np.einsum("ij,ij->i", a, np.cross(b, c)) / 6.0
    volume = float(vol.sum())
    if not volume > 0:
        return 0.0, np.zeros(3), np.zeros((3, 3))
    com = (vol[:, None] * (a + b + c) / 4.0).sum(axis=0) / volume
    s = a + b + c
    second = (vol[:, None, None] / 20.0) * (
        np.einsum("ni,nj->nij", a, a)
        + np.einsum("ni,nj->nij", b, b)
        + np.einsum("ni,nj->nij", c, c)
        + np.einsum("ni,nj->nij", s, s)
    )
    cov = second.sum(axis=0) / volume - np.outer(com, com)  # ∫ x xᵀ dm / m about the com
    inertia = np.trace(cov) * np.eye(3) - cov
    return volume, com, inertia


def sample_triangles(
    v: NDArray[np.float64], f: NDArray[np.int64], n: int, rng: np.random.Generator
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``n`` points uniform over the area of the triangles (n, 3) and the triangles' normals (n, 3)."""
    normals, areas = triangle_normals(v, f)
    idx = rng.choice(len(f), size=n, p=areas / areas.sum())
    r1 = np.sqrt(rng.random(n))
    r2 = rng.random(n)
    a, b, c = v[f[idx, 0]], v[f[idx, 1]], v[f[idx, 2]]
    pts = (1 - r1)[:, None] * a + (r1 * (1 - r2))[:, None] * b + (r1 * r2)[:, None] * c
    return pts, normals[idx]
