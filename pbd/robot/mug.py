"""The mug of Faria's glove tasks in the MuJoCo scene: a free cylinder with a handle, on a support.

The glove demos (Faria, Ch. 5, Sec. 5.7.3: mug reorientation, mug displacement) have their
sensors on the HAND, not on the object, so the simulated object carries no pads: the robot hand
wears a virtual glove instead (:mod:`pbd.execution.virtual_glove`). What this module builds:

* **body** ``object`` (the scene's object body, as for the prism), free joint ``object_free``
  (or a hinge about the mug axis / welded, like the prism's fixtures), frame = the mug's frame of
  :class:`pbd.targets.tactile.Cylinder`: centre at the origin, axis z. It is placed at the robot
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
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from pbd.errors import SceneError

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
"""Layout ``object`` kinds executed on the mug (the glove's sensors are on the hand)."""
MUG_SUPPORT_BODY = "mug_support"
_SUPPORT_BIT = 2  # contype/conaffinity bit of the feet and the support pads (hand and mug use bit 1)
_FOOT_RADIUS = 0.003
SUPPORT_SOLREF = (0.02, 1.0)
"""Contact softness of the mug's feet on the support (time constant [s], damping ratio): MuJoCo's
default, like the fingertips (5 ms and 2 ms made the Allegro reorientation track worse: 2.8 %,
4.9 % steady RMS against 2.1 %)."""
SUPPORT_FRICTION = 0.8
"""Sliding friction of the feet on the support pads (that of the fingertips)."""
_PAD_THICKNESS = 0.004


@dataclass(frozen=True)
class MugGeometry:
    """A mug: a cylinder (axis z, centre at the origin) with a handle.

    Attributes
    ----------
    radius, height : float
        [m] of the cylindrical body.
    mass : float
        [kg].
    handle_offset : float
        [m] how far the handle's outer bar stands off the wall.
    handle_span : float
        [m] axial length of the handle's outer bar.
    handle_radius : float
        [m] capsule radius of the handle.
    name : str
    """

    radius: float = 0.041
    height: float = 0.095
    mass: float = 0.30
    handle_offset: float = 0.025
    handle_span: float = 0.055
    handle_radius: float = 0.005
    name: str = "mug"

    def __post_init__(self) -> None:
        for key in ("radius", "height", "mass", "handle_radius"):
            value = getattr(self, key)
            if not (math.isfinite(value) and value > 0):
                raise SceneError(f"mug {key} must be a positive number, got {value!r}")
        if self.handle_span >= self.height:
            raise SceneError(f"mug handle_span {self.handle_span} m must be shorter than its height {self.height} m")

    @property
    def r_max(self) -> float:
        """Largest distance of a surface point of the body from the centre [m] (λ = 1/r_max)."""
        return math.hypot(self.radius, 0.5 * self.height)

    @classmethod
    def from_object(cls, obj: dict[str, Any] | None) -> MugGeometry:
        """From a layout ``object`` of kind "cylinder"/"mug" (radius, height, mass); else :data:`MUG`."""
        if not obj or obj.get("kind") not in ("cylinder", "mug"):
            return MUG
        return cls(
            radius=float(obj.get("radius", MUG.radius)),
            height=float(obj.get("height", MUG.height)),
            mass=float(obj.get("mass", MUG.mass)),
            name=str(obj.get("name", obj.get("kind"))),
        )

    def cylinder(self) -> Any:
        """The same body as a :class:`pbd.targets.tactile.Cylinder` (what the tactile targets plan on)."""
        from pbd.targets.tactile import Cylinder

        return Cylinder(radius=self.radius, height=self.height, mass=self.mass, name=self.name)


MUG = MugGeometry()
"""The default mug: r = 41 mm, h = 95 mm, 0.30 kg (a common 300 ml mug)."""


def is_glove_layout(layout: Any) -> bool:
    """Is ``layout`` a device executed on the mug (sensors on the hand)? (object kind in :data:`GLOVE_OBJECT_KINDS`)"""
    obj = getattr(layout, "object", None) or {}
    return obj.get("kind") in GLOVE_OBJECT_KINDS


def cylinder_inertia(mass: float, radius: float, height: float) -> NDArray[np.float64]:
    """Principal inertia (3,) [kg m^2] of a solid uniform cylinder about its centre (axis z).

    ``I_zz = m r^2 / 2``, ``I_xx = I_yy = m (3 r^2 + h^2) / 12``.
    """
    izz = 0.5 * mass * radius**2
    ixx = mass * (3.0 * radius**2 + height**2) / 12.0
    return np.array([ixx, ixx, izz])


def _rotation(quat: ArrayLike) -> NDArray[np.float64]:
    mat = np.zeros(9)
    mujoco.mju_quat2Mat(mat, np.asarray(quat, dtype=np.float64) / np.linalg.norm(quat))
    return mat.reshape(3, 3)


def _quat_z_to(n: NDArray[np.float64]) -> list[float]:
    """Unit quaternion (w, x, y, z) rotating +z onto unit vector n."""
    c = float(n[2])
    if c < -1.0 + 1e-12:
        return [0.0, 1.0, 0.0, 0.0]
    q = np.array([1.0 + c, -n[1], n[0], 0.0])
    return list(q / np.linalg.norm(q))


def handle_angle(rotation: ArrayLike, centre: ArrayLike, avoid: ArrayLike) -> float:
    """Direction of the handle [rad] in the mug's xy-plane: the farthest from the points ``avoid``.

    Parameters
    ----------
    rotation : (3, 3)
        Mug frame -> world.
    centre : (3,) [m]
        Mug centre in the world.
    avoid : (K, 3) [m]
        World points the handle must stay away from (the fingertips at the pre-grasp posture,
        the palm).

    Returns
    -------
    float
        Angle (multiple of 15°) maximising the smallest distance from the handle's outer bar
        to ``avoid``.
    """
    rot = np.asarray(rotation, dtype=np.float64)
    pts = (np.asarray(avoid, dtype=np.float64).reshape(-1, 3) - np.asarray(centre)) @ rot  # mug frame
    best, best_d = 0.0, -math.inf
    for k in range(24):
        th = k * math.pi / 12
        u = np.array([math.cos(th), math.sin(th), 0.0])
        d = float(np.min(np.linalg.norm(pts - 0.066 * u, axis=1))) if len(pts) else 0.0
        if d > best_d + 1e-9:
            best, best_d = th, d
    return best


def support_feet(mug: MugGeometry, rotation: ArrayLike, *, cradle_angle: float = math.radians(40.0)
                 ) -> list[tuple[NDArray[np.float64], NDArray[np.float64]]]:
    """Where the mug rests: ``(point, direction)`` pairs in the mug frame.

    ``point`` (3,) [m] is a contact point on the mug's surface, ``direction`` (3,) the unit
    outward surface normal there (the support pad is tangent to the surface at ``point``).
    Horizontal axis (world |z| of the axis < 0.7): two V-cradles at the ends; else three points
    under the rim of the lower end.
    """
    rot = np.asarray(rotation, dtype=np.float64)
    axis_w = rot[:, 2]
    down_obj = rot.T @ np.array([0.0, 0.0, -1.0])
    feet: list[tuple[NDArray[np.float64], NDArray[np.float64]]] = []
    if abs(axis_w[2]) < 0.7:
        radial = down_obj - down_obj[2] * np.array([0.0, 0.0, 1.0])
        radial /= np.linalg.norm(radial)
        phi0 = math.atan2(radial[1], radial[0])
        z_end = 0.5 * mug.height - 0.004
        for z in (-z_end, z_end):
            for s in (-1.0, 1.0):
                u = np.array([math.cos(phi0 + s * cradle_angle), math.sin(phi0 + s * cradle_angle), 0.0])
                feet.append((np.array([mug.radius * u[0], mug.radius * u[1], z]), u))
    else:
        sign = 1.0 if down_obj[2] > 0 else -1.0  # the mug-frame end that faces down
        n = np.array([0.0, 0.0, sign])
        for k in range(3):
            th = 2 * math.pi * k / 3 + math.pi / 6
            r = mug.radius - 0.006
            feet.append((np.array([r * math.cos(th), r * math.sin(th), sign * 0.5 * mug.height]), n))
    return feet


def add_mug(
    spec: mujoco.MjSpec,
    mug: MugGeometry,
    *,
    pos: ArrayLike,
    quat: ArrayLike,
    fixture: str = "free",
    hinge_damping: float = 0.005,
    handle: float | None = 0.0,
    support: bool = True,
    floor_z: float | None = None,
    friction: tuple[float, float, float] = (0.8, 0.005, 0.0001),
    solref: tuple[float, float] = (0.02, 1.0),
    solimp: tuple[float, float, float, float, float] = (0.9, 0.95, 0.001, 0.5, 2.0),
    support_solref: tuple[float, float] = SUPPORT_SOLREF,
    support_friction: float = SUPPORT_FRICTION,
) -> Any:
    """Add the mug (body ``object``) and its support to ``spec``; return the ObjectReplica (no pads).

    Parameters
    ----------
    mug : MugGeometry
    pos, quat : (3,) [m], (4,) wxyz
        Pose of the mug frame in the world (the robot config's object pose).
    fixture : {"free", "hinge", "fixed"}
        Free body on its support (default), hinge about the mug axis, or welded.
    handle : float or None
        Handle direction [rad] in the mug's xy-plane (:func:`handle_angle`); None: no handle.
    support : bool
        Add the support pads (only for a free mug; a hinged or welded mug needs none).
    floor_z : float, optional
        [m] height of the floor: the support's posts (visual only) are drawn down to it.
    friction, solref, solimp :
        Contact parameters of the mug's wall and handle (those of the scene's fingertips).
    support_solref, support_friction :
        Contact time constant / damping ratio and sliding friction of the feet on the support pads.

    Returns
    -------
    pbd.robot.objects.ObjectReplica
        ``pad_sites`` and ``pad_sensors`` are empty (the glove is on the hand).
    """
    from pbd.robot.objects import FIXTURES, OBJECT_BODY, ObjectReplica

    if fixture not in FIXTURES:
        raise SceneError(f"unknown object fixture {fixture!r}; valid: {list(FIXTURES)}")
    pos = np.asarray(pos, dtype=np.float64)
    quat = np.asarray(quat, dtype=np.float64)
    rot = _rotation(quat)
    body = spec.worldbody.add_body(name=OBJECT_BODY, pos=list(pos), quat=list(quat))
    body.mass = mug.mass
    body.inertia = list(cylinder_inertia(mug.mass, mug.radius, mug.height))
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
    contact = dict(friction=list(friction), solref=list(solref), solimp=list(solimp), condim=4, density=0.0)
    rest = dict(contact, solref=list(support_solref), friction=[support_friction, *friction[1:]])
    colour = [0.86, 0.87, 0.9, 1.0]
    geoms = ["object_mug"]
    body.add_geom(name="object_mug", type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                  size=[mug.radius, 0.5 * mug.height, 0.0], rgba=colour, **contact)
    if handle is not None:
        u = np.array([math.cos(handle), math.sin(handle), 0.0])
        half = 0.5 * mug.handle_span
        r_out = mug.radius + mug.handle_offset
        segments = [
            (mug.radius - 0.002, r_out, -half, -half),
            (r_out, r_out, -half, half),
            (r_out, mug.radius - 0.002, half, half),
        ]
        for k, (ra, rb, za, zb) in enumerate(segments):
            a = np.array([ra * u[0], ra * u[1], za])
            b = np.array([rb * u[0], rb * u[1], zb])
            name = f"object_handle{k}"
            body.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_CAPSULE, fromto=[*a, *b],
                          size=[mug.handle_radius, 0.0, 0.0], rgba=colour, **contact)
            geoms.append(name)
    feet = support_feet(mug, rot) if (support and fixture == "free") else []
    if feet:
        sup = spec.worldbody.add_body(name=MUG_SUPPORT_BODY, pos=[0.0, 0.0, 0.0])
        for k, (p, n) in enumerate(feet):
            centre = p - _FOOT_RADIUS * n  # flush with the surface: touches the pad tangent at p
            body.add_geom(name=f"object_foot{k}", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[_FOOT_RADIUS, 0, 0],
                          pos=list(centre), contype=_SUPPORT_BIT, conaffinity=_SUPPORT_BIT, group=3,
                          rgba=[0.3, 0.3, 0.3, 0.0], **rest)
            pw = rot @ p + pos
            nw = rot @ n
            pad_c = pw + 0.5 * _PAD_THICKNESS * nw
            sup.add_geom(name=f"mug_support_pad{k}", type=mujoco.mjtGeom.mjGEOM_BOX, pos=list(pad_c),
                         quat=_quat_z_to(nw), size=[0.006, 0.006, 0.5 * _PAD_THICKNESS],
                         contype=_SUPPORT_BIT, conaffinity=_SUPPORT_BIT, rgba=[0.45, 0.35, 0.25, 1.0], **rest)
            if floor_z is not None and pad_c[2] - floor_z > 0.01:  # a post down to the floor (drawn only)
                top = pad_c + 0.5 * _PAD_THICKNESS * nw
                sup.add_geom(name=f"mug_support_post{k}", type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                             fromto=[top[0], top[1], top[2] - 0.002, top[0], top[1], floor_z],
                             size=[0.003, 0.0, 0.0], contype=0, conaffinity=0, density=0.0,
                             rgba=[0.45, 0.35, 0.25, 1.0], group=1)
            geoms.append(f"object_foot{k}")
    return ObjectReplica(body=OBJECT_BODY, joint=joint_name, geoms=tuple(geoms), pad_sites=(), pad_sensors=())


@dataclass(frozen=True)
class CfiFrame:
    """Torque origin (3,) [m] (object frame) and radius r [m] (λ = 1/r) of a CFI on the object."""

    torque_origin: NDArray[np.float64]
    radius: float


def cfi_frame(layout: Any) -> Any:
    """Where the CFI of the robot's contacts on the object of ``layout`` is taken.

    An instrumented object (the prism): the layout itself (its torque origin and radius). A glove
    layout (sensors on the hand): the mug's centre and ``r_max`` (:meth:`MugGeometry.r_max`), the
    λ the tactile targets used (the glove's own map of the hand is not the object).
    """
    if not is_glove_layout(layout):
        return layout
    mug = MugGeometry.from_object(layout.object)
    return CfiFrame(torque_origin=np.zeros(3), radius=mug.r_max)
