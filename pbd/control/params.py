"""Parameters of the grasp-force controller (:class:`~pbd.control.controller.GraspForceController`)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from pbd.errors import ConfigError, shorten
from pbd.params import Params, check_number

__all__ = ["ControllerParams"]


@dataclass(frozen=True)
class ControllerParams(Params):
    """Gains, bounds and solver options of the grasp-force controller; one default per parameter.

    Attributes
    ----------
    mu : float
        Friction coefficient of the controller's friction pyramids (> 0).
    facets : int
        Sides of each friction pyramid (>= 3).
    f_min, f_max : float [N]
        Normal-force bounds of an active contact (0 <= f_min < f_max; f_max may be inf).
    solver : str
        QP backend (:mod:`pbd.control.backends`).
    fast_path : bool
        Use the preallocated native-solver path when the backend has one.
    regularization : float
        Tikhonov weight of the force QP (>= 0).
    torque_fraction : float
        Share of each joint's torque limit the QP may use (0 < x <= 1).
    kp, kd : float or (n_joints,) array
        Posture stiffness [N m/rad] and damping [N m s/rad] (>= 0).
    posture : str, (n_joints,) array or None
        Posture the null-space term holds (a named posture of the robot file, joint angles, or
        None for the hand's default).
    force_gain : float
        Proportional force feedback gain (>= 0).
    joint_damping : float or (n_joints,) array
        Extra joint damping [N m s/rad] (>= 0).
    ramp_time : float [s]
        Duration of a force-target ramp (>= 0).
    singular_damping : float
        Damping of the contact-Jacobian pseudo-inverse (>= 0).
    wrench_weight : float
        Weight of the soft object-wrench term (>= 0; 0 switches it off).
    wrench_length : float [m]
        Length that makes moments commensurate with forces in the wrench term (> 0).
    force_integral_gain : float [1/s]
        Integral force feedback gain (>= 0; 0 switches it off).
    integral_bound : float [N]
        Largest integral correction per contact (>= 0).
    integral_bound_rel : float
        Largest integral correction as a share of the target force (>= 0).
    """

    what: ClassVar[str] = "controller parameter"

    mu: float = 0.6
    facets: int = 8
    f_min: float = 0.0
    f_max: float = math.inf
    solver: str = "daqp"
    fast_path: bool = True
    regularization: float = 1e-6
    torque_fraction: float = 0.9
    kp: float | np.ndarray = 0.3
    kd: float | np.ndarray = 0.01
    posture: str | np.ndarray | None = None
    force_gain: float = 0.0
    joint_damping: float | np.ndarray = 0.0
    ramp_time: float = 0.1
    singular_damping: float = 1e-5
    wrench_weight: float = 0.0
    wrench_length: float = 0.05
    force_integral_gain: float = 100.0
    integral_bound: float = 2.0
    integral_bound_rel: float = 0.5

    def __post_init__(self) -> None:
        """Validate every field (:class:`~pbd.errors.ConfigError` naming the field and value)."""
        check_number(self, "mu", low=0.0, low_open=True)
        check_number(self, "facets", low=3, integer=True)
        check_number(self, "f_min", low=0.0)
        check_number(self, "f_max", low=0.0, low_open=True, allow_inf=True)
        if not self.f_min < self.f_max:
            raise ConfigError(f"ControllerParams: f_min ({self.f_min:g} N) must be below f_max ({self.f_max:g} N)")
        if not isinstance(self.solver, str) or not self.solver:
            raise ConfigError(f"ControllerParams.solver must be a solver name, got {shorten(self.solver)}")
        if not isinstance(self.fast_path, bool):
            raise ConfigError(f"ControllerParams.fast_path must be true or false, got {shorten(self.fast_path)}")
        check_number(self, "regularization", low=0.0)
        check_number(self, "torque_fraction", low=0.0, low_open=True, high=1.0)
        for name in ("kp", "kd", "joint_damping"):
            _check_gain(self, name)
        for name in ("force_gain", "ramp_time", "singular_damping", "wrench_weight", "force_integral_gain"):
            check_number(self, name, low=0.0)
        check_number(self, "wrench_length", low=0.0, low_open=True)
        check_number(self, "integral_bound", low=0.0, allow_inf=True)
        check_number(self, "integral_bound_rel", low=0.0, allow_inf=True)


def _check_gain(owner: ControllerParams, name: str) -> None:
    """A gain is a number >= 0 or an array of finite numbers >= 0."""
    value = getattr(owner, name)
    if isinstance(value, np.ndarray | list | tuple):
        arr = np.asarray(value, dtype=float) if _numeric(value) else None
        if arr is None or arr.ndim != 1 or not np.all(np.isfinite(arr)) or np.any(arr < 0):
            raise ConfigError(f"ControllerParams.{name} must be >= 0 (a number or one per joint), got {shorten(value)}")
        return
    check_number(owner, name, low=0.0)


def _numeric(value: object) -> bool:
    try:
        np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        return False
    return True
