"""Time windows of an execution log: steady-state holds and transitions, from the schedule in its meta.

An execution log (:func:`pbd.execution.execute`) keeps its plan in ``meta["schedule"]["phases"]``
(``kind``, ``start``, ``end`` [s], ``primitive``). The evaluation measures

* **steady state**: each ``hold`` phase of a contact primitive, less its first ``settle_window``
  seconds (the grasp settles after the force ramp);
* **transitions**: each ``ramp`` phase that leads into a hold, plus the settle window after it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from pbd.errors import LogFormatError

if TYPE_CHECKING:
    from pbd.logs import DemoLog


__all__ = ["Window", "hold_windows", "schedule_phases", "transition_windows"]


@dataclass(frozen=True)
class Window:
    """A time span ``[start, end)`` [s] of the execution pursuing ``primitive``.

    ``anchor`` is the time the window's measurement refers to (hold start for a transition:
    the settling time is counted from it).
    """

    primitive: int
    start: float
    end: float
    anchor: float
    kind: str
    index: int

    def mask(self, t: NDArray[np.float64]) -> NDArray[np.bool_]:
        """Frames of ``t`` (T,) [s] inside the window, ``start <= t < end`` (T,)."""
        return (t >= self.start) & (t < self.end)


def schedule_phases(log: DemoLog) -> list[dict[str, Any]]:
    """The phases of an execution log's schedule; LogFormatError if it has none."""
    sched = log.meta.get("schedule")
    if not isinstance(sched, dict) or not isinstance(sched.get("phases"), list):
        raise LogFormatError(
            "log has no execution schedule in meta['schedule'] (is it an execution log written by `pbd execute`?)"
        )
    return sched["phases"]


def hold_windows(log: DemoLog, *, settle_window: float = 0.25) -> list[Window]:
    """Steady-state windows: hold phases less their first ``settle_window`` [s] (at least half remains)."""
    out = []
    for i, ph in enumerate(schedule_phases(log)):
        if ph["kind"] != "hold" or int(ph["primitive"]) < 0:
            continue
        start, end = float(ph["start"]), float(ph["end"])
        skip = min(settle_window, 0.5 * (end - start))
        out.append(Window(int(ph["primitive"]), start + skip, end, start, "hold", i))
    return out


def transition_windows(log: DemoLog, *, settle_window: float = 0.25) -> list[Window]:
    """Force ramps into a hold, with the hold's first ``settle_window`` [s]; anchor = hold start."""
    phases = schedule_phases(log)
    out = []
    for i, ph in enumerate(phases[:-1]):
        nxt = phases[i + 1]
        if ph["kind"] != "ramp" or nxt["kind"] != "hold" or int(nxt["primitive"]) < 0:
            continue
        hold_start, hold_end = float(nxt["start"]), float(nxt["end"])
        end = hold_start + min(settle_window, 0.5 * (hold_end - hold_start))
        out.append(Window(int(nxt["primitive"]), float(ph["start"]), end, hold_start, "transition", i))
    return out
