"""Tuning parameters of an execution (:class:`ExecutionParams`) and the scene default of the pipeline."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

from pbd.errors import ConfigError, shorten
from pbd.params import Params, check_number

__all__ = ["HINGE_DAMPING", "ExecutionParams"]

HINGE_DAMPING = 0.05
"""Viscous damping of the hinge [N m s/rad]: a screw turning in its thread. A 0.1 N tangential
tracking error at the prism's face (21.7 mm) turns it at ~0.04 rad/s, visible in the grasp-health
figures; with the scene's default 0.005 the prism is almost free and drifts under any imbalance."""


@dataclass(frozen=True)
class ExecutionParams(Params):
    """Rates, time base and free-motion gains of :func:`pbd.execution.execute`; one default per parameter.

    Attributes
    ----------
    time_scale : float
        Execution time per demo time (> 0; 2 runs twice as slowly).
    control_rate : float
        Control rate [Hz] (> 0); a whole number of simulator steps per control step.
    pad_rate : float or None
        Rate of the pad readings [Hz] (> 0); None: the demo's (``sequence.rate``, else the
        layout's ``object.rate_hz``, else 33 Hz).
    free_motion_gains : (float, float)
        Posture gains ``(kp, kd)`` [N m/rad], [N m s/rad] (>= 0) while no fingertip is under force
        control (approach, contact, retract, open): stiff enough to follow the planned motion
        within a millimetre or so; force phases use the controller's own gains.
    """

    what: ClassVar[str] = "execution parameter"

    time_scale: float = 1.0
    control_rate: float = 1000.0
    pad_rate: float | None = None
    free_motion_gains: tuple[float, float] = (3.0, 0.1)

    def __post_init__(self) -> None:
        """Validate every field (:class:`~pbd.errors.ConfigError` naming the field and value)."""
        check_number(self, "time_scale", low=0.0, low_open=True)
        check_number(self, "control_rate", low=0.0, low_open=True)
        if self.pad_rate is not None:
            check_number(self, "pad_rate", low=0.0, low_open=True)
        gains = self.free_motion_gains
        ok = isinstance(gains, tuple | list) and len(gains) == 2
        ok = ok and all(isinstance(g, int | float) and not isinstance(g, bool) for g in gains)
        if not (ok and all(math.isfinite(g) and g >= 0 for g in gains)):
            raise ConfigError(
                f"ExecutionParams.free_motion_gains must be two numbers >= 0 (kp [N m/rad], kd [N m s/rad]), "
                f"got {shorten(gains)}"
            )
        object.__setattr__(self, "free_motion_gains", (float(gains[0]), float(gains[1])))
