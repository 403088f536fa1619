"""Wall time per part of the execution loop (:class:`ExecutionTimers`), for benchmarks."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["ExecutionTimers"]


@dataclass(slots=True)
class ExecutionTimers:
    """Wall time [s] accumulated per part of the control loop.

    Attributes
    ----------
    controller : float
        The controller's ``step``.
    qp : float
        The QP solve time the controller reports (part of ``controller``).
    mj_step : float
        The simulator steps.
    contacts : float
        Reading the fingertip contact forces after each step.
    """

    controller: float = 0.0
    qp: float = 0.0
    mj_step: float = 0.0
    contacts: float = 0.0

    def add_to(self, timers: dict[str, float], *, loop: float, steps: int) -> None:
        """Add these times, the whole ``loop`` [s] and the number of ``steps`` to ``timers`` (keys as the fields)."""
        for key, value in (
            ("controller", self.controller),
            ("qp", self.qp),
            ("mj_step", self.mj_step),
            ("contacts", self.contacts),
            ("loop", loop),
            ("steps", float(steps)),
        ):
            timers[key] = timers.get(key, 0.0) + value
