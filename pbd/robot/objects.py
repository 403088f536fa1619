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
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

from pbd.errors import LayoutError, SceneError
from pbd.sensing import SensorLayout

__all__ = [
    "FIXTURES",
    "OBJECT_BODY",
    "PAD_SITE_HALF_HEIGHT",
    "ObjectReplica",
    "add_object_replica",
    "add_prism_replica",
    "prism_inertia",
]

OBJECT_BODY = "object"
FIXTURES = ("free", "hinge", "fixed")
PAD_SITE_HALF_HEIGHT = 0.005
"""Half thickness of a pad's sensing volume across the face [m]: holds the contact point (mid-penetration)
of a pressing fingertip, ~0.4 mm deep at 5 N for the Allegro tip with the default contact softness."""
_FACE_THICKNESS = 0.004
_CAP_THICKNESS = 0.004


@dataclass(frozen=True)
class ObjectReplica:
    """Names of what :func:`add_prism_replica` put in the spec.

    Attributes
    ----------
    body : str
    joint : str or None
        Free or hinge joint name; None when fixed.
    geoms : tuple of str
        Collision geoms of the object.
    pad_sites : tuple of str, (N,)
        In layout order.
    pad_sensors : tuple of str, (N,)
        Touch sensors, in layout order.
    """

    body: str
    joint: str | None
    geoms: tuple[str, ...]
    pad_sites: tuple[str, ...]
    pad_sensors: tuple[str, ...]


def prism_inertia(mass: float, circumradius: float, height: float) -> NDArray[np.float64]:
    """Principal inertia (3,) [kg m^2] of a solid regular hexagonal prism about its centre (axis z).

    Regular hexagon of side s (= circumradius): polar second moment of area per unit area
    ``5 s^2 / 12``, in-plane moments half of it; the length adds ``L^2 / 12``.
    """
    izz = 5.0 / 12.0 * mass * circumradius**2
    ixx = 0.5 * izz + mass * height**2 / 12.0
    return np.array([ixx, ixx, izz])


def _quat_z_to(n: NDArray[np.float64]) -> NDArray[np.float64]:
    """Unit quaternion (w, x, y, z) rotating +z onto unit vector n."""
    z = np.array([0.0, 0.0, 1.0])
    c = float(np.dot(z, n))
    if c < -1.0 + 1e-12:
        return np.array([0.0, 1.0, 0.0, 0.0])
    axis = np.cross(z, n)
    q = np.array([1.0 + c, *axis])
    return q / np.linalg.norm(q)


def _prism_mesh_vertices(circumradius: float, height: float) -> list[float]:
    verts = []
    for zz in (-height / 2, height / 2):
        for k in range(6):
            th = math.pi / 3 * k + math.pi / 6  # vertices between face normals
            verts += [circumradius * math.cos(th), circumradius * math.sin(th), zz]
    return verts


def add_prism_replica(
    spec: mujoco.MjSpec,
    layout: SensorLayout,
    *,
    pos: NDArray[np.float64],
    quat: NDArray[np.float64],
    fixture: str = "free",
    hinge_damping: float = 0.005,
    friction: tuple[float, float, float] = (0.8, 0.005, 0.0001),
    solref: tuple[float, float] = (0.02, 1.0),
    solimp: tuple[float, float, float, float, float] = (0.9, 0.95, 0.001, 0.5, 2.0),
) -> ObjectReplica:
    """Add the instrumented prism of ``layout`` to ``spec`` at pose (pos [m], quat wxyz).

    Parameters
    ----------
    fixture : {"free", "hinge", "fixed"}
        Free body (held against gravity), hinge about the prism axis through its centre (with
        ``hinge_damping`` [N m s/rad]) or welded to the world.
    """
    obj = layout.object or {}
    if obj.get("kind") != "hexagonal_prism":
        raise SceneError(
            f"layout {layout.name!r}: object kind {obj.get('kind')!r} has no replica; "
            "supported: 'hexagonal_prism' (e.g. pbd.sensing.matsuo_prism())"
        )
    if fixture not in FIXTURES:
        raise SceneError(f"unknown object fixture {fixture!r}; valid: {list(FIXTURES)}")
    try:
        radius = float(obj["circumradius"])
        apothem = float(obj.get("apothem", radius * math.cos(math.pi / 6)))
        height = float(obj["height"])
        mass = float(obj["mass"])
        pad_r = float(obj["pad_diameter"]) / 2.0
    except (KeyError, TypeError, ValueError) as exc:
        raise SceneError(
            f"layout {layout.name!r}: object needs circumradius, height, mass, pad_diameter; got {obj}"
        ) from exc
    side = radius  # regular hexagon: side length = circumradius

    body = spec.worldbody.add_body(name=OBJECT_BODY, pos=list(pos), quat=list(quat))
    body.mass = mass
    body.inertia = list(prism_inertia(mass, radius, height))
    body.ipos = [0.0, 0.0, 0.0]
    body.iquat = [1.0, 0.0, 0.0, 0.0]
    body.explicitinertial = True
    joint_name: str | None = None
    if fixture == "free":
        joint_name = "object_free"
        body.add_freejoint(name=joint_name)
    elif fixture == "hinge":
        joint_name = "object_hinge"
        hinge = body.add_joint(name=joint_name, type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0.0, 0.0, 1.0])
        hinge.damping = [hinge_damping, 0.0, 0.0]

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
            friction=list(friction),
            solref=list(solref),
            solimp=list(solimp),
            condim=4,
            rgba=[0.72, 0.6, 0.3, 0.0],  # invisible: the mesh below is drawn
            density=0.0,
            group=3,
        )
        geoms.append(name)
    for sign in (-1.0, 1.0):
        name = f"object_cap{'top' if sign > 0 else 'bottom'}"
        body.add_geom(
            name=name,
            type=mujoco.mjtGeom.mjGEOM_CYLINDER,
            size=[apothem, _CAP_THICKNESS / 2],
            pos=[0.0, 0.0, sign * (height / 2 - _CAP_THICKNESS / 2)],
            friction=list(friction),
            solref=list(solref),
            solimp=list(solimp),
            condim=4,
            rgba=[0.72, 0.6, 0.3, 0.0],
            density=0.0,
            group=3,
        )
        geoms.append(name)
    spec.add_mesh(name="object_prism_mesh", uservert=_prism_mesh_vertices(radius, height))
    body.add_geom(
        name="object_visual",
        type=mujoco.mjtGeom.mjGEOM_MESH,
        meshname="object_prism_mesh",
        contype=0,
        conaffinity=0,
        density=0.0,
        rgba=[0.78, 0.65, 0.32, 1.0],
        group=1,
    )

    sites, sensors = _add_pads(spec, body, layout, pad_r)
    return ObjectReplica(
        body=OBJECT_BODY,
        joint=joint_name,
        geoms=tuple(geoms),
        pad_sites=tuple(sites),
        pad_sensors=tuple(sensors),
    )


def _add_pads(
    spec: mujoco.MjSpec, body: mujoco.MjsBody, layout: SensorLayout, pad_r: float
) -> tuple[list[str], list[str]]:
    """One sensing site (cylinder along the outward normal), visual disc and touch sensor per sensor."""
    sites, sensors = [], []
    for i, name in enumerate(layout.names):
        p = np.asarray(layout.positions[i], dtype=np.float64)
        pad_quat = list(_quat_z_to(np.asarray(layout.normals[i], dtype=np.float64)))
        site = f"pad_{name}"
        body.add_site(
            name=site,
            type=mujoco.mjtGeom.mjGEOM_CYLINDER,
            size=[pad_r, PAD_SITE_HALF_HEIGHT, 0.0],
            pos=list(p),
            quat=pad_quat,
            rgba=[0.15, 0.15, 0.15, 0.3],
            group=4,
        )
        body.add_geom(
            name=f"padvis_{name}",
            type=mujoco.mjtGeom.mjGEOM_CYLINDER,
            size=[pad_r, 0.0003, 0.0],
            pos=list(p),
            quat=pad_quat,
            contype=0,
            conaffinity=0,
            density=0.0,
            rgba=[0.12, 0.12, 0.12, 1.0],
            group=2,
        )
        sensor = f"touch_{name}"
        spec.add_sensor(name=sensor, type=mujoco.mjtSensor.mjSENS_TOUCH, objtype=mujoco.mjtObj.mjOBJ_SITE, objname=site)
        sites.append(site)
        sensors.append(sensor)
    return sites, sensors


def _mat_quat(rot: NDArray[np.float64]) -> list[float]:
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(rot, dtype=np.float64).reshape(9))
    return list(q)


def _collision_geoms(spec: mujoco.MjSpec, body: mujoco.MjsBody, shape: object, contact: dict) -> list[str]:
    """Collision geoms of ``shape`` (layout frame), named ``object_*``; invisible (group 3)."""
    from pbd.objects import ConvexPrism, Cylinder

    hidden = dict(contact, rgba=[0.72, 0.6, 0.3, 0.0], density=0.0, group=3)
    names: list[str] = []
    if isinstance(shape, ConvexPrism):
        poly, h, rot, c = shape.polygon, shape.height, shape.rotation, shape.centre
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
    elif isinstance(shape, Cylinder):
        body.add_geom(
            name="object_cylinder",
            type=mujoco.mjtGeom.mjGEOM_CYLINDER,
            size=[shape.radius, shape.height / 2, 0.0],
            pos=list(shape.centre),
            quat=_mat_quat(shape.rotation),
            **hidden,
        )
        names.append("object_cylinder")
    else:  # hull or mesh: MuJoCo collides with the convex hull of the vertices
        v, _ = shape.triangles()  # type: ignore[attr-defined]
        spec.add_mesh(name="object_hull_mesh", uservert=list(np.asarray(v).reshape(-1)))
        body.add_geom(name="object_hull", type=mujoco.mjtGeom.mjGEOM_MESH, meshname="object_hull_mesh", **hidden)
        names.append("object_hull")
    return names


def add_object_replica(
    spec: mujoco.MjSpec,
    layout: SensorLayout,
    *,
    pos: NDArray[np.float64],
    quat: NDArray[np.float64],
    shape: object | None = None,
    fixture: str = "free",
    hinge_damping: float = 0.005,
    friction: tuple[float, float, float] = (0.8, 0.005, 0.0001),
    solref: tuple[float, float] = (0.02, 1.0),
    solimp: tuple[float, float, float, float, float] = (0.9, 0.95, 0.001, 0.5, 2.0),
) -> ObjectReplica:
    """Add the replica of the object of ``layout`` (body frame = layout frame) at pose (pos [m], quat wxyz).

    Parameters
    ----------
    shape : pbd.objects.ObjectShape, optional
        The object (default :func:`pbd.objects.object_of_layout`); Matsuo's device
        (``object.kind = "hexagonal_prism"``) without a ``shape`` goes to :func:`add_prism_replica`.
    fixture : {"free", "hinge", "fixed"}
        Free body, hinge about the object's axis through its centre, or welded to the world.
    """
    from pbd.objects import object_of_layout, pad_radius

    if shape is None and (layout.object or {}).get("kind") == "hexagonal_prism":
        return add_prism_replica(
            spec,
            layout,
            pos=pos,
            quat=quat,
            fixture=fixture,
            hinge_damping=hinge_damping,
            friction=friction,
            solref=solref,
            solimp=solimp,
        )
    if fixture not in FIXTURES:
        raise SceneError(f"unknown object fixture {fixture!r}; valid: {list(FIXTURES)}")
    if shape is None:
        try:
            shape = object_of_layout(layout)
        except LayoutError as exc:
            raise SceneError(f"no replica for layout {layout.name!r}: {exc}") from None
    body = spec.worldbody.add_body(name=OBJECT_BODY, pos=list(pos), quat=list(quat))
    inertia = shape.inertia  # type: ignore[attr-defined]
    body.mass = shape.mass_kg  # type: ignore[attr-defined]
    body.ipos = list(shape.com)  # type: ignore[attr-defined]
    body.fullinertia = [inertia[0, 0], inertia[1, 1], inertia[2, 2], inertia[0, 1], inertia[0, 2], inertia[1, 2]]
    body.explicitinertial = True
    joint_name: str | None = None
    if fixture == "free":
        joint_name = "object_free"
        body.add_freejoint(name=joint_name)
    elif fixture == "hinge":
        joint_name = "object_hinge"
        hinge = body.add_joint(
            name=joint_name,
            type=mujoco.mjtJoint.mjJNT_HINGE,
            axis=list(shape.axis),  # type: ignore[attr-defined]
            pos=list(shape.centre),
        )  # type: ignore[attr-defined]
        hinge.damping = [hinge_damping, 0.0, 0.0]
    contact = dict(friction=list(friction), solref=list(solref), solimp=list(solimp), condim=4)
    geoms = _collision_geoms(spec, body, shape, contact)
    v, f = shape.triangles()  # type: ignore[attr-defined]
    vis = spec.add_mesh(
        name="object_visual_mesh", uservert=list(np.asarray(v).reshape(-1)), userface=list(np.asarray(f).reshape(-1))
    )
    vis.inertia = mujoco.mjtMeshInertia.mjMESH_INERTIA_SHELL  # drawn only; a user's mesh may be open
    body.add_geom(
        name="object_visual",
        type=mujoco.mjtGeom.mjGEOM_MESH,
        meshname="object_visual_mesh",
        contype=0,
        conaffinity=0,
        density=0.0,
        rgba=[0.78, 0.65, 0.32, 1.0],
        group=1,
    )
    sites, sensors = _add_pads(spec, body, layout, pad_radius(layout))
    return ObjectReplica(
        body=OBJECT_BODY, joint=joint_name, geoms=tuple(geoms), pad_sites=tuple(sites), pad_sensors=tuple(sensors)
    )
