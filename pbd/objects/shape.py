"""The common interface of an object's geometry: :class:`ObjectShape`.

Every shape is defined in its own *local frame* (centre at the origin, axis z) and placed in the
layout's frame (the frame of the sensor positions) by ``centre`` (3,) [m] and ``rotation`` (3, 3)
(local -> layout; column 2 is the axis). What the planner, the scene and the demonstrator use:

* ``closest_point(p) -> (point, outward normal)`` for points (..., 3) in the layout frame;
* ``sample_surface(n, rng) -> (points (n, 3), normals (n, 3))``, uniform over the area;
* ``axis``, ``centre``, ``size`` (extents (3,) along the local axes [m]), ``r_max``;
* ``mass`` [kg], ``inertia`` (3, 3) about the centre of mass [kg m^2] (layout frame), ``com`` (3,);
* ``triangles()`` (vertices (V, 3), faces (F, 3)) for the replica's mesh, layout frame;
* ``pads``: sensor name -> the surface it lies on ("face3", "side", "top", ...), set by
  :func:`pbd.objects.infer_object` / :func:`pbd.objects.object_of_layout`.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pbd.errors import LayoutError

__all__ = ["DEFAULT_DENSITY", "ObjectShape", "frame_from_axis"]

DEFAULT_DENSITY = 1000.0
"""[kg/m^3] mass density assumed when neither the layout nor the user gives a mass (plastic ~ 1000-1400)."""


def frame_from_axis(axis: ArrayLike, x_hint: ArrayLike | None = None) -> NDArray[np.float64]:
    """Rotation (3, 3) whose third column is the unit ``axis`` (first column towards ``x_hint``)."""
    z = np.asarray(axis, dtype=np.float64)
    z = z / np.linalg.norm(z)
    hint = np.asarray(x_hint, dtype=np.float64) if x_hint is not None else None
    if hint is None or np.linalg.norm(hint - np.dot(hint, z) * z) < 1e-9:
        hint = np.eye(3)[int(np.argmin(np.abs(z)))]
    x = hint - np.dot(hint, z) * z
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


def _positive(value: Any, what: str) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise LayoutError(f"object {what} must be a positive number [SI], got {value!r}") from None
    if not (math.isfinite(v) and v > 0):
        raise LayoutError(f"object {what} must be a positive number [SI], got {value!r}")
    return v


@dataclass(eq=False)
class ObjectShape(ABC):
    """Base of every object geometry (see the module docstring).

    Attributes
    ----------
    centre : ndarray, (3,)
        Local origin in the layout frame [m].
    rotation : ndarray, (3, 3)
        Local -> layout frame; column 2 is the axis.
    mass : float or None
        [kg]; None: :data:`DEFAULT_DENSITY` times the volume.
    name : str
    pads : dict
        Sensor name -> surface label.
    """

    centre: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))
    rotation: NDArray[np.float64] = field(default_factory=lambda: np.eye(3))
    mass: float | None = None
    name: str = "object"
    pads: dict[str, str] = field(default_factory=dict)

    kind = "shape"

    def __post_init__(self) -> None:
        self.centre = np.asarray(self.centre, dtype=np.float64).reshape(3)
        rot = np.asarray(self.rotation, dtype=np.float64).reshape(3, 3)
        if not (np.all(np.isfinite(self.centre)) and np.allclose(rot.T @ rot, np.eye(3), atol=1e-6)):
            raise LayoutError(f"object {self.name!r}: centre must be 3 finite numbers and rotation orthonormal")
        if np.linalg.det(rot) < 0:
            rot = rot.copy()
            rot[:, 0] *= -1.0
        self.rotation = rot
        if self.mass is not None:
            self.mass = _positive(self.mass, f"{self.name!r} mass")

    # ------------------------------------------------------------ local geometry (subclasses)
    @abstractmethod
    def _closest_local(self, p: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Closest surface points and outward normals of local points (K, 3)."""

    @abstractmethod
    def _triangles_local(self) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
        """Closed triangle mesh (vertices (V, 3), faces (F, 3), counter-clockwise seen from outside)."""

    @abstractmethod
    def _mass_properties_local(self) -> tuple[float, NDArray[np.float64], NDArray[np.float64]]:
        """Volume [m^3], centre of mass (3,) and inertia per unit mass (3, 3) about it, local frame."""

    @abstractmethod
    def _sample_local(self, n: int, rng: np.random.Generator) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """N points uniform over the surface area and their outward normals, local frame."""

    @abstractmethod
    def params(self) -> dict[str, Any]:
        """The shape's own parameters (JSON-ready), without pose and mass."""

    # ------------------------------------------------------------ the interface
    @property
    def axis(self) -> NDArray[np.float64]:
        """Unit axis (3,) in the layout frame (the prism / cylinder axis, the box's longest side)."""
        return self.rotation[:, 2].copy()

    @property
    def size(self) -> NDArray[np.float64]:
        """Extents (3,) [m] of the shape along its local x, y, z axes."""
        v, _ = self._triangles_local()
        return v.max(axis=0) - v.min(axis=0)

    @property
    def r_max(self) -> float:
        """Largest distance of a surface point from ``centre`` [m]."""
        v, _ = self._triangles_local()
        return float(np.max(np.linalg.norm(v, axis=1)))

    @property
    def volume(self) -> float:
        """[m^3]."""
        return self._mass_properties_local()[0]

    @property
    def mass_kg(self) -> float:
        """Mass [kg]: the given one, else :data:`DEFAULT_DENSITY` x volume."""
        return float(self.mass) if self.mass is not None else DEFAULT_DENSITY * self.volume

    @property
    def com(self) -> NDArray[np.float64]:
        """Centre of mass (3,) [m], layout frame (uniform density)."""
        return self.centre + self.rotation @ self._mass_properties_local()[1]

    @property
    def inertia(self) -> NDArray[np.float64]:
        """Inertia tensor (3, 3) [kg m^2] about the centre of mass, layout frame (uniform density)."""
        per_mass = self._mass_properties_local()[2]
        return self.mass_kg * (self.rotation @ per_mass @ self.rotation.T)

    def to_local(self, points: ArrayLike) -> NDArray[np.float64]:
        """Layout-frame points (..., 3) -> local frame."""
        return (np.asarray(points, dtype=np.float64) - self.centre) @ self.rotation

    def to_layout(self, points: ArrayLike) -> NDArray[np.float64]:
        """Local points (..., 3) -> layout frame."""
        return np.asarray(points, dtype=np.float64) @ self.rotation.T + self.centre

    def closest_point(self, p: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Closest surface point and outward unit normal there, for points (..., 3) [m] (layout frame)."""
        arr = np.asarray(p, dtype=np.float64)
        shape = arr.shape
        if shape[-1:] != (3,):
            raise LayoutError(f"closest_point: points must have shape (..., 3), got {shape}")
        q, n = self._closest_local(self.to_local(arr.reshape(-1, 3)))
        return self.to_layout(q).reshape(shape), (n @ self.rotation.T).reshape(shape)

    def signed_distance(self, p: ArrayLike) -> NDArray[np.float64]:
        """Distance (...) [m] of points from the surface, positive outside (along the outward normal)."""
        arr = np.asarray(p, dtype=np.float64)
        q, n = self.closest_point(arr)
        return np.einsum("...i,...i->...", arr - q, n)

    def sample_surface(self, n: int, rng: np.random.Generator) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``n`` points uniform over the surface (n, 3) [m] and their outward normals (n, 3), layout frame."""
        if int(n) != n or n < 0:
            raise LayoutError(f"sample_surface: n must be an integer >= 0, got {n!r}")
        pts, nrm = self._sample_local(int(n), rng)
        return self.to_layout(pts), nrm @ self.rotation.T

    def triangles(self) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
        """Closed triangle mesh of the surface: vertices (V, 3) [m] (layout frame), faces (F, 3)."""
        v, f = self._triangles_local()
        return self.to_layout(v), f

    def surface_point(self, azimuth: float, height: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The surface point seen from the axis at ``azimuth`` and ``height``, and its outward normal.

        ``azimuth`` [rad] is about the local z from local x, ``height`` [m] along the axis; both results
        (3,) are in the layout frame.
        """
        far = 10.0 * max(self.r_max, 1e-3)
        p = np.array([far * math.cos(azimuth), far * math.sin(azimuth), height])
        q, n = self._closest_local(p[None])
        return self.to_layout(q[0]), n[0] @ self.rotation.T

    def to_dict(self) -> dict[str, Any]:
        """The layout ``object`` entry that rebuilds this shape (:func:`pbd.objects.object_from_dict`)."""
        d: dict[str, Any] = {"kind": self.kind, **self.params()}
        d["centre"] = self.centre.tolist()
        d["axis"] = self.axis.tolist()
        d["x_axis"] = self.rotation[:, 0].tolist()
        d["mass"] = self.mass_kg
        if self.name != "object":
            d["name"] = self.name
        return d

    def describe(self) -> str:
        """One line: kind, parameters and size, for reports and errors."""
        sz = " x ".join(f"{1000 * s:.1f}" for s in self.size)
        return f"{self.kind} {self.name!r} ({sz} mm, {1000 * self.mass_kg:.0f} g)"

    def __repr__(self) -> str:
        return f"<{type(self).__name__} {self.describe()}>"
