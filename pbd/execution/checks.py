"""Checks that refuse an execution before any work: settings, length, targets and scene that cannot run."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from pbd.errors import ConfigError, SceneError

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

    from pbd.robot import HandModel, Scene
    from pbd.sensing import SensorLayout
    from pbd.targets import ForceTargets

__all__ = [
    "MAX_STEPS",
    "check_execution_args",
    "check_execution_length",
    "check_layout",
    "check_scheduled_length",
    "check_targets_for_hand",
    "control_substeps",
]

MAX_STEPS = 10**6
"""Most control steps one execution may take (1000 s simulated at 1 kHz; the log holds ~1 kB a step)."""


def check_execution_args(*, time_scale: float, control_rate: float, hinge_damping: float) -> None:
    """Refuse execution settings that cannot run, before any work or output (option names in the messages)."""
    for option, value in (("--time-scale", time_scale), ("--control-rate", control_rate)):
        if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
            raise ConfigError(f"{option} must be a positive number, got {value!r}")
    if control_rate > 1e5:
        raise ConfigError(f"--control-rate must be at most 100000 Hz (the simulator's rate), got {control_rate!r}")
    if not (isinstance(hinge_damping, int | float) and math.isfinite(hinge_damping) and hinge_damping >= 0):
        raise ConfigError(f"--hinge-damping must be a non-negative number [N m s/rad], got {hinge_damping!r}")


def check_execution_length(duration: float, *, time_scale: float, control_rate: float, where: str) -> None:
    """Refuse, before any work, an execution longer than the executor's bound (:data:`MAX_STEPS` control steps).

    ``duration`` [s] is the demo time to reproduce (a log's duration, a sequence's last segment end
    minus its first start); the execution adds approach/release phases of a few seconds.
    """
    steps = duration * time_scale * control_rate
    if not math.isfinite(steps) or steps > MAX_STEPS:
        raise ConfigError(
            f"{where}: {duration:.4g} s of demonstration x --time-scale {time_scale:g} at {control_rate:g} Hz is "
            f"{steps:.3g} control steps, more than the {MAX_STEPS:.0e} one execution may take (check the times)"
        )


def check_scheduled_length(duration: float, dt: float) -> int:
    """Number of control steps of ``duration`` [s] at period ``dt`` [s]; refuses more than :data:`MAX_STEPS`."""
    if not (math.isfinite(duration) and duration / dt < MAX_STEPS):
        raise ConfigError(
            f"the execution would last {duration:.4g} s simulated ({duration / dt:.3g} control steps at "
            f"{1 / dt:g} Hz), more than the {MAX_STEPS:.0e} steps one execution may take: check the sequence's "
            "segment times and --time-scale"
        )
    return math.floor(duration / dt + 1e-9) + 1


def control_substeps(control_rate: float, sim_timestep: float) -> int:
    """Simulator steps per control step (>= 1); refuses a rate that is not a whole fraction of the simulator's."""
    n_sub = round(1.0 / (control_rate * sim_timestep))
    if n_sub < 1 or abs(n_sub * sim_timestep * control_rate - 1.0) > 1e-6:
        raise ConfigError(
            f"control_rate {control_rate:g} Hz is not a whole fraction of the simulator rate "
            f"{1 / sim_timestep:g} Hz; valid: {1 / sim_timestep:g}, {0.5 / sim_timestep:g}, "
            f"{1 / (3 * sim_timestep):g} Hz, ..."
        )
    return int(n_sub)


def check_targets_for_hand(targets: ForceTargets, hand: HandModel) -> None:
    """Refuse targets for another robot, or whose fingertips or postures do not fit ``hand``.

    The messages name the robot, or the primitive and the field.
    """
    robot = getattr(targets, "robot", None)
    if isinstance(robot, str) and robot and robot != hand.name:
        raise ConfigError(
            f"the force targets are for robot {robot!r}, the scene's hand is {hand.name!r}: "
            f"compute targets for {hand.name!r} (pbd targets ... --robot {hand.name})"
        )
    tips = tuple(getattr(hand, "fingertips", ()) or ())
    n_joints = int(getattr(hand, "n_joints", 0) or 0)
    for pid in getattr(targets, "ids", []):
        t = targets.for_primitive(pid)
        if tips and tuple(t.fingertips) != tips:
            raise ConfigError(
                f"force targets of primitive {pid}: fingertips {list(t.fingertips)[:8]} are not the hand "
                f"{hand.name!r}'s {list(tips)}; compute targets for this robot (pbd targets ... --robot {hand.name})"
            )
        if t.posture is not None and n_joints and _shape(t.posture) != (n_joints,):
            raise ConfigError(
                f"force targets of primitive {pid}: posture has {_size(t.posture)} joint angles, the hand "
                f"{hand.name!r} has {n_joints} joints"
            )


def check_layout(demo_layout: SensorLayout | None, scene: Scene) -> None:
    """Refuse a scene whose object is not the demo's (``demo_layout`` None: nothing to compare)."""
    layout = scene.layout
    if demo_layout is not None and demo_layout.names != layout.names:
        raise SceneError(
            f"the scene's object {layout.name!r} ({layout.n_sensors} sensors) is not the demo's "
            f"{demo_layout.name!r} ({demo_layout.n_sensors} sensors): build the scene with the demo's layout"
        )


def _shape(value: ArrayLike) -> tuple[int, ...]:
    """``numpy.shape`` of ``value``, numpy imported only when a check needs it (``pbd.pipeline`` stays light)."""
    import numpy as np

    return tuple(np.shape(value))


def _size(value: ArrayLike) -> int:
    """``numpy.size`` of ``value`` (see :func:`_shape`)."""
    import numpy as np

    return int(np.size(value))
