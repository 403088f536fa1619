"""The mug of Faria's glove tasks in the MuJoCo scene: a free cylinder with a handle, on a support.

The glove demos (Faria, Ch. 5, Sec. 5.7.3: mug reorientation, mug displacement) have their
sensors on the HAND, not on the object, so the simulated object carries no pads: the robot hand
wears a virtual glove instead (:mod:`pbd.execution.virtual_glove`). What this module builds:

* **body** ``object`` (the scene's object body, as for the prism), free joint ``object_free``
  (or a hinge about the mug axis / welded, like the prism's fixtures), frame = the mug's frame of
  :class:`pbd.objects.MugGeometry`: centre at the origin, axis z. It is placed at the robot
  config's ``object_pos`` / ``object_rpy``, where the tactile targets put their contact points.
* **collision**: one cylinder ``object_mug`` (r, h: exact sphere-cylinder contacts with the
  fingertips), and the handle, a "C" of three capsules in the plane of the axis and the handle
  direction (``object_handle0..2``), on the side farthest from the hand's fingertips.
* **mass**: ``mass`` [kg] with the inertia of a solid uniform cylinder of the mug's size about
  its centre (closed form, :func:`cylinder_inertia`; the handle's share is neglected).
* **support**: the mug rests at its configured pose on small tangent support pads fixed to the
  world (body ``mug_support``), touched only by "feet" of the mug: small spheres flush with its
  surface (collision group bit 2: the feet touch only the support pads, the hand and the mug's
  cylinder never touch them). A mug whose axis is (near) horizontal rests in two V-cradles at its
  ends (two pads each, ±``cradle_angle`` from the lowest line: it cannot roll); a (near) upright
  mug stands on three pads under the rim of its bottom (a table). So a released mug stays where
  it was (it can be grasped again), a mug the grasp lifts leaves its pads, and the pads stay
  clear of the fingers' contact points (at the mug's ends / bottom).

The support does not collide with the hand (contype/conaffinity bits): the hand's grasp
postures never reach the pads, and `Scene.unwanted_contacts` would not see such a contact.
"""

from __future__ import annotations

import math
from typing import Any, Unpack

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from pbd.objects.cylinder import cylinder_inertia
from pbd.objects.mount import is_hand_mounted
from pbd.objects.mug import MUG, CfiFrame, MugGeometry, cfi_frame, handle_angle, support_feet
from pbd.robot.replica import (
    OBJECT_BODY,
    ObjectReplica,
    ReplicaKeywords,
    ReplicaOptions,
    add_object_body,
    quat_z_to,
)
from pbd.sensing import SensorLayout

__all__ = [
    "GLOVE_OBJECT_KINDS",
    "MUG",
    "MUG_SUPPORT_BODY",
    "CfiFrame",
    "MugGeometry",
    "add_mug",
    "cfi_frame",
    "cylinder_inertia",
    "handle_angle",
    "is_glove_layout",
    "support_feet",
]

GLOVE_OBJECT_KINDS = ("tactile_glove", "cylinder", "mug")
"""Layout ``object`` kinds of our own glove model (kept for old callers; the mount is decided by
:func:`pbd.objects.sensor_mount`)."""
MUG_SUPPORT_BODY = "mug_support"
_SUPPORT_BIT = 2  # contype/conaffinity bit of the feet and the support pads (hand and mug use bit 1)
_FOOT_RADIUS = 0.003
SUPPORT_SOLREF = (0.02, 1.0)
"""Contact softness of the mug's feet on the support (time constant [s], damping ratio): MuJoCo's
default, like the fingertips; stiffer contacts track worse (measurements: docs/glove_execution.md,
"Why the feet's contact softness")."""
SUPPORT_FRICTION = 0.8
"""Sliding friction of the feet on the support pads (that of the fingertips)."""
_PAD_THICKNESS = 0.004
_MUG_RGBA = [0.86, 0.87, 0.9, 1.0]
_SUPPORT_RGBA = [0.45, 0.35, 0.25, 1.0]


def is_glove_layout(layout: SensorLayout) -> bool:
    """Are the sensors of ``layout`` on the hand? (:func:`pbd.objects.is_hand_mounted`)."""
    return is_hand_mounted(layout)


def _rotation(quat: ArrayLike) -> NDArray[np.float64]:
    mat = np.zeros(9)
    mujoco.mju_quat2Mat(mat, np.asarray(quat, dtype=np.float64) / np.linalg.norm(quat))
    return mat.reshape(3, 3)


def _add_handle(body: mujoco.MjsBody, mug: MugGeometry, handle: float, contact: dict[str, Any]) -> list[str]:
    """The handle, a "C" of three capsules in the plane of the axis and direction ``handle`` [rad]."""
    u = np.array([math.cos(handle), math.sin(handle), 0.0])
    half = 0.5 * mug.handle_span
    r_out = mug.radius + mug.handle_offset
    segments = [
        (mug.radius - 0.002, r_out, -half, -half),
        (r_out, r_out, -half, half),
        (r_out, mug.radius - 0.002, half, half),
    ]
    names = []
    for k, (ra, rb, za, zb) in enumerate(segments):
        a = np.array([ra * u[0], ra * u[1], za])
        b = np.array([rb * u[0], rb * u[1], zb])
        name = f"object_handle{k}"
        body.add_geom(
            name=name,
            type=mujoco.mjtGeom.mjGEOM_CAPSULE,
            fromto=[*a, *b],
            size=[mug.handle_radius, 0.0, 0.0],
            rgba=_MUG_RGBA,
            **contact,
        )
        names.append(name)
    return names


def _add_support(
    spec: mujoco.MjSpec,
    body: mujoco.MjsBody,
    feet: list[tuple[NDArray[np.float64], NDArray[np.float64]]],
    pose: tuple[NDArray[np.float64], NDArray[np.float64]],
    rest: dict[str, Any],
    floor_z: float | None,
) -> list[str]:
    """Feet on the mug, and on body ``mug_support`` the pads they rest on (and posts down to ``floor_z``).

    Parameters
    ----------
    feet : list of (point (3,) [m], normal (3,))
        Mug frame (:func:`pbd.objects.support_feet`).
    pose : (pos (3,) [m], rotation (3, 3))
        Mug frame in the world.
    rest : dict
        Contact keywords of the feet and pads.

    Returns
    -------
    list of str
        The feet's geom names (collision geoms of the object).
    """
    pos, rot = pose
    sup = spec.worldbody.add_body(name=MUG_SUPPORT_BODY, pos=[0.0, 0.0, 0.0])
    names = []
    for k, (p, n) in enumerate(feet):
        centre = p - _FOOT_RADIUS * n  # flush with the surface: touches the pad tangent at p
        body.add_geom(
            name=f"object_foot{k}",
            type=mujoco.mjtGeom.mjGEOM_SPHERE,
            size=[_FOOT_RADIUS, 0, 0],
            pos=list(centre),
            contype=_SUPPORT_BIT,
            conaffinity=_SUPPORT_BIT,
            group=3,
            rgba=[0.3, 0.3, 0.3, 0.0],
            **rest,
        )
        nw = rot @ n
        pad_c = rot @ p + pos + 0.5 * _PAD_THICKNESS * nw
        sup.add_geom(
            name=f"mug_support_pad{k}",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            pos=list(pad_c),
            quat=list(quat_z_to(nw)),
            size=[0.006, 0.006, 0.5 * _PAD_THICKNESS],
            contype=_SUPPORT_BIT,
            conaffinity=_SUPPORT_BIT,
            rgba=_SUPPORT_RGBA,
            **rest,
        )
        if floor_z is not None and pad_c[2] - floor_z > 0.01:  # a post down to the floor (drawn only)
            top = pad_c + 0.5 * _PAD_THICKNESS * nw
            sup.add_geom(
                name=f"mug_support_post{k}",
                type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                fromto=[top[0], top[1], top[2] - 0.002, top[0], top[1], floor_z],
                size=[0.003, 0.0, 0.0],
                contype=0,
                conaffinity=0,
                density=0.0,
                rgba=_SUPPORT_RGBA,
                group=1,
            )
        names.append(f"object_foot{k}")
    return names


def add_mug(
    spec: mujoco.MjSpec,
    mug: MugGeometry,
    *,
    pos: ArrayLike,
    quat: ArrayLike,
    handle: float | None = 0.0,
    support: bool = True,
    floor_z: float | None = None,
    support_solref: tuple[float, float] = SUPPORT_SOLREF,
    support_friction: float = SUPPORT_FRICTION,
    **options: Unpack[ReplicaKeywords],
) -> ObjectReplica:
    """Add the mug (body ``object``) and its support to ``spec``; return the ObjectReplica (no pads).

    Parameters
    ----------
    mug : MugGeometry
    pos, quat : (3,) [m], (4,) wxyz
        Pose of the mug frame in the world (the robot config's object pose).
    handle : float or None
        Handle direction [rad] in the mug's xy-plane (:func:`handle_angle`); None: no handle.
    support : bool
        Add the support pads (only for a free mug; a hinged or welded mug needs none).
    floor_z : float, optional
        [m] height of the floor: the support's posts (visual only) are drawn down to it.
    support_solref, support_friction :
        Contact time constant / damping ratio and sliding friction of the feet on the support pads.
    **options : ReplicaKeywords
        :class:`~pbd.robot.replica.ReplicaOptions`: ``fixture`` free body on its support (default),
        hinge about the mug axis, or welded; ``hinge_damping``; ``friction``, ``solref``, ``solimp``,
        the contact parameters of the mug's wall and handle (those of the scene's fingertips).

    Returns
    -------
    pbd.robot.replica.ObjectReplica
        ``pad_sites`` and ``pad_sensors`` are empty (the glove is on the hand).
    """
    opts = ReplicaOptions(**options)
    pos = np.asarray(pos, dtype=np.float64)
    quat = np.asarray(quat, dtype=np.float64)
    rot = _rotation(quat)
    body, joint = add_object_body(
        spec,
        pos=pos,
        quat=quat,
        mass=mug.mass,
        inertia=cylinder_inertia(mug.mass, mug.radius, mug.height),
        options=opts,
    )
    contact = dict(opts.contact(), density=0.0)
    body.add_geom(
        name="object_mug",
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        size=[mug.radius, 0.5 * mug.height, 0.0],
        rgba=_MUG_RGBA,
        **contact,
    )
    geoms = ["object_mug"]
    if handle is not None:
        geoms += _add_handle(body, mug, handle, contact)
    feet = support_feet(mug, rot) if (support and opts.fixture == "free") else []
    if feet:
        rest = dict(contact, solref=list(support_solref), friction=[support_friction, *opts.friction[1:]])
        geoms += _add_support(spec, body, feet, (pos, rot), rest, floor_z)
    return ObjectReplica(body=OBJECT_BODY, joint=joint, geoms=tuple(geoms), pad_sites=(), pad_sensors=())
