"""The ``meta`` of an execution log: what ran, on what, for how long (:func:`execution_meta`)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from pbd.execution.schedule import PHASE_KINDS, Schedule
from pbd.primitives import PrimitiveSequence
from pbd.robot.log_scene import scene_params

if TYPE_CHECKING:
    from pbd.robot import Scene
    from pbd.targets import ForceTargets

__all__ = ["LoopOutcome", "execution_meta"]


@dataclass(frozen=True)
class LoopOutcome:
    """How the control loop ended.

    Attributes
    ----------
    interrupted : bool
        Stopped by Ctrl-C (the log holds what was recorded).
    wall_time : float
        Wall time of the loop [s].
    sim_time : float
        Simulated time recorded [s] (steps done times the control period).
    n_fallbacks : int
        Control steps whose QP fell back.
    """

    interrupted: bool
    wall_time: float
    sim_time: float
    n_fallbacks: int

    @property
    def realtime_factor(self) -> float:
        """Simulated seconds per wall second (NaN for a loop that took no time)."""
        return self.sim_time / self.wall_time if self.wall_time > 0 else float("nan")


def execution_meta(
    sequence: PrimitiveSequence,
    scene: Scene,
    targets: ForceTargets,
    schedule: Schedule,
    outcome: LoopOutcome,
    *,
    controller: object,
    glove: Any = None,
) -> dict[str, Any]:
    """The execution log's ``meta`` (JSON-able): demo, robot, scene, schedule, timing of the run, targets.

    ``controller`` is named by its type; ``glove`` (a :class:`~pbd.execution.virtual_glove.VirtualGlove`)
    adds ``virtual_glove`` when the sensors are on the hand.
    """
    hand, layout = scene.hand, scene.layout
    meta: dict[str, Any] = {
        "device": f"simulated {layout.name} replica",
        "task": sequence.params.get("task", "") if isinstance(sequence.params, dict) else "",
        "subject": f"robot:{hand.name}",
        "source": "pbd.execution",
        "demo": sequence.source,
        "method": sequence.method,
        "robot": hand.name,
        "fixture": getattr(scene, "fixture", "?"),
        "scene_params": scene_params(scene),
        "fingertips": list(hand.fingertips),
        "fingers": list(hand.fingers),
        "joint_names": list(hand.joint_names),
        "torque_limit": np.asarray(hand.torque_limit, dtype=float).tolist(),
        "time_scale": float(schedule.time_scale),
        "schedule": schedule.to_dict(),
        "phase_kinds": list(PHASE_KINDS),
        "interrupted": outcome.interrupted,
        "wall_time_s": outcome.wall_time,
        "sim_time_s": outcome.sim_time,
        "realtime_factor": outcome.realtime_factor,
        "n_fallbacks": outcome.n_fallbacks,
        "controller": type(controller).__name__,
        "mu": float(getattr(targets, "mu", float("nan"))),
        "targets": targets.to_dict() if hasattr(targets, "to_dict") else None,
    }
    if glove is not None:
        meta["virtual_glove"] = glove.describe()
    return meta
