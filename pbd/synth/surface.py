"""Where a synthetic hand touches an object of any shape: the grasps' geometry on an inferred object.

The grasps of :mod:`pbd.synth.grasps` are hand shapes written for Matsuo's hexagonal prism:
each contact has a ``face`` (0..5, relative to the grasp's base face), a height ``z`` along the
axis from the device's centre and a ``lateral`` offset. :class:`GraspSurface` places the same hand
shapes on the object of any layout (:func:`pbd.objects.object_of_layout`):

* **directions**: face f of a grasp on base face b is the azimuth ``60° (b' + f)`` about the
  object's axis, with the base turned to the object's own faces: ``b' = 6 round(b n / 6) / n``
  for a prism or box of n side faces, ``b`` for a cylinder or any other shape (a hand closes
  around the axis the same way, whatever the section); on a prism the contact then lies on the
  side face whose normal is nearest that azimuth;
* **heights**: measured from the middle of the pads' span along the axis, scaled by
  ``min(1, h / 93.4 mm)`` (``h`` the half span; 93.4 mm is the device's) so that a grasp stays on
  a shorter object, and clipped to the span;
* **pad loading**: pad j carries ``w_j = exp(-|p - p_j|^2 / (2 s^2))`` of the contact at surface
  point p (``s^2 = spread^2 + a_pad^2``), for pads whose normal is within 35° of the surface normal
  at p (the pads of the touched face), shared as ``F w_j / max(1, Σ w)``; on the device's faces this
  is exactly :func:`pbd.synth.grasps.footprint`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pbd.objects import ConvexPrism, ObjectShape, object_of_layout, pad_radius
from pbd.sensing.layout import SensorLayout

__all__ = ["REFERENCE_HALF_SPAN", "GraspSurface"]

REFERENCE_HALF_SPAN = 0.09342
"""[m] half the pads' span along the axis on Matsuo's device (outermost pads at ±93.4 mm)."""
_SAME_FACE = math.cos(math.radians(35.0))


@dataclass(eq=False)
class GraspSurface:
    """The grasps' geometry on the object of ``layout`` (see the module docstring)."""

    layout: SensorLayout
    shape: ObjectShape

    @classmethod
    def of(cls, layout: SensorLayout) -> GraspSurface:
        """From a layout (its object: explicit entry or inferred)."""
        return cls(layout, object_of_layout(layout))

    def __post_init__(self) -> None:
        z = self.shape.to_local(self.layout.positions)[:, 2]
        self.z_lo, self.z_hi = float(z.min()), float(z.max())
        self.z_mid = 0.5 * (self.z_lo + self.z_hi)
        half = 0.5 * (self.z_hi - self.z_lo)
        self.z_scale = min(1.0, half / REFERENCE_HALF_SPAN) if half > 0 else 0.0
        self.pad_r = pad_radius(self.layout)
        # azimuth of the first pad: face 0 of a grasp starts on the face of the layout's first side pad
        loc_n = self.layout.normals @ self.shape.rotation
        side = np.flatnonzero(np.abs(loc_n[:, 2]) < 0.5)
        first = loc_n[side[0]] if len(side) else np.array([1.0, 0.0, 0.0])
        self.phase = math.atan2(first[1], first[0])
        self.n_faces = self.shape.n_faces if isinstance(self.shape, ConvexPrism) else 0

    def base_azimuth(self, base_face: int) -> float:
        """Azimuth [rad] of a grasp's base face ``base_face`` (0..5) on this object."""
        if self.n_faces:
            k = round(base_face * self.n_faces / 6.0)
            return self.phase + 2.0 * math.pi * k / self.n_faces
        return self.phase + math.pi / 3.0 * base_face

    def height(self, z: float) -> float:
        """Local axial coordinate [m] of a grasp height ``z`` (device frame)."""
        return float(np.clip(self.z_mid + self.z_scale * z, self.z_lo, self.z_hi))

    def place(self, contact: Any, base_face: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Surface point (3,) [m] and outward normal (3,) of a contact (layout frame)."""
        az = self.base_azimuth(base_face) + math.pi / 3.0 * contact.face
        if self.n_faces:  # onto the side face whose normal is nearest
            az0 = self.shape.face_azimuths  # type: ignore[attr-defined]
            d = np.angle(np.exp(1j * (az0 - az)))
            az = float(az0[int(np.argmin(np.abs(d)))])
        z = self.height(contact.z)
        p, n = self.shape.surface_point(az, z)
        if contact.lateral:
            t = np.cross(self.shape.axis, n)
            t /= max(float(np.linalg.norm(t)), 1e-12)
            p, n = self.shape.closest_point(p + contact.lateral * t)
        return p, n

    def footprint(self, contact: Any, base_face: int) -> NDArray[np.float64]:
        """(N,) share of a unit normal force of ``contact`` carried by each pad (sum <= 1)."""
        p, n = self.place(contact, base_face)
        s2 = contact.spread**2 + self.pad_r**2
        d2 = np.sum((self.layout.positions - p) ** 2, axis=1)
        w = np.where(self.layout.normals @ n > _SAME_FACE, np.exp(-d2 / (2.0 * s2)), 0.0)
        return w / max(1.0, float(w.sum()))

    def footprints(self, contacts: Any, base_face: int) -> NDArray[np.float64]:
        """(C, N) pad forces [N] of each contact at its nominal force."""
        rows = [c.force * self.footprint(c, base_face) for c in contacts]
        return np.stack(rows) if rows else np.zeros((0, self.layout.n_sensors))

    def faces(self, contacts: Any, base_face: int) -> list[str]:
        """Sorted surface labels (the object's face names) the contacts touch."""
        labels = set()
        for c in contacts:
            p, _ = self.place(c, base_face)
            i = int(np.argmin(np.sum((self.layout.positions - p) ** 2, axis=1)))
            labels.add(self.shape.pads.get(self.layout.names[i], "surface"))
        return sorted(labels)
