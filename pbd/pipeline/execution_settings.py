"""Execution settings the pipeline and ``pbd execute`` share: the hinge's damping and the run-time checks.

They belong to the execution (issue 16 moves them into :mod:`pbd.execution`); the pipeline
re-exports them as :data:`pbd.pipeline.HINGE_DAMPING`, :func:`pbd.pipeline.check_execution_args`
and :func:`pbd.pipeline.check_execution_length`.
"""

from __future__ import annotations

import math

from pbd.errors import ConfigError

__all__ = ["HINGE_DAMPING", "check_execution_args", "check_execution_length"]

HINGE_DAMPING = 0.05
"""Viscous damping of the hinge [N m s/rad]: a screw turning in its thread. A 0.1 N tangential
tracking error at the prism's face (21.7 mm) turns it at ~0.04 rad/s, visible in the grasp-health
figures; with the scene's default 0.005 the prism is almost free and drifts under any imbalance."""


def check_execution_args(*, time_scale: float, control_rate: float, hinge_damping: float) -> None:
    """Refuse execution settings that cannot run, before any work or output (option names in the messages).

    Parameters
    ----------
    time_scale : float
        Execution time per demo time (> 0).
    control_rate : float
        Control rate [Hz] (> 0, at most the simulator's 100 kHz).
    hinge_damping : float
        Damping of the hinge fixture [N m s/rad] (>= 0).

    Raises
    ------
    ConfigError
        Naming the CLI option and the value.
    """
    for option, value in (("--time-scale", time_scale), ("--control-rate", control_rate)):
        if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
            raise ConfigError(f"{option} must be a positive number, got {value!r}")
    if control_rate > 1e5:
        raise ConfigError(f"--control-rate must be at most 100000 Hz (the simulator's rate), got {control_rate!r}")
    if not (isinstance(hinge_damping, int | float) and math.isfinite(hinge_damping) and hinge_damping >= 0):
        raise ConfigError(f"--hinge-damping must be a non-negative number [N m s/rad], got {hinge_damping!r}")


def check_execution_length(duration: float, *, time_scale: float, control_rate: float, where: str) -> None:
    """Refuse, before any work, an execution longer than the executor's bound (``MAX_STEPS`` control steps).

    Parameters
    ----------
    duration : float
        Demo time to reproduce [s] (a log's duration, a sequence's last segment end minus its
        first start); the execution adds approach/release phases of a few seconds.
    time_scale : float
        Execution time per demo time.
    control_rate : float
        Control rate [Hz].
    where : str
        The file the duration comes from (prefix of the message).

    Raises
    ------
    ConfigError
        If the execution would take more than ``MAX_STEPS`` control steps.
    """
    from pbd.execution.executor import MAX_STEPS

    steps = duration * time_scale * control_rate
    if not math.isfinite(steps) or steps > MAX_STEPS:
        raise ConfigError(
            f"{where}: {duration:.4g} s of demonstration x --time-scale {time_scale:g} at {control_rate:g} Hz is "
            f"{steps:.3g} control steps, more than the {MAX_STEPS:.0e} one execution may take (check the times)"
        )
