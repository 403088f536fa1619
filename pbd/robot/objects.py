"""Simulated replicas of instrumented objects, built into a MuJoCo spec from their SensorLayout.

:func:`add_object_replica` builds the replica of any object of :mod:`pbd.objects` (its explicit
``object`` entry or the one inferred from the pads): collision geometry per shape (a thin box per
side face of a prism or box and a polygon slab per end, a cylinder, a convex mesh for a hull or a
mesh object: MuJoCo collides with a mesh's convex hull), a visual mesh, the shape's mass and full
inertia tensor at its centre of mass, and one touch-sensor pad per layout sensor at its place.
The body frame is the layout's frame. Matsuo's device (``kind = "hexagonal_prism"``) keeps its
own builder, :func:`add_prism_replica`, described below.

The replica of Matsuo's hexagonal prism carries the device's 60 pads: each pad is a thin
cylindrical site over its 9.5 mm sensing disc, centred on the face, axis along the outward
normal, with a MuJoCo touch sensor that sums the normal forces of the contacts inside it.
The object frame is the layout's frame (centre = torque origin, axis z), so pad readings and
contact points compare directly with the demonstration.

Collision geometry: one thin box per side face (exact sphere–box contacts on the faces) and a
thin hexagon-inscribed cylinder per end cap. Mass properties are set explicitly to those of a
solid uniform prism of the device's mass (geoms carry none).

Both builders, and the mug's (:func:`pbd.robot.mug.add_mug`), have the one shape of
:mod:`pbd.robot.replica`: the pose, :class:`~pbd.robot.replica.ReplicaOptions` as keywords, then
body and fixture, collision geoms, visual mesh, pads.
"""

from __future__ import annotations

import math
from typing import Any, Unpack

import mujoco
import numpy as np
from numpy.typing import NDArray

from pbd.errors import LayoutError, SceneError
from pbd.objects import ConvexPrism, Cylinder, ObjectShape, object_of_layout, pad_radius
from pbd.robot.replica import (
    FIXTURES,
    HIDDEN_GEOM,
    OBJECT_BODY,
    PAD_SITE_HALF_HEIGHT,
    ObjectReplica,
    ReplicaKeywords,
    ReplicaOptions,
    add_object_body,
    add_pads,
    add_visual_geom,
)
from pbd.sensing import SensorLayout

__all__ = [
    "FIXTURES",
    "OBJECT_BODY",
    "PAD_SITE_HALF_HEIGHT",
    "ObjectReplica",
    "add_object_replica",
    "add_prism_replica",
    "prism_inertia",
    "replica_shape",
]

_FACE_THICKNESS = 0.004
_CAP_THICKNESS = 0.004


def prism_inertia(mass: float, circumradius: float, height: float) -> NDArray[np.float64]:
    """Principal inertia (3,) [kg m^2] of a solid regular hexagonal prism about its centre (axis z).

    Regular hexagon of side s (= circumradius): polar second moment of area per unit area
    ``5 s^2 / 12``, in-plane moments half of it; the length adds ``L^2 / 12``.
    """
    izz = 5.0 / 12.0 * mass * circumradius**2
    ixx = 0.5 * izz + mass * height**2 / 12.0
    return np.array([ixx, ixx, izz])


def _prism_mesh_vertices(circumradius: float, height: float) -> list[float]:
    verts = []
    for zz in (-height / 2, height / 2):
        for k in range(6):
            th = math.pi / 3 * k + math.pi / 6  # vertices between face normals
            verts += [circumradius * math.cos(th), circumradius * math.sin(th), zz]
    return verts


def _check_hexagonal_prism(layout: SensorLayout) -> None:
    """SceneError unless the object of ``layout`` is Matsuo's device (``kind = "hexagonal_prism"``)."""
    kind = (layout.object or {}).get("kind")
    if kind != "hexagonal_prism":
        raise SceneError(
            f"layout {layout.name!r}: object kind {kind!r} has no replica; "
            "supported: 'hexagonal_prism' (e.g. pbd.sensing.matsuo_prism())"
        )


def _hexagonal_prism_dims(layout: SensorLayout) -> dict[str, float]:
    """Circumradius, apothem, height [m], mass [kg] and pad radius (``pad_r``) [m] of Matsuo's device."""
    obj = layout.object or {}
    try:
        radius = float(obj["circumradius"])
        return {
            "radius": radius,
            "apothem": float(obj.get("apothem", radius * math.cos(math.pi / 6))),
            "height": float(obj["height"]),
            "mass": float(obj["mass"]),
            "pad_r": float(obj["pad_diameter"]) / 2.0,
        }
    except (KeyError, TypeError, ValueError) as exc:
        raise SceneError(
            f"layout {layout.name!r}: object needs circumradius, height, mass, pad_diameter; got {obj}"
        ) from exc


def _add_hexagon_geoms(body: mujoco.MjsBody, dims: dict[str, float], contact: dict[str, Any]) -> list[str]:
    """Collision geoms of the hexagonal prism: a thin box per side face, a thin cylinder per end cap."""
    side, apothem, height = dims["radius"], dims["apothem"], dims["height"]  # regular hexagon: side = circumradius
    hidden = dict(contact, **HIDDEN_GEOM)  # invisible: the mesh is drawn
    geoms = []
    for k in range(6):
        th = math.pi / 3 * k
        n = np.array([math.cos(th), math.sin(th), 0.0])
        name = f"object_face{k}"
        body.add_geom(
            name=name,
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[_FACE_THICKNESS / 2, side / 2, height / 2],
            pos=list((apothem - _FACE_THICKNESS / 2) * n),
            quat=[math.cos(th / 2), 0.0, 0.0, math.sin(th / 2)],
            **hidden,
        )
        geoms.append(name)
    for sign in (-1.0, 1.0):
        name = f"object_cap{'top' if sign > 0 else 'bottom'}"
        body.add_geom(
            name=name,
            type=mujoco.mjtGeom.mjGEOM_CYLINDER,
            size=[apothem, _CAP_THICKNESS / 2],
            pos=[0.0, 0.0, sign * (height / 2 - _CAP_THICKNESS / 2)],
            **hidden,
        )
        geoms.append(name)
    return geoms


def add_prism_replica(
    spec: mujoco.MjSpec,
    layout: SensorLayout,
    *,
    pos: NDArray[np.float64],
    quat: NDArray[np.float64],
    **options: Unpack[ReplicaKeywords],
) -> ObjectReplica:
    """Add the instrumented prism of ``layout`` to ``spec`` at pose (pos [m], quat wxyz).

    Parameters
    ----------
    **options : ReplicaKeywords
        :class:`~pbd.robot.replica.ReplicaOptions`: ``fixture`` free body (held against gravity),
        hinge about the prism axis through its centre (with ``hinge_damping`` [N m s/rad]) or welded
        to the world; the contact parameters ``friction``, ``solref``, ``solimp``.
    """
    _check_hexagonal_prism(layout)
    opts = ReplicaOptions(**options)
    dims = _hexagonal_prism_dims(layout)
    mass, radius, height = dims["mass"], dims["radius"], dims["height"]
    body, joint = add_object_body(
        spec, pos=pos, quat=quat, mass=mass, inertia=prism_inertia(mass, radius, height), options=opts
    )
    geoms = _add_hexagon_geoms(body, dims, opts.contact())
    spec.add_mesh(name="object_prism_mesh", uservert=_prism_mesh_vertices(radius, height))
    add_visual_geom(body, "object_prism_mesh")
    sites, sensors = add_pads(spec, body, layout, dims["pad_r"])
    return ObjectReplica(OBJECT_BODY, joint, tuple(geoms), tuple(sites), tuple(sensors))


def _mat_quat(rot: NDArray[np.float64]) -> list[float]:
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(rot, dtype=np.float64).reshape(9))
    return list(q)


def _add_convex_prism_geoms(
    spec: mujoco.MjSpec, body: mujoco.MjsBody, shape: ConvexPrism, hidden: dict[str, Any]
) -> list[str]:
    """A thin box inside each side face and a polygon slab (convex mesh) inside each end of ``shape``."""
    poly, h, rot, c = shape.polygon, shape.height, shape.rotation, shape.centre
    names: list[str] = []
    for k in range(len(poly)):
        a, b = poly[k], poly[(k + 1) % len(poly)]
        e = b - a
        n2 = np.array([e[1], -e[0]]) / np.linalg.norm(e)
        mid = 0.5 * (a + b) - 0.5 * _FACE_THICKNESS * n2
        frame = rot @ np.column_stack([[n2[0], n2[1], 0.0], [-n2[1], n2[0], 0.0], [0.0, 0.0, 1.0]])
        name = f"object_face{k}"
        body.add_geom(
            name=name,
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[_FACE_THICKNESS / 2, np.linalg.norm(e) / 2, h / 2],
            pos=list(c + rot @ [mid[0], mid[1], 0.0]),
            quat=_mat_quat(frame),
            **hidden,
        )
        names.append(name)
    for sign, end in ((-1.0, "bottom"), (1.0, "top")):
        z0 = sign * h / 2
        z1 = z0 - sign * _CAP_THICKNESS
        verts = [list(c + rot @ [x, y, z]) for z in (z0, z1) for x, y in poly]
        mesh = f"object_cap{end}_mesh"
        spec.add_mesh(name=mesh, uservert=[v for p in verts for v in p])
        name = f"object_cap{end}"
        body.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_MESH, meshname=mesh, **hidden)
        names.append(name)
    return names


def _collision_geoms(
    spec: mujoco.MjSpec, body: mujoco.MjsBody, shape: ObjectShape, contact: dict[str, Any]
) -> list[str]:
    """Collision geoms of ``shape`` (layout frame), named ``object_*``; invisible (group 3)."""
    hidden = dict(contact, **HIDDEN_GEOM)
    if isinstance(shape, ConvexPrism):
        return _add_convex_prism_geoms(spec, body, shape, hidden)
    if isinstance(shape, Cylinder):
        body.add_geom(
            name="object_cylinder",
            type=mujoco.mjtGeom.mjGEOM_CYLINDER,
            size=[shape.radius, shape.height / 2, 0.0],
            pos=list(shape.centre),
            quat=_mat_quat(shape.rotation),
            **hidden,
        )
        return ["object_cylinder"]
    # hull or mesh: MuJoCo collides with the convex hull of the vertices
    v, _ = shape.triangles()
    spec.add_mesh(name="object_hull_mesh", uservert=list(np.asarray(v).reshape(-1)))
    body.add_geom(name="object_hull", type=mujoco.mjtGeom.mjGEOM_MESH, meshname="object_hull_mesh", **hidden)
    return ["object_hull"]


def _add_shape_visual(spec: mujoco.MjSpec, body: mujoco.MjsBody, shape: ObjectShape) -> None:
    """The drawn surface of ``shape``: its triangle mesh (``object_visual_mesh``)."""
    v, f = shape.triangles()
    vis = spec.add_mesh(
        name="object_visual_mesh", uservert=list(np.asarray(v).reshape(-1)), userface=list(np.asarray(f).reshape(-1))
    )
    vis.inertia = mujoco.mjtMeshInertia.mjMESH_INERTIA_SHELL  # drawn only; a user's mesh may be open
    add_visual_geom(body, "object_visual_mesh")


def add_object_replica(
    spec: mujoco.MjSpec,
    layout: SensorLayout,
    *,
    pos: NDArray[np.float64],
    quat: NDArray[np.float64],
    shape: ObjectShape | None = None,
    **options: Unpack[ReplicaKeywords],
) -> ObjectReplica:
    """Add the replica of the object of ``layout`` (body frame = layout frame) at pose (pos [m], quat wxyz).

    Parameters
    ----------
    shape : pbd.objects.ObjectShape, optional
        The object (default :func:`pbd.objects.object_of_layout`); Matsuo's device
        (``object.kind = "hexagonal_prism"``) without a ``shape`` goes to :func:`add_prism_replica`.
    **options : ReplicaKeywords
        :class:`~pbd.robot.replica.ReplicaOptions`: ``fixture`` free body, hinge about the object's
        axis through its centre, or welded to the world; ``hinge_damping``, ``friction``, ``solref``,
        ``solimp``.
    """
    if shape is None and (layout.object or {}).get("kind") == "hexagonal_prism":
        return add_prism_replica(spec, layout, pos=pos, quat=quat, **options)
    opts = ReplicaOptions(**options)
    if shape is None:
        shape = replica_shape(layout)
    body, joint = add_object_body(
        spec,
        pos=pos,
        quat=quat,
        options=opts,
        mass=shape.mass_kg,
        inertia=shape.inertia,
        com=shape.com,
        hinge_axis=shape.axis,
        hinge_pos=shape.centre,
    )
    geoms = _collision_geoms(spec, body, shape, opts.contact())
    _add_shape_visual(spec, body, shape)
    sites, sensors = add_pads(spec, body, layout, pad_radius(layout))
    return ObjectReplica(OBJECT_BODY, joint, tuple(geoms), tuple(sites), tuple(sensors))


def replica_shape(layout: SensorLayout) -> ObjectShape:
    """The object of ``layout`` (:func:`pbd.objects.object_of_layout`); SceneError if it has none."""
    try:
        return object_of_layout(layout)
    except LayoutError as exc:
        raise SceneError(f"no replica for layout {layout.name!r}: {exc}") from None
