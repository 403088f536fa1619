"""The one shape of every object replica builder: a body, its fixture, its geoms, its pads.

Each builder of :mod:`pbd.robot.objects` (:func:`~pbd.robot.objects.add_prism_replica`,
:func:`~pbd.robot.objects.add_object_replica`) and :mod:`pbd.robot.mug`
(:func:`~pbd.robot.mug.add_mug`) takes the pose (``pos``, ``quat``) and the keywords of
:class:`ReplicaOptions` (``fixture``, ``hinge_damping``, ``friction``, ``solref``, ``solimp``: typed
as :class:`ReplicaKeywords`, one default each, the dataclass field's), and runs the same steps, built here:

1. :class:`ReplicaOptions`: the options, the fixture one of :data:`FIXTURES` (:func:`check_fixture`);
2. :func:`add_object_body`: body ``object`` at its pose with explicit mass properties and the
   fixture's joint (free joint ``object_free``, hinge ``object_hinge`` with viscous damping, or none);
3. collision geoms with :func:`contact_geom_kwargs` (the scene's fingertip contact parameters),
   hidden (:data:`HIDDEN_GEOM`) where a visual mesh (:func:`add_visual_geom`) is drawn instead;
4. :func:`add_pads`: one touch-sensor pad per layout sensor (none for the glove tasks' mug);
5. an :class:`ObjectReplica` naming what was added.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, ClassVar, TypedDict

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from pbd.errors import SceneError, unknown_choice
from pbd.params import Params
from pbd.sensing import SensorLayout

__all__ = [
    "DEFAULT_FRICTION",
    "DEFAULT_HINGE_DAMPING",
    "DEFAULT_SOLIMP",
    "DEFAULT_SOLREF",
    "FIXTURES",
    "HIDDEN_GEOM",
    "OBJECT_BODY",
    "PAD_SITE_HALF_HEIGHT",
    "ObjectReplica",
    "ReplicaKeywords",
    "ReplicaOptions",
    "add_object_body",
    "add_pads",
    "add_visual_geom",
    "check_fixture",
    "contact_geom_kwargs",
    "quat_z_to",
]

OBJECT_BODY = "object"
FIXTURES = ("free", "hinge", "fixed")
"""How the object is held: a free body, a hinge about its axis, or welded to the world."""
PAD_SITE_HALF_HEIGHT = 0.005
"""Half thickness of a pad's sensing volume across the face [m]: holds the contact point (mid-penetration)
of a pressing fingertip, ~0.4 mm deep at 5 N for the Allegro tip with the default contact softness."""
DEFAULT_FRICTION = (0.8, 0.005, 0.0001)
"""Sliding, torsional, rolling friction of fingertips and object (MuJoCo combines a pair by maximum)."""
DEFAULT_SOLREF = (0.02, 1.0)
"""Contact time constant [s] and damping ratio of fingertips and object (MuJoCo's default)."""
DEFAULT_SOLIMP = (0.9, 0.95, 0.001, 0.5, 2.0)
"""Contact impedance of fingertips and object (MuJoCo's default)."""
DEFAULT_HINGE_DAMPING = 0.005
"""Viscous damping [N m s/rad] of the hinge fixture of a scene's object."""
HIDDEN_GEOM: dict[str, Any] = {"rgba": [0.72, 0.6, 0.3, 0.0], "density": 0.0, "group": 3}
"""Style of a collision geom under a visual mesh: invisible, massless, in group 3."""
_VISUAL_RGBA = [0.78, 0.65, 0.32, 1.0]


@dataclass(frozen=True)
class ObjectReplica:
    """Names of what a replica builder put in the spec.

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


def check_fixture(fixture: str) -> str:
    """``fixture`` if it is one of :data:`FIXTURES`; SceneError listing them otherwise."""
    if fixture not in FIXTURES:
        raise SceneError(unknown_choice("object fixture", fixture, FIXTURES))
    return fixture


class ReplicaKeywords(TypedDict, total=False):
    """The keywords of :class:`ReplicaOptions` as a replica builder takes them (``**options``)."""

    fixture: str
    hinge_damping: float
    friction: tuple[float, float, float]
    solref: tuple[float, float]
    solimp: tuple[float, float, float, float, float]


@dataclass(frozen=True)
class ReplicaOptions(Params):
    """How a replica is held and how its collision geoms touch (the keywords of every builder).

    Attributes
    ----------
    fixture : {"free", "hinge", "fixed"}
        Free body, hinge about the object's axis through its centre, or welded to the world.
    hinge_damping : float
        Viscous damping of the hinge fixture [N m s/rad].
    friction : (3,)
        Sliding, torsional, rolling friction of the object's geoms (the scene's fingertips').
    solref : (2,)
        Contact time constant [s] and damping ratio.
    solimp : (5,)
        MuJoCo's contact impedance parameters.
    """

    what: ClassVar[str] = "replica option"

    fixture: str = "free"
    hinge_damping: float = DEFAULT_HINGE_DAMPING
    friction: tuple[float, float, float] = DEFAULT_FRICTION
    solref: tuple[float, float] = DEFAULT_SOLREF
    solimp: tuple[float, float, float, float, float] = DEFAULT_SOLIMP

    def __post_init__(self) -> None:
        check_fixture(self.fixture)

    def contact(self) -> dict[str, Any]:
        """``add_geom`` keywords of a colliding geom of the replica (:func:`contact_geom_kwargs`)."""
        return contact_geom_kwargs(self.friction, self.solref, self.solimp)


def contact_geom_kwargs(friction: Sequence[float], solref: Sequence[float], solimp: Sequence[float]) -> dict[str, Any]:
    """``add_geom`` keywords of a colliding replica geom: the contact parameters, condim 4 (torsional friction)."""
    return {"friction": list(friction), "solref": list(solref), "solimp": list(solimp), "condim": 4}


def add_object_body(
    spec: mujoco.MjSpec,
    *,
    pos: ArrayLike,
    quat: ArrayLike,
    mass: float,
    inertia: ArrayLike,
    com: ArrayLike | None = None,
    options: ReplicaOptions,
    hinge_axis: ArrayLike = (0.0, 0.0, 1.0),
    hinge_pos: ArrayLike | None = None,
) -> tuple[mujoco.MjsBody, str | None]:
    """Add body :data:`OBJECT_BODY` at pose (pos (3,) [m], quat wxyz (4,)) with its mass and fixture joint.

    Parameters
    ----------
    mass : float
        [kg].
    inertia : (3,) or (3, 3) [kg m^2]
        Principal moments about the centre of mass along the body axes, or the full tensor there.
    com : (3,) [m], optional
        Centre of mass in the body frame (default the origin).
    options : ReplicaOptions
        Its ``fixture``: free joint ``object_free``; hinge ``object_hinge`` about ``hinge_axis`` through
        ``hinge_pos`` (body frame, default its origin) with ``options.hinge_damping`` [N m s/rad]; or
        welded (no joint).

    Returns
    -------
    body : mujoco.MjsBody
    joint : str or None
        The joint's name; None when fixed.
    """
    body = spec.worldbody.add_body(name=OBJECT_BODY, pos=list(np.asarray(pos)), quat=list(np.asarray(quat)))
    body.mass = mass
    tensor = np.asarray(inertia, dtype=np.float64)
    if tensor.shape == (3, 3):
        body.ipos = list(np.asarray(com if com is not None else np.zeros(3)))
        body.fullinertia = [tensor[0, 0], tensor[1, 1], tensor[2, 2], tensor[0, 1], tensor[0, 2], tensor[1, 2]]
    else:
        body.inertia = list(tensor)
        body.ipos = [0.0, 0.0, 0.0] if com is None else list(np.asarray(com))
        body.iquat = [1.0, 0.0, 0.0, 0.0]
    body.explicitinertial = True
    return body, _add_fixture_joint(body, options.fixture, options.hinge_damping, hinge_axis, hinge_pos)


def _add_fixture_joint(
    body: mujoco.MjsBody, fixture: str, hinge_damping: float, axis: ArrayLike, pos: ArrayLike | None
) -> str | None:
    """The joint of ``fixture`` on the object body; its name, None when fixed."""
    if fixture == "free":
        body.add_freejoint(name="object_free")
        return "object_free"
    if fixture == "hinge":
        extra = {} if pos is None else {"pos": list(np.asarray(pos))}
        hinge = body.add_joint(
            name="object_hinge", type=mujoco.mjtJoint.mjJNT_HINGE, axis=list(np.asarray(axis)), **extra
        )
        hinge.damping = [hinge_damping, 0.0, 0.0]
        return "object_hinge"
    return None


def add_visual_geom(body: mujoco.MjsBody, meshname: str) -> None:
    """The drawn surface of the object (``object_visual``): mesh ``meshname``, no collision, no mass, group 1."""
    body.add_geom(
        name="object_visual",
        type=mujoco.mjtGeom.mjGEOM_MESH,
        meshname=meshname,
        contype=0,
        conaffinity=0,
        density=0.0,
        rgba=_VISUAL_RGBA,
        group=1,
    )


def quat_z_to(n: NDArray[np.float64]) -> NDArray[np.float64]:
    """Unit quaternion (w, x, y, z) rotating +z onto unit vector n (3,)."""
    z = np.array([0.0, 0.0, 1.0])
    c = float(np.dot(z, n))
    if c < -1.0 + 1e-12:
        return np.array([0.0, 1.0, 0.0, 0.0])
    axis = np.cross(z, n)
    q = np.array([1.0 + c, *axis])
    return q / np.linalg.norm(q)


def add_pads(
    spec: mujoco.MjSpec, body: mujoco.MjsBody, layout: SensorLayout, pad_r: float
) -> tuple[list[str], list[str]]:
    """One sensing site (cylinder along the outward normal), visual disc and touch sensor per sensor.

    Parameters
    ----------
    pad_r : float
        Pad radius [m].

    Returns
    -------
    sites, sensors : list of str, (N,)
        Site and touch-sensor names, in layout order.
    """
    sites, sensors = [], []
    for i, name in enumerate(layout.names):
        p = np.asarray(layout.positions[i], dtype=np.float64)
        pad_quat = list(quat_z_to(np.asarray(layout.normals[i], dtype=np.float64)))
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
