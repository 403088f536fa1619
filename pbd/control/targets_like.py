"""What the controller reads of a force target (control does not import :mod:`pbd.targets`)."""

from __future__ import annotations

from typing import Protocol

import numpy as np

__all__ = ["TargetsLike"]


class TargetsLike(Protocol):
    """A set of per-fingertip force targets, e.g. :class:`pbd.targets.PrimitiveTargets`.

    Besides the two attributes below the controller reads, when present, ``points`` (or
    ``positions``) ``(M, 3)`` [m], the planned contact points, and ``active`` ``(M,)`` bool, the
    contacts under force control (default: those with a non-zero force); see
    :meth:`pbd.control.GraspForceController.set_targets`.
    """

    @property
    def forces(self) -> np.ndarray:
        """``(M, 3)`` [N] force each fingertip should apply to the object, world frame."""
        ...

    @property
    def normals(self) -> np.ndarray:
        """``(M, 3)`` unit inward normals (into the object), world frame."""
        ...
