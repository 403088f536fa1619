"""Generated instrumented objects for the tests: pad layouts written from first principles
(trigonometry on paper, not pbd.objects), rotated, translated, with noise, names not ours."""

from __future__ import annotations

import math

import numpy as np

from pbd.sensing import SensorLayout


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def _finish(name, pos, nrm, rng, rot, shift, pos_noise, angle_noise, prefix="s"):
    pos = pos @ rot.T + shift + rng.normal(0.0, pos_noise, pos.shape)
    nrm = nrm @ rot.T
    if angle_noise > 0:
        nrm = nrm + rng.normal(0.0, angle_noise, nrm.shape)
        nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    names = tuple(f"{prefix}{i + 1:02d}" for i in range(len(pos)))
    return SensorLayout(
        name=name, names=names, positions=pos, normals=nrm, reading_units="N", saturation=100.0, torque_origin=shift
    )


def prism_layout(
    n_faces,
    apothem,
    n_pads,
    *,
    rng,
    pitch=None,
    lateral_cols=1,
    rot=None,
    shift=None,
    pos_noise=0.0,
    angle_noise=0.0,
    name="gen-prism",
    prefix="s",
):
    """Pads in columns on each of the n side faces of a regular prism (face k normal at 2πk/n)."""
    per_face = max(1, n_pads // (n_faces * lateral_cols))
    side = 2 * apothem * math.tan(math.pi / n_faces)
    pitch = pitch or 0.012
    zs = (np.arange(per_face) - 0.5 * (per_face - 1)) * pitch
    lats = (np.arange(lateral_cols) - 0.5 * (lateral_cols - 1)) * min(0.011, 0.6 * side / max(lateral_cols, 1))
    pos, nrm = [], []
    for k in range(n_faces):
        th = 2 * math.pi * k / n_faces
        n = np.array([math.cos(th), math.sin(th), 0.0])
        t = np.array([-math.sin(th), math.cos(th), 0.0])
        for lat in lats:
            for z in zs:
                pos.append(apothem * n + lat * t + [0, 0, z])
                nrm.append(n)
    rot = np.eye(3) if rot is None else rot
    shift = np.zeros(3) if shift is None else shift
    return _finish(name, np.array(pos), np.array(nrm), rng, rot, shift, pos_noise, angle_noise, prefix)


def box_layout(dims, n_pads, *, rng, rot=None, shift=None, pos_noise=0.0, angle_noise=0.0, ends=False, name="gen-box"):
    """Pads on the 4 side faces (+ the 2 ends) of a box of side lengths dims (x, y, z)."""
    hx, hy, hz = 0.5 * np.asarray(dims)
    faces = [
        ([1, 0, 0], hx, (hy, hz)),
        ([0, 1, 0], hy, (hx, hz)),
        ([-1, 0, 0], hx, (hy, hz)),
        ([0, -1, 0], hy, (hx, hz)),
    ]
    if ends:
        faces += [([0, 0, 1], hz, (hx, hy)), ([0, 0, -1], hz, (hx, hy))]
    per = max(1, n_pads // len(faces))
    pos, nrm = [], []
    for n, d, (ha, hb) in faces:
        n = np.array(n, dtype=float)
        helper = np.array([0, 0, 1.0]) if abs(n[2]) < 0.5 else np.array([1.0, 0, 0])
        u = np.cross(n, helper)
        u /= np.linalg.norm(u)
        v = np.cross(n, u)
        cols = 2 if per >= 4 else 1
        rows = per // cols
        for i in range(rows):
            for j in range(cols):
                a = (j - 0.5 * (cols - 1)) * 0.6 * min(ha, hb)
                b = (i - 0.5 * (rows - 1)) * (1.6 * max(ha, hb) / max(rows, 1))
                p = d * n + a * u + b * v
                p = np.clip(p, -np.array([hx, hy, hz]), np.array([hx, hy, hz]))
                pos.append(p)
                nrm.append(n)
    rot = np.eye(3) if rot is None else rot
    shift = np.zeros(3) if shift is None else shift
    return _finish(name, np.array(pos), np.array(nrm), rng, rot, shift, pos_noise, angle_noise)


def cylinder_layout(
    radius,
    height,
    n_pads,
    *,
    rng,
    columns=12,
    rot=None,
    shift=None,
    pos_noise=0.0,
    angle_noise=0.0,
    helix=False,
    name="gen-cyl",
):
    """Pads on the side of a cylinder: ``columns`` azimuths x rows (or a helix: every pad its own azimuth)."""
    rows = max(1, n_pads // columns)
    pos, nrm = [], []
    for i in range(columns * rows):
        c, r = i % columns, i // columns
        th = 2 * math.pi * (i / (columns * rows) if helix else c / columns) + 0.3 * (r % 2) * (not helix)
        z = ((r - 0.5 * (rows - 1)) / max(rows, 1)) * 0.8 * height
        n = np.array([math.cos(th), math.sin(th), 0.0])
        pos.append(radius * n + [0, 0, z])
        nrm.append(n)
    rot = np.eye(3) if rot is None else rot
    shift = np.zeros(3) if shift is None else shift
    return _finish(name, np.array(pos), np.array(nrm), rng, rot, shift, pos_noise, angle_noise)
