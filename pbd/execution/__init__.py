"""Execution: run a primitive sequence on a simulated hand in MuJoCo and record the execution log.

* :func:`execute` — the closed loop (controller at the control rate, pad readings at the demo's rate);
  returns a :class:`pbd.logs.DemoLog` with the demo's layout plus robot channels.
* :func:`build_schedule` — segments -> timed phases (approach, contact, ramp, hold, retract, open).
* :class:`ExecutionParams`, :class:`TransitionTiming` — the execution's validated parameters.
* :func:`render_log_video` (:mod:`pbd.execution.video`) — offscreen MP4 of an execution log.

The names are imported on first use, so that the light modules (:mod:`~pbd.execution.params`,
:mod:`~pbd.execution.checks`, :mod:`~pbd.execution.timing`) load without the simulator.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from pbd.execution.contacts import ContactReader
    from pbd.execution.executor import execute, load_targets
    from pbd.execution.params import HINGE_DAMPING, ExecutionParams
    from pbd.execution.recorder import CONTROL_CHANNELS, ExecutionRecorder
    from pbd.execution.schedule import PHASE_KINDS, Phase, Schedule, build_schedule, offset_posture
    from pbd.execution.timing import TransitionTiming

__all__ = [
    "CONTROL_CHANNELS",
    "HINGE_DAMPING",
    "PHASE_KINDS",
    "ContactReader",
    "ExecutionParams",
    "ExecutionRecorder",
    "Phase",
    "Schedule",
    "TransitionTiming",
    "build_schedule",
    "execute",
    "load_targets",
    "offset_posture",
]

_MODULE_OF = {
    "CONTROL_CHANNELS": "recorder",
    "HINGE_DAMPING": "params",
    "PHASE_KINDS": "schedule",
    "ContactReader": "contacts",
    "ExecutionParams": "params",
    "ExecutionRecorder": "recorder",
    "Phase": "schedule",
    "Schedule": "schedule",
    "TransitionTiming": "timing",
    "build_schedule": "schedule",
    "execute": "executor",
    "load_targets": "executor",
    "offset_posture": "schedule",
}


def __getattr__(name: str) -> Any:
    """Import a public name from its module on first use (PEP 562)."""
    module = _MODULE_OF.get(name)
    if module is None:
        raise AttributeError(f"module 'pbd.execution' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"pbd.execution.{module}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
