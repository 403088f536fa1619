"""A solid circular cylinder (a mug's body, a round handle): centre at the origin, axis z.

Surfaces: ``side`` (radius r), ``bottom`` (z = -h/2), ``top``. Closest points and normals are
exact (the nearest of the three surfaces; on a rim the normal is the one of the surface reached).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pbd.errors import LayoutError
from pbd.objects.shape import ObjectShape

__all__ = ["Cylinder", "cylinder_inertia"]

_SEGMENTS = 48


def cylinder_inertia(mass: float, radius: float, height: float) -> NDArray[np.float64]:
    """Principal inertia (3,) [kg m^2] of a solid uniform cylinder about its centre (axis z).

    ``I_zz = m r^2 / 2``, ``I_xx = I_yy = m (3 r^2 + h^2) / 12``.
    """
    izz = 0.5 * mass * radius**2
    ixx = mass * (3.0 * radius**2 + height**2) / 12.0
    return np.array([ixx, ixx, izz])


@dataclass(eq=False, repr=False)
class Cylinder(ObjectShape):
    """Cylinder of ``radius`` and ``height`` [m]; default a 300 ml mug's body (41 mm, 95 mm, 0.30 kg)."""

    radius: float = 0.041
    height: float = 0.095
    mass: float | None = 0.30
    name: str = "mug"

    kind = "cylinder"

    def __post_init__(self) -> None:
        super().__post_init__()
        for key in ("radius", "height"):
            value = getattr(self, key)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise LayoutError(f"cylinder {self.name!r}: {key} must be a positive number [m], got {value!r}")

    @property
    def r_max(self) -> float:
        """Largest distance of a surface point from the centre [m] (λ = 1/r_max)."""
        return math.hypot(self.radius, 0.5 * self.height)

    @property
    def size(self) -> NDArray[np.float64]:
        """Extents (3,) [m] along the local x, y, z axes: diameter, diameter, height."""
        return np.array([2 * self.radius, 2 * self.radius, self.height])

    @classmethod
    def from_object(cls, obj: dict[str, Any] | None) -> Cylinder:
        """From a layout ``object`` of kind "cylinder"/"mug" (radius, height, mass); else the default mug."""
        if not obj or obj.get("kind") not in ("cylinder", "mug"):
            return cls()
        return cls(
            radius=float(obj.get("radius", cls.radius)),
            height=float(obj.get("height", cls.height)),
            mass=float(obj.get("mass", 0.30)),
            name=str(obj.get("name", obj.get("kind"))),
        )

    def _closest_local(self, p: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        r, h = self.radius, 0.5 * self.height
        rho = np.hypot(p[:, 0], p[:, 1])
        safe = np.where(rho > 1e-12, rho, 1.0)
        u = np.where(rho[:, None] > 1e-12, np.column_stack([p[:, 0] / safe, p[:, 1] / safe]), [[1.0, 0.0]])
        z = np.clip(p[:, 2], -h, h)
        side = np.column_stack([r * u, z])
        rc = np.minimum(rho, r)[:, None] * u
        caps = [np.column_stack([rc, np.full(len(p), s * h)]) for s in (-1.0, 1.0)]
        cands = np.stack([side, *caps])  # (3, K, 3)
        normals = np.stack(
            [
                np.column_stack([u, np.zeros(len(p))]),
                np.tile([0.0, 0.0, -1.0], (len(p), 1)),
                np.tile([0.0, 0.0, 1.0], (len(p), 1)),
            ]
        )
        d = np.linalg.norm(cands - p[None], axis=2)
        j = np.argmin(d, axis=0)
        rows = np.arange(len(p))
        return cands[j, rows], normals[j, rows]

    def surface_of(self, p: NDArray[np.float64]) -> list[str]:
        """The surface ("side", "bottom" or "top") nearest to each layout-frame point (K, 3)."""
        _, n = self._closest_local(self.to_local(np.asarray(p).reshape(-1, 3)))
        return ["bottom" if nz < -0.5 else "top" if nz > 0.5 else "side" for nz in n[:, 2]]

    def _triangles_local(self) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
        k = _SEGMENTS
        th = 2 * math.pi * np.arange(k) / k
        ring = np.column_stack([self.radius * np.cos(th), self.radius * np.sin(th)])
        h = 0.5 * self.height
        v = np.vstack([np.column_stack([ring, np.full(k, -h)]), np.column_stack([ring, np.full(k, h)])])
        tris = []
        for i in range(k):
            j = (i + 1) % k
            tris += [[i, j, k + j], [i, k + j, k + i]]
        for i in range(1, k - 1):
            tris += [[0, i + 1, i], [k, k + i, k + i + 1]]
        return v, np.array(tris, dtype=np.int64)

    def _mass_properties_local(self) -> tuple[float, NDArray[np.float64], NDArray[np.float64]]:
        vol = math.pi * self.radius**2 * self.height
        return vol, np.zeros(3), np.diag(cylinder_inertia(1.0, self.radius, self.height))

    def _sample_local(self, n: int, rng: np.random.Generator) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        r, h = self.radius, self.height
        a_side, a_cap = 2 * math.pi * r * h, math.pi * r**2
        which = rng.choice(3, size=n, p=np.array([a_side, a_cap, a_cap]) / (a_side + 2 * a_cap))
        th = rng.uniform(0, 2 * math.pi, n)
        rho = np.where(which == 0, r, r * np.sqrt(rng.random(n)))
        z = np.where(which == 0, rng.uniform(-h / 2, h / 2, n), np.where(which == 1, -h / 2, h / 2))
        pts = np.column_stack([rho * np.cos(th), rho * np.sin(th), z])
        nrm = np.where(
            (which == 0)[:, None],
            np.column_stack([np.cos(th), np.sin(th), np.zeros(n)]),
            np.column_stack([np.zeros(n), np.zeros(n), np.where(which == 1, -1.0, 1.0)]),
        )
        return pts, nrm

    def params(self) -> dict[str, Any]:
        """The shape's own parameters (JSON-ready), without pose and mass."""
        return {"radius": self.radius, "height": self.height}
