"""The record of one controller step (:attr:`GraspForceController.last`), overwritten in place."""

from __future__ import annotations

import numpy as np

__all__ = ["ControllerStep"]


class ControllerStep:
    """What the controller did in its last :meth:`GraspForceController.step`.

    One record per controller, **overwritten in place by every step** (no allocation per step):
    read it right after the step, or keep a snapshot with :meth:`copy`. Only ``tau`` is a new
    array each step (the one :meth:`~GraspForceController.step` returned).

    Attributes
    ----------
    t:
        Time of the step [s].
    tau:
        ``(n,)`` [N·m] commanded torques (``hand.joint_names`` order).
    forces:
        ``(M, 3)`` [N] commanded contact forces (world frame; zero for inactive contacts).
    targets:
        ``(M, 3)`` [N] ramped targets ``f*(t)`` the QP tracked.
    contact_points:
        ``(M, 3)`` [m] points the Jacobians were taken at.
    active:
        ``(M,)`` bool, contacts under force control this step.
    status:
        ``"optimal"``/``"inaccurate"`` (QP solved), a solver failure code (fallback taken),
        ``"invalid_input"`` (non-finite q/dq: zero torque) or ``"invalid_torque"`` (the torque law
        overflowed: zero torque).
    fallback:
        Was the fallback used?
    solve_time:
        Wall time of the QP update + solve [s].
    saturated:
        Did the final clip to ±``torque_limit`` change any joint torque?
    """

    __slots__ = (
        "active",
        "contact_points",
        "fallback",
        "forces",
        "saturated",
        "solve_time",
        "status",
        "t",
        "targets",
        "tau",
    )

    def __init__(
        self,
        t: float,
        tau: np.ndarray,
        forces: np.ndarray,
        targets: np.ndarray,
        contact_points: np.ndarray,
        active: np.ndarray,
        status: str,
        fallback: bool,
        solve_time: float,
        saturated: bool,
    ) -> None:
        self.t = t
        self.tau = tau
        self.forces = forces
        self.targets = targets
        self.contact_points = contact_points
        self.active = active
        self.status = status
        self.fallback = fallback
        self.solve_time = solve_time
        self.saturated = saturated

    def copy(self) -> ControllerStep:
        """A snapshot that later steps do not overwrite (arrays copied)."""
        return ControllerStep(
            self.t,
            self.tau.copy(),
            self.forces.copy(),
            self.targets.copy(),
            self.contact_points.copy(),
            self.active.copy(),
            self.status,
            self.fallback,
            self.solve_time,
            self.saturated,
        )

    def __repr__(self) -> str:
        return (
            f"ControllerStep(t={self.t!r}, status={self.status!r}, fallback={self.fallback!r}, "
            f"saturated={self.saturated!r}, solve_time={self.solve_time!r}, active={self.active.tolist()!r})"
        )
