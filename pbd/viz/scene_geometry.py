"""A MuJoCo model's bodies and visible geoms as rerun entities, posed frame by frame.

Each body ``b`` is the entity ``world/bodies/<b>`` carrying its world pose (``Transform3D``,
translation [m] + quaternion, from MuJoCo's forward kinematics of the recorded ``qpos``); its
geoms are static children in the body frame:

* meshes: ``world/bodies/<b>/mesh_<geom>`` (``Mesh3D``; vertices baked into the body frame,
  area-weighted vertex normals);
* primitives, batched per body and type: ``.../boxes`` (``Boxes3D``), ``.../spheres`` and
  ``.../ellipsoids`` (``Ellipsoids3D``), ``.../cylinders`` (``Cylinders3D``), ``.../capsules``
  (``Capsules3D``); a plane is a 1 mm thick box of its half sizes (1 m when MuJoCo's is infinite).

Which geoms are drawn: those with a non-zero alpha; in a body that has visual-only geoms (contype
= conaffinity = 0) next to collision geoms, only the visual ones (what MuJoCo's viewer shows by
default, without the doubled collision boxes). Bodies that never move get one static pose.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pbd.viz.timeline import time_column

__all__ = ["BODIES_ROOT", "BodyPoses", "body_poses", "drawn_geoms", "log_body_poses", "log_static_geometry"]

BODIES_ROOT = "world/bodies"
"""Parent entity of the bodies."""

_BAD = re.compile(r"[^A-Za-z0-9_.\-]")


@dataclass
class BodyPoses:
    """World poses of a model's bodies at K frames.

    Attributes
    ----------
    xpos : ndarray, (K, n_body, 3)
        Body origins [m].
    xquat : ndarray, (K, n_body, 4)
        Body orientations, MuJoCo order (w, x, y, z).
    site_xpos : ndarray, (K, n_site, 3)
        Site positions [m].
    """

    xpos: NDArray[np.float64]
    xquat: NDArray[np.float64]
    site_xpos: NDArray[np.float64]


def _name(model: Any, kind: str, i: int) -> str:
    obj = model.body(i) if kind == "body" else model.geom(i)
    name = obj.name or f"{kind}{i}"
    return _BAD.sub("_", name)


def body_entity(model: Any, body: int) -> str:
    """Entity path of body ``body``."""
    return f"{BODIES_ROOT}/{_name(model, 'body', body)}"


def _wxyz_to_xyzw(q: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.asarray(q)[..., [1, 2, 3, 0]]


def _rotmat(q_wxyz: NDArray[np.float64]) -> NDArray[np.float64]:
    w, x, y, z = np.asarray(q_wxyz, dtype=np.float64) / np.linalg.norm(q_wxyz)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def drawn_geoms(model: Any) -> NDArray[np.intp]:
    """Ids of the geoms drawn (see the module docstring), ascending."""
    alpha = _rgba(model)[:, 3]
    visual_only = (model.geom_contype == 0) & (model.geom_conaffinity == 0)
    keep = alpha > 0
    for b in np.unique(model.geom_bodyid):
        in_body = (model.geom_bodyid == b) & keep
        if np.any(in_body & visual_only) and np.any(in_body & ~visual_only):
            keep &= ~(in_body & ~visual_only)
    return np.flatnonzero(keep).astype(np.intp)


def _rgba(model: Any) -> NDArray[np.float64]:
    rgba = np.array(model.geom_rgba, dtype=np.float64)
    mat = np.asarray(model.geom_matid)
    has = mat >= 0
    if np.any(has):
        rgba[has] = np.asarray(model.mat_rgba)[mat[has]]
    return rgba


def _mesh(model: Any, g: int) -> tuple[NDArray[np.float64], NDArray[np.int32], NDArray[np.float64]]:
    """Vertices (V, 3) [m] in the body frame, triangles (F, 3), vertex normals (V, 3) of mesh geom g."""
    mid = int(model.geom_dataid[g])
    va, vn = int(model.mesh_vertadr[mid]), int(model.mesh_vertnum[mid])
    fa, fn = int(model.mesh_faceadr[mid]), int(model.mesh_facenum[mid])
    R = _rotmat(model.geom_quat[g])
    v = np.asarray(model.mesh_vert[va : va + vn], dtype=np.float64) @ R.T + model.geom_pos[g]
    f = np.asarray(model.mesh_face[fa : fa + fn], dtype=np.int32)
    fnorm = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])  # length = 2 x area
    n = np.zeros_like(v)
    for k in range(3):
        np.add.at(n, f[:, k], fnorm)
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
    return v, f, n


def log_static_geometry(rec: Any, rr: Any, model: Any) -> dict[str, int]:
    """Log the drawn geoms of ``model`` as static entities under their bodies; return counts per kind."""
    import mujoco

    T = mujoco.mjtGeom
    rgba = np.rint(_rgba(model) * 255).astype(np.uint8)
    counts: dict[str, int] = {}
    geoms = drawn_geoms(model)
    for b in np.unique(model.geom_bodyid[geoms]):
        base = body_entity(model, int(b))
        mine = geoms[model.geom_bodyid[geoms] == b]
        batches: dict[str, list[int]] = {}
        for g in mine:
            t = int(model.geom_type[g])
            if t == T.mjGEOM_MESH:
                v, f, n = _mesh(model, int(g))
                rec.log(
                    f"{base}/mesh_{_name(model, 'geom', int(g))}",
                    rr.Mesh3D(vertex_positions=v, triangle_indices=f, vertex_normals=n, albedo_factor=rgba[g]),
                    static=True,
                )
                counts["mesh"] = counts.get("mesh", 0) + 1
                continue
            kind = {
                T.mjGEOM_BOX: "boxes",
                T.mjGEOM_PLANE: "boxes",
                T.mjGEOM_SPHERE: "spheres",
                T.mjGEOM_ELLIPSOID: "ellipsoids",
                T.mjGEOM_CYLINDER: "cylinders",
                T.mjGEOM_CAPSULE: "capsules",
            }.get(t)
            if kind is not None:
                batches.setdefault(kind, []).append(int(g))
        for kind, ids in batches.items():
            ix = np.array(ids)
            size = np.asarray(model.geom_size[ix], dtype=np.float64)
            pos = np.asarray(model.geom_pos[ix], dtype=np.float64)
            quat = np.asarray(model.geom_quat[ix], dtype=np.float64)
            xyzw = _wxyz_to_xyzw(quat)
            col = rgba[ix]
            if kind == "boxes":
                half = size.copy()
                planes = model.geom_type[ix] == T.mjGEOM_PLANE
                half[planes, :2] = np.where(half[planes, :2] > 0, half[planes, :2], 1.0)
                half[planes, 2] = 0.0005
                arch = rr.Boxes3D(half_sizes=half, centers=pos, quaternions=xyzw, colors=col, fill_mode="solid")
            elif kind == "spheres":
                r = size[:, :1]
                arch = rr.Ellipsoids3D(
                    half_sizes=np.repeat(r, 3, 1), centers=pos, quaternions=xyzw, colors=col, fill_mode="solid"
                )
            elif kind == "ellipsoids":
                arch = rr.Ellipsoids3D(half_sizes=size, centers=pos, quaternions=xyzw, colors=col, fill_mode="solid")
            elif kind == "cylinders":
                arch = rr.Cylinders3D(
                    lengths=2 * size[:, 1], radii=size[:, 0], centers=pos, quaternions=xyzw, colors=col,
                    fill_mode="solid",
                )  # fmt: skip
            else:  # capsules: rerun's starts at its translation and runs along +z
                axis = np.stack([_rotmat(q)[:, 2] for q in quat])
                start = pos - axis * size[:, 1:2]
                arch = rr.Capsules3D(
                    lengths=2 * size[:, 1], radii=size[:, 0], translations=start, quaternions=xyzw, colors=col,
                    fill_mode="solid",
                )  # fmt: skip
            rec.log(f"{base}/{kind}", arch, static=True)
            counts[kind] = counts.get(kind, 0) + len(ids)
    return counts


def body_poses(model: Any, qpos: NDArray[np.float64]) -> BodyPoses:
    """Forward kinematics of every row of ``qpos`` (K, nq): body and site poses at the K frames."""
    import mujoco

    q = np.asarray(qpos, dtype=np.float64)
    k = q.shape[0]
    data = mujoco.MjData(model)
    xpos = np.empty((k, model.nbody, 3))
    xquat = np.empty((k, model.nbody, 4))
    sites = np.empty((k, model.nsite, 3))
    for i in range(k):
        data.qpos[:] = q[i]
        mujoco.mj_kinematics(model, data)
        xpos[i] = data.xpos
        xquat[i] = data.xquat
        sites[i] = data.site_xpos
    return BodyPoses(xpos=xpos, xquat=xquat, site_xpos=sites)


def log_body_poses(rec: Any, rr: Any, model: Any, times: NDArray[np.float64], poses: BodyPoses) -> dict[str, int]:
    """Log each body's pose: per frame at ``times`` (K,) [s] if it moves, else once static."""
    n_moving = n_static = 0
    tcol = time_column(rr, times)
    for b in range(1, model.nbody):
        entity = body_entity(model, b)
        p, q = poses.xpos[:, b], poses.xquat[:, b]
        moves = bool(np.ptp(p, axis=0).max() > 1e-9 or np.ptp(q, axis=0).max() > 1e-9)
        if moves:
            rec.send_columns(
                entity,
                indexes=[tcol],
                columns=rr.Transform3D.columns(translation=p, quaternion=_wxyz_to_xyzw(q)),
            )
            n_moving += 1
        else:
            rec.log(entity, rr.Transform3D(translation=p[0], quaternion=_wxyz_to_xyzw(q[0])), static=True)
            n_static += 1
    return {"moving": n_moving, "static": n_static}
