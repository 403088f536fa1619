"""A rectangular box: a prism over a rectangle.

Faces ``face0`` (+x) ``face1`` (+y) ``face2`` (-x) ``face3`` (-y), ``bottom`` (-z) and ``top`` (+z)
in its local frame (centre at the origin).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pbd.errors import LayoutError
from pbd.objects.prism import ConvexPrism

__all__ = ["Box"]


@dataclass(eq=False, repr=False)
class Box(ConvexPrism):
    """Box of side lengths ``dims`` (3,) [m] along its local x, y, z."""

    dims: NDArray[np.float64] = field(default_factory=lambda: np.array([0.05, 0.05, 0.1]))

    kind = "box"

    def __post_init__(self) -> None:
        d = np.asarray(self.dims, dtype=np.float64).reshape(-1)
        if d.shape != (3,) or not np.all(np.isfinite(d) & (d > 0)):
            raise LayoutError(f"box {self.name!r}: size must be 3 positive numbers [m], got {self.dims!r}")
        self.dims = d
        hx, hy = 0.5 * d[0], 0.5 * d[1]
        # vertices so that edge k has normal +x, +y, -x, -y
        self.polygon = np.array([[hx, -hy], [hx, hy], [-hx, hy], [-hx, -hy]])
        self.height = float(d[2])
        super().__post_init__()

    def params(self) -> dict[str, Any]:
        """The shape's own parameters (JSON-ready), without pose and mass."""
        return {"size": self.dims.tolist()}
