"""The mug of Faria's glove tasks: a cylinder (axis z, centre at the origin) with a handle.

Geometry only (no simulator): :class:`MugGeometry`, the default :data:`MUG`, where the mug rests
(:func:`support_feet`), where its handle goes (:func:`handle_angle`), and the frame in which the
CFI of contacts on it is taken (:func:`cfi_frame`). The MuJoCo body is built by
:func:`pbd.robot.mug.add_mug`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pbd.errors import LayoutError, SceneError, unknown_choice
from pbd.objects.cylinder import Cylinder
from pbd.objects.mount import is_hand_mounted
from pbd.sensing.layout import SensorLayout

__all__ = [
    "HELD_OBJECTS",
    "MUG",
    "CfiFrame",
    "MugGeometry",
    "cfi_frame",
    "handle_angle",
    "held_object_name",
    "support_feet",
]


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

    def cylinder(self) -> Cylinder:
        """The mug's body as a :class:`pbd.objects.Cylinder` (what the tactile targets plan on)."""
        return Cylinder(radius=self.radius, height=self.height, mass=self.mass, name=self.name)


MUG = MugGeometry()
"""The default mug: r = 41 mm, h = 95 mm, 0.30 kg (a common 300 ml mug)."""

HELD_OBJECTS: dict[str, MugGeometry] = {"mug": MUG}
"""Objects a glove demo can name as held (``--object``), by name."""


def held_object_name(layout: SensorLayout, override: str | None = None) -> str:
    """Name of the object a hand-mounted layout held: ``override``, else ``object.held``, else "mug"."""
    obj = getattr(layout, "object", None) or {}
    held = override or obj.get("held") or "mug"
    if held not in HELD_OBJECTS:
        raise LayoutError(unknown_choice("held object", held, sorted(HELD_OBJECTS)))
    return str(held)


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


def support_feet(
    mug: MugGeometry, rotation: ArrayLike, *, cradle_angle: float = math.radians(40.0)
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


@dataclass(frozen=True)
class CfiFrame:
    """Torque origin (3,) [m] (object frame) and radius r [m] (λ = 1/r) of a CFI on the object."""

    torque_origin: NDArray[np.float64]
    radius: float


def cfi_frame(layout: SensorLayout) -> SensorLayout | CfiFrame:
    """Where the CFI of the robot's contacts on the object of ``layout`` is taken.

    Object-mounted sensors: the layout itself (its torque origin and radius). Hand-mounted sensors
    (a glove): the held mug's centre and ``r_max`` (:meth:`MugGeometry.r_max`), the λ the tactile
    targets used (the glove's own map of the hand is not the object).
    """
    if not is_hand_mounted(layout):
        return layout
    mug = MugGeometry.from_object(layout.object)
    return CfiFrame(torque_origin=np.zeros(3), radius=mug.r_max)
