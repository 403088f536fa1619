"""Result of a grasp-force optimisation: the contact forces and how well they do their job."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = ["ContactForces"]


class ContactForces(NamedTuple):
    """Contact forces found by :func:`pbd.control.optimal_contact_forces`.

    Attributes
    ----------
    forces:
        ``(M, 3)`` [N] force each contact applies to the object, world frame.
    status:
        ``"optimal"`` when the QP was solved; ``"best_effort"`` for the least-violation
        (slack) solution carried by :class:`pbd.errors.InfeasibleTargetError`.
    residual:
        ``‖G f − w‖_∞`` [N or N·m], the wrench error of ``forces``.
    cost:
        Value of the objective ``‖f − f_ref‖²_W + ε‖f‖²`` at ``forces`` [N²].
    solver:
        Name of the QP solver (qpsolvers naming) that produced ``forces``.
    moments:
        ``(M,)`` [N·m] torsional moment of each contact about its normal for soft-finger contacts
        (``contact_model="soft"``), ``None`` for point contacts.
    """

    forces: np.ndarray
    status: str
    residual: float
    cost: float
    solver: str
    moments: np.ndarray | None = None

    @property
    def n_contacts(self) -> int:
        """Number of contacts ``M``."""
        return int(self.forces.shape[0])
