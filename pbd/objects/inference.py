"""The object from its sensor layout: which solid the pads' positions and normals lie on.

:func:`infer_object` tries, in order (tolerances :data:`POSITION_TOL`, :data:`ANGLE_TOL`):

1. **axis candidates**: the direction all normals are perpendicular to (smallest eigenvector of
   ``Σ n nᵀ``), and each cluster of equal normals to which every other cluster is perpendicular
   or parallel (pads on end caps, a box with pads on all six faces);
2. **prism about an axis**: the side pads' normals form k >= 3 clusters (azimuth gaps > ANGLE_TOL),
   each a plane (every pad of the cluster within POSITION_TOL of it), and the k planes bound a
   convex polygon. Equal apothems and equally spaced normals -> a regular n-gon prism; four faces
   in two perpendicular pairs of unequal widths -> a box; else a prism over the polygon. Pads on
   end caps give the caps' heights; otherwise the prism ends a pad radius + 1.25 mm past the
   outermost pads (Matsuo's device);
3. **cylinder about an axis**: side normals radial: ``p⊥ = c + r n⊥`` fitted by least squares, every
   pad within POSITION_TOL of the fit and its normal within ANGLE_TOL of the radial direction;
4. if both a prism and a cylinder fit (e.g. one pad column per face, at the face centres: the two
   are then the same pads), the prism when it has at most :data:`MAX_COLUMN_FACES` faces, else the
   cylinder;
5. else the **convex hull** of the pads (each pulled in along its normal by ``pad_thickness``).

Every pad must then lie on the surface (within POSITION_TOL, normal within NORMAL_TOL of the
surface's); the pads that do not are named in a LayoutError.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from pbd.errors import LayoutError
from pbd.objects.box import Box
from pbd.objects.cylinder import Cylinder
from pbd.objects.hull import convex_hull
from pbd.objects.polytope import Polytope
from pbd.objects.prism import ConvexPrism, polygon_from_lines
from pbd.objects.shape import ObjectShape, frame_from_axis
from pbd.objects.triangles import _closest_chunk, chunk_size, triangle_normals
from pbd.sensing.layout import SensorLayout

__all__ = [
    "ANGLE_TOL",
    "END_MARGIN",
    "MAX_COLUMN_FACES",
    "NORMAL_TOL",
    "POSITION_TOL",
    "infer_object",
    "label_pads",
    "pads_off_surface",
]

POSITION_TOL = 0.003
"""[m] how far a pad may lie from the surface it is assigned to (manufacturing, measurement)."""
ANGLE_TOL = math.radians(10.0)
"""[rad] spread of the normals of one flat face; smallest angle between two faces of a prism."""
NORMAL_TOL = math.radians(20.0)
"""[rad] largest angle between a pad's normal and the surface normal at the pad."""
MAX_COLUMN_FACES = 8
"""Faces above which a prism that a cylinder also fits is read as the cylinder."""
END_MARGIN = 0.00125
"""[m] how far the object extends past the outermost pad's edge along its axis when no pad is on an end."""
DEFAULT_PAD_RADIUS = 0.00475
"""[m] FlexiForce pad (9.5 mm disc), when the layout gives no pad size."""


def pad_radius(layout: SensorLayout) -> float:
    """Pad radius [m]: the layout object's ``pad_diameter`` / 2, else 4.75 mm (at most 0.45 x the pad spacing)."""
    obj = getattr(layout, "object", None) or {}
    if "pad_diameter" in obj:
        return 0.5 * float(obj["pad_diameter"])
    p = np.asarray(layout.positions)
    if len(p) < 2:
        return DEFAULT_PAD_RADIUS
    d = np.linalg.norm(p[:, None] - p[None], axis=2)
    d[np.diag_indices(len(p))] = np.inf
    return float(min(DEFAULT_PAD_RADIUS, 0.45 * np.min(d)))


def _cluster_directions(n: NDArray[np.float64], tol: float) -> NDArray[np.intp]:
    """Labels (N,) grouping unit vectors within ``tol`` of their cluster's mean (greedy, then one refit)."""
    means: list[NDArray[np.float64]] = []
    labels = np.empty(len(n), dtype=np.intp)
    cos_tol = math.cos(tol)
    for i, v in enumerate(n):
        for k, m in enumerate(means):
            if np.dot(v, m) > cos_tol:
                labels[i] = k
                break
        else:
            labels[i] = len(means)
            means.append(v.copy())
    m = np.array([n[labels == k].mean(axis=0) for k in range(len(means))])
    m /= np.linalg.norm(m, axis=1, keepdims=True)
    return np.argmax(n @ m.T, axis=1)


def _azimuth_clusters(az: NDArray[np.float64], tol: float) -> NDArray[np.intp]:
    """Labels (N,) of circular azimuths [rad], split where consecutive sorted azimuths differ by > tol."""
    order = np.argsort(az)
    s = az[order]
    gaps = np.diff(np.concatenate([s, [s[0] + 2 * math.pi]]))
    if np.all(gaps <= tol):
        return np.zeros(len(az), dtype=np.intp)
    start = int(np.argmax(gaps)) + 1  # begin after the largest gap
    labels = np.empty(len(az), dtype=np.intp)
    k = 0
    for j in range(len(s)):
        idx = (start + j) % len(s)
        if j > 0 and gaps[(idx - 1) % len(s)] > tol:
            k += 1
        labels[order[idx]] = k
    return labels


def _axial_extent(z_side: NDArray[np.float64], caps: dict[int, float], r_pad: float) -> tuple[float, float]:
    lo = caps.get(-1, float(np.min(z_side)) - r_pad - END_MARGIN if len(z_side) else None)
    hi = caps.get(1, float(np.max(z_side)) + r_pad + END_MARGIN if len(z_side) else None)
    if lo is None or hi is None or not hi - lo > 2 * r_pad:
        raise LayoutError("the pads do not bound the object along its axis")
    return float(lo), float(hi)


def _split_about(
    axis: NDArray[np.float64], normals: NDArray[np.float64]
) -> tuple[NDArray[np.bool_], NDArray[np.intp]] | None:
    """Side pads (normal ⟂ axis) and cap pads' sign (-1, 0, +1); None if some normal is neither."""
    c = normals @ axis
    side = np.abs(c) < math.sin(ANGLE_TOL)
    cap = np.where(c > math.cos(ANGLE_TOL), 1, np.where(c < -math.cos(ANGLE_TOL), -1, 0))
    if np.any(~side & (cap == 0)):
        return None
    return side, cap


class _SideFrame(NamedTuple):
    """Pads about an axis: which are on the side, the caps' signs, and the frame at the side pads' centroid."""

    side: NDArray[np.bool_]
    cap: NDArray[np.intp]
    origin: NDArray[np.float64]
    rotation: NDArray[np.float64]
    local: NDArray[np.float64]


def _side_frame(
    axis: NDArray[np.float64], pos: NDArray[np.float64], nrm: NDArray[np.float64], *, x_along_first_side: bool
) -> _SideFrame | None:
    """The pads (N,) split about ``axis`` (:func:`_split_about`) and their positions (N, 3) in its frame.

    The frame's origin is the side pads' centroid, its z ``axis``, its x along the first side pad's
    normal with ``x_along_first_side`` (else :func:`frame_from_axis`'s choice). None when some pad is
    neither side nor cap, or fewer than 3 are on the side.
    """
    split = _split_about(axis, nrm)
    if split is None:
        return None
    side, cap = split
    if side.sum() < 3:
        return None
    origin = pos[side].mean(axis=0)
    rot = frame_from_axis(axis, nrm[side][0]) if x_along_first_side else frame_from_axis(axis)
    return _SideFrame(side, cap, origin, rot, (pos - origin) @ rot)


def _cap_heights(local: NDArray[np.float64], cap: NDArray[np.intp]) -> dict[int, float] | None:
    caps: dict[int, float] = {}
    for s in (-1, 1):
        z = local[cap == s, 2]
        if len(z):
            if np.ptp(z) > 2 * POSITION_TOL:
                return None
            caps[s] = float(np.median(z))
    return caps


def _prism_about(
    axis: NDArray[np.float64], pos: NDArray[np.float64], nrm: NDArray[np.float64], r_pad: float, name: str
) -> tuple[ObjectShape, bool] | None:
    """(prism or box, single_column) about ``axis`` or None; single_column: one centred pad line per face."""
    about = _side_frame(axis, pos, nrm, x_along_first_side=True)
    if about is None:
        return None
    side, cap, origin, rot, loc = about
    nl = nrm @ rot
    caps = _cap_heights(loc, cap)
    if caps is None:
        return None
    n2 = nl[side, :2] / np.linalg.norm(nl[side, :2], axis=1, keepdims=True)
    p2 = loc[side, :2]
    labels = _azimuth_clusters(np.arctan2(n2[:, 1], n2[:, 0]), ANGLE_TOL)
    k = int(labels.max()) + 1
    if k < 3:
        return None
    means, offsets = np.empty((k, 2)), np.empty(k)
    single = True
    for c in range(k):
        m = n2[labels == c].mean(axis=0)
        m /= np.linalg.norm(m)
        d = p2[labels == c] @ m
        inl = np.abs(d - np.median(d)) < POSITION_TOL  # a few pads off the face: named later, not fitted
        if inl.sum() < 0.5 * len(d):
            return None
        m = n2[labels == c][inl].mean(axis=0)
        m /= np.linalg.norm(m)
        d = p2[labels == c][inl] @ m
        lateral = p2[labels == c][inl] @ np.array([-m[1], m[0]])
        single = single and bool(np.ptp(lateral) < POSITION_TOL)
        means[c], offsets[c] = m, float(np.median(d))
    try:
        poly = polygon_from_lines(means, offsets)
    except LayoutError:
        return None
    lo, hi = _axial_extent(loc[side, 2], caps, r_pad)
    height = hi - lo
    az = np.arctan2(means[:, 1], means[:, 0])
    order = np.argsort(az)
    start = int(np.argmin(np.abs(az[order])))  # face 0: the one of the first side pad (azimuth ~0)
    order = np.roll(order, -start)
    poly = np.roll(poly, -start, axis=0)
    az_s, m_s, d_s = np.unwrap(az[order]), means[order], offsets[order]
    steps = np.diff(np.concatenate([az_s, [az_s[0] + 2 * math.pi]]))
    # a regular n-gon: fit centre c and apothem a with m_k·c + a = d_k
    sol, *_ = np.linalg.lstsq(np.column_stack([m_s, np.ones(k)]), d_s, rcond=None)
    c2, apothem = sol[:2], float(sol[2])
    regular = bool(np.max(np.abs(m_s @ c2 + apothem - d_s)) < POSITION_TOL and np.ptp(steps) < ANGLE_TOL)
    centre_of = lambda c: origin + rot[:, :2] @ c + rot[:, 2] * 0.5 * (lo + hi)  # noqa: E731
    if k == 4 and np.all(
        np.abs(np.abs(m_s @ m_s.T) - np.array([[1, 0, 1, 0], [0, 1, 0, 1], [1, 0, 1, 0], [0, 1, 0, 1]]))
        < math.sin(ANGLE_TOL)
    ):
        widths = (d_s[0] + d_s[2], d_s[1] + d_s[3])
        if not (regular and abs(widths[0] - widths[1]) < POSITION_TOL):
            cx = 0.5 * (d_s[0] - d_s[2]) * m_s[0] + 0.5 * (d_s[1] - d_s[3]) * m_s[1]
            ex = rot[:, :2] @ m_s[0]
            ex /= np.linalg.norm(ex)
            frame = np.column_stack([ex, np.cross(rot[:, 2], ex), rot[:, 2]])
            box = Box(dims=np.array([widths[0], widths[1], height]), centre=centre_of(cx), rotation=frame, name=name)
            return box, single
    if regular:
        phase = float(np.angle(np.mean(np.exp(1j * (az_s - 2 * math.pi * np.arange(k) / k)))))
        prism = ConvexPrism.regular(k, apothem, height, phase=phase, centre=centre_of(c2), rotation=rot, name=name)
        return prism, single
    centroid = poly.mean(axis=0)
    return ConvexPrism(
        polygon=poly - centroid, height=height, centre=centre_of(centroid), rotation=rot, name=name
    ), single


def _cylinder_about(
    axis: NDArray[np.float64], pos: NDArray[np.float64], nrm: NDArray[np.float64], r_pad: float, name: str
) -> Cylinder | None:
    about = _side_frame(axis, pos, nrm, x_along_first_side=False)
    if about is None:
        return None
    side, cap, origin, rot, loc = about
    n2 = (nrm @ rot)[side, :2]
    n2 /= np.linalg.norm(n2, axis=1, keepdims=True)
    p2 = loc[side, :2]
    a = np.zeros((2 * len(p2), 3))
    a[0::2, 0] = 1.0
    a[1::2, 1] = 1.0
    a[:, 2] = n2.reshape(-1)
    use = np.ones(len(p2), dtype=bool)
    for _ in range(2):  # fit, then refit without the pads far off the first fit (they are named later)
        sol, *_ = np.linalg.lstsq(a[np.repeat(use, 2)], p2[use].reshape(-1), rcond=None)
        c2, r = sol[:2], float(sol[2])
        if not r > 2 * POSITION_TOL:
            return None
        rad = p2 - c2
        dist = np.linalg.norm(rad, axis=1)
        ang = np.arccos(np.clip(np.einsum("ij,ij->i", rad / np.maximum(dist, 1e-12)[:, None], n2), -1, 1))
        use = (np.abs(dist - r) < POSITION_TOL) & (ang < ANGLE_TOL)
        if use.sum() < max(3, 0.9 * len(p2)):
            return None
    caps = _cap_heights(loc, cap)
    if caps is None:
        return None
    lo, hi = _axial_extent(loc[side, 2], caps, r_pad)
    centre = origin + rot[:, :2] @ c2 + rot[:, 2] * 0.5 * (lo + hi)
    return Cylinder(radius=r, height=hi - lo, mass=None, name=name, centre=centre, rotation=rot)


def _axis_candidates(nrm: NDArray[np.float64]) -> list[NDArray[np.float64]]:
    _w, v = np.linalg.eigh(nrm.T @ nrm)
    out = [v[:, 0]]
    labels = _cluster_directions(nrm, ANGLE_TOL)
    means = np.array([nrm[labels == k].mean(axis=0) for k in range(labels.max() + 1)])
    means /= np.linalg.norm(means, axis=1, keepdims=True)
    if len(means) <= 12:
        for m in means:
            c = np.abs(means @ m)
            if np.all((c < math.sin(ANGLE_TOL)) | (c > math.cos(ANGLE_TOL))) and not any(
                abs(float(np.dot(m, o))) > math.cos(ANGLE_TOL) for o in out
            ):
                out.append(m)
    return out


def pads_off_surface(
    shape: ObjectShape,
    positions: NDArray[np.float64],
    normals: NDArray[np.float64],
    pos_tol: float = POSITION_TOL,
    normal_tol: float = NORMAL_TOL,
) -> NDArray[np.bool_]:
    """Which pads are not on the surface of ``shape``: (N,) bool.

    A pad is off the surface when it is farther than ``pos_tol`` from every surface patch whose
    normal is within ``normal_tol`` of the pad's (the pad can sit on an edge or a vertex of a polytope).
    """
    pos = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
    nrm = np.asarray(normals, dtype=np.float64).reshape(-1, 3)
    if isinstance(shape, Polytope) and len(shape.faces) > 2000:  # a fine mesh: the nearest surface point
        q, n = shape.closest_point(pos)
        return (np.linalg.norm(pos - q, axis=1) > pos_tol) | (np.einsum("ij,ij->i", n, nrm) < math.cos(normal_tol))
    if isinstance(shape, Polytope):
        v, f = shape.vertices, shape.faces
        loc = shape.to_local(pos)
        nl = nrm @ shape.rotation
        tri_n, _ = triangle_normals(v, f)
        a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
        from scipy.optimize import nnls

        off = np.ones(len(pos), dtype=bool)
        step = chunk_size(len(f))
        for s in range(0, len(pos), step):
            q = _closest_chunk(loc[s : s + step], a, b, c, b - a, c - a)
            d = np.linalg.norm(q - loc[s : s + step, None, :], axis=2)
            for i, row in enumerate(d):
                near = tri_n[row < pos_tol]
                if len(near) == 0:
                    continue
                # on a face, an edge or a vertex: the pad normal must lie in the cone of the normals there
                w, _ = nnls(near.T, nl[s + i])
                v = near.T @ w
                if np.linalg.norm(v) > 1e-9 and np.dot(v / np.linalg.norm(v), nl[s + i]) > math.cos(normal_tol):
                    off[s + i] = False
        return off
    q, n = shape.closest_point(pos)
    d = np.linalg.norm(pos - q, axis=1)
    return (d > pos_tol) | (np.einsum("ij,ij->i", n, nrm) < math.cos(normal_tol))


def label_pads(shape: ObjectShape, names: tuple[str, ...], positions: NDArray[np.float64]) -> dict[str, str]:
    """Sensor name -> surface label (face name, "side", "top", "bottom", facet) of the surface nearest it."""
    if isinstance(shape, Polytope):
        labels = shape.closest_face(positions)
    elif isinstance(shape, Cylinder):
        labels = shape.surface_of(positions)
    else:  # pragma: no cover - every shape is one of the two
        labels = ["surface"] * len(names)
    return dict(zip(names, labels, strict=True))


def _raise_off(layout: SensorLayout, shape: ObjectShape | None, off: NDArray[np.bool_], what: str) -> None:
    bad = [layout.names[i] for i in np.flatnonzero(off)]
    shown = ", ".join(repr(b) for b in bad[:8]) + (f" and {len(bad) - 8} more" if len(bad) > 8 else "")
    raise LayoutError(
        f"layout {layout.name!r}: {len(bad)} pad(s) lie on no surface of {what}: {shown} (each pad must be within "
        f"{1000 * POSITION_TOL:g} mm of the surface, its normal within {math.degrees(NORMAL_TOL):g} deg of the "
        "surface's outward normal); fix their position/normal or give the layout an 'object' entry"
    )


def infer_object(layout: SensorLayout, *, pad_thickness: float = 0.0, name: str | None = None) -> ObjectShape:
    """The solid the pads of ``layout`` lie on (see the module docstring); ``pads`` labelled.

    Parameters
    ----------
    layout : SensorLayout
        Object-mounted sensors (positions [m], outward normals), >= 4 of them.
    pad_thickness : float
        [m] the hull fallback passes this far below the pads' sensing faces.
    name : str, optional
        Object name (default the layout's name).

    Raises
    ------
    LayoutError
        Fewer than 4 pads, pads in one plane, or pads on no surface of the convex hull (named).
    """
    pos = np.asarray(layout.positions, dtype=np.float64)
    nrm = np.asarray(layout.normals, dtype=np.float64)
    name = name or str(layout.name)
    if len(pos) < 4:
        raise LayoutError(f"layout {layout.name!r}: {len(pos)} pads are too few to infer an object (>= 4)")
    r_pad = pad_radius(layout)
    fits: list[ObjectShape] = []
    partial: list[tuple[ObjectShape, NDArray[np.bool_]]] = []
    for axis in _axis_candidates(nrm):
        prism = _prism_about(axis, pos, nrm, r_pad, name)
        cyl = _cylinder_about(axis, pos, nrm, r_pad, name)
        p_shape = prism[0] if prism is not None else None
        off_p = pads_off_surface(p_shape, pos, nrm) if p_shape is not None else None
        off_c = pads_off_surface(cyl, pos, nrm) if cyl is not None else None
        cyl_fits = cyl is not None and off_c is not None and not off_c.any()
        if p_shape is not None and off_p is not None and not off_p.any():
            many = len(getattr(p_shape, "polygon", ())) > MAX_COLUMN_FACES
            fits.append(cyl if (cyl is not None and many and cyl_fits) else p_shape)
        elif cyl is not None and cyl_fits:
            fits.append(cyl)
        candidates: tuple[tuple[ObjectShape | None, NDArray[np.bool_] | None], ...] = ((p_shape, off_p), (cyl, off_c))
        partial += [(sh, off) for sh, off in candidates if sh is not None and off is not None]
    if not fits and partial:  # a recognised shape with a few pads off it: name them
        shape, off = min(partial, key=lambda t: int(t[1].sum()))
        if off.sum() <= max(1, 0.1 * len(pos)):
            _raise_off(layout, shape, off, f"the object they otherwise describe ({shape.describe()})")
    boxes = [s for s in fits if isinstance(s, Box)]
    # a box fits about each of its axes (a square section reads as a square prism): the box along its longest side
    best: ObjectShape | None = max(boxes, key=lambda s: s.size[2]) if boxes else (fits[0] if fits else None)
    if best is None:
        hull = convex_hull(pos - pad_thickness * nrm, name=name)
        off = pads_off_surface(hull, pos - pad_thickness * nrm, nrm)
        if off.any():
            _raise_off(
                layout, hull, off, "the convex hull of the pads (the object is not convex, or normals are wrong)"
            )
        best = hull
    best.pads = label_pads(best, layout.names, pos)
    return best
