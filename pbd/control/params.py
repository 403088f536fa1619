"""Parameters of the grasp-force controller (:class:`~pbd.control.controller.GraspForceController`)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from pbd.control.backends import check_solver
from pbd.control.gfo import CONTACT_MODELS
from pbd.control.input_error import ControlInputError
from pbd.errors import ConfigError, shorten, unknown_choice
from pbd.params import Params, check_number

__all__ = ["ControllerParams"]


@dataclass(frozen=True)
class ControllerParams(Params):
    """Gains, bounds and solver options of the grasp-force controller; one default per parameter.

    Validated on construction: a bad value is a :class:`~pbd.control.ControlInputError` (a
    :class:`~pbd.errors.ConfigError` and a ``ValueError``) naming the field and the value; an
    unknown field given to :meth:`~pbd.params.Params.from_mapping` or
    :meth:`~pbd.params.Params.replace` a :class:`~pbd.errors.ConfigError` listing the valid ones.

    Attributes
    ----------
    mu : float
        Friction coefficient the QP assumes (> 0; true cone, the QP uses its inner pyramid).
    facets : int
        Sides of each inner friction pyramid (>= 3).
    contact_model : str
        ``"point"`` (default: point contacts with friction, the model the force targets use) or
        ``"soft"`` (soft-finger contacts with a torsional moment, :mod:`pbd.control.soft_finger`;
        supported by the standalone :func:`~pbd.control.optimal_contact_forces`, not yet by the
        closed-loop controller, which rejects it).
    f_min, f_max : float [N]
        Normal-force bounds of an active contact (0 <= f_min <= f_max; f_max may be inf).
    solver : str
        An installed qpsolvers solver name; ``"daqp"`` and ``"osqp"`` use persistent fast paths
        (:mod:`pbd.control.backends`), others go through ``qpsolvers.solve_problem``.
    fast_path : bool
        ``False`` sends every solver through ``qpsolvers.solve_problem``.
    regularization : float
        ``ε`` >= 0 of the objective ``‖f − f*‖² + ε‖f‖²``.
    torque_fraction : float
        ``ρ`` in (0, 1]: share of each joint's torque limit the contact forces may use (the rest
        is head-room for the posture term).
    kp, kd : float or (n_joints,) array
        Initial posture gains [N m/rad], [N m s/rad] (>= 0). Per-joint values (an array, list or
        tuple) are stored as a tuple of floats, as is ``posture`` and ``joint_damping``.
    posture : str, (n_joints,) array or None
        Desired posture: a name of the robot's postures, joint angles [rad] (``hand.joint_names``
        order), or None for ``"pre_grasp"`` if the hand has it, else the middle of the joint range.
    force_gain : float
        ``K_f`` >= 0 [-]: proportional feedback on measured forces (0 = pure feed-forward).
    joint_damping : float or (n_joints,) array
        ``D`` [N m s/rad] applied to every joint, also in contact (>= 0).
    ramp_time : float [s]
        Default duration of a force-target ramp (>= 0).
    singular_damping : float
        ``λ`` > 0 of the damped null-space projector.
    wrench_weight : float
        ``ρ`` >= 0 of the soft object-wrench term ``ρ‖S(G f − w)‖²``, used when the targets come
        with a wrench (0 switches it off).
    wrench_length : float [m]
        ``L`` > 0: torques are divided by ``L`` in that term so that force and torque errors weigh alike.
    force_integral_gain : float [1/s]
        ``K_i`` >= 0 of the integral force feedback on measured forces (0 switches it off):
        ``z_j ← clip(z_j + K_i Δt (f_j^cmd − f_j^meas), ±b_j)`` per step, ``τ += Σ_j J_jᵀ z_j``. It
        removes the steady force error joint friction leaves under feed-forward control. Default
        100 /s (``K_i Δt = 0.1`` at 1 kHz: a 10 ms time constant), what every ``pbd run`` uses; see
        ``docs/control.md`` for the measured sweep.
    integral_bound : float [N]
        ``b`` >= 0: each component of ``z_j`` within ``±(b + b_rel |f_j|)`` (anti-windup).
    integral_bound_rel : float
        ``b_rel`` >= 0 of that clamp, ``|f_j|`` the larger of contact ``j``'s ramp start and goal
        magnitudes.
    """

    what: ClassVar[str] = "controller parameter"

    mu: float = 0.6
    facets: int = 8
    contact_model: str = "point"
    f_min: float = 0.0
    f_max: float = math.inf
    solver: str = "daqp"
    fast_path: bool = True
    regularization: float = 1e-6
    torque_fraction: float = 0.9
    kp: float | tuple[float, ...] | np.ndarray = 0.3
    kd: float | tuple[float, ...] | np.ndarray = 0.01
    posture: str | tuple[float, ...] | np.ndarray | None = None
    force_gain: float = 0.0
    joint_damping: float | tuple[float, ...] | np.ndarray = 0.0
    ramp_time: float = 0.1
    singular_damping: float = 1e-5
    wrench_weight: float = 0.0
    wrench_length: float = 0.05
    force_integral_gain: float = 100.0
    integral_bound: float = 2.0
    integral_bound_rel: float = 0.5

    def __post_init__(self) -> None:
        """Validate every field (:class:`~pbd.control.ControlInputError` naming the field and value)."""
        try:
            self._validate()
        except ControlInputError:
            raise
        except ConfigError as exc:
            raise ControlInputError(str(exc)) from None
        # per-joint values are kept as tuples of floats: the parameters stay comparable, hashable and JSON-able
        for name in ("kp", "kd", "joint_damping", "posture"):
            value = getattr(self, name)
            if isinstance(value, np.ndarray | list | tuple):
                object.__setattr__(self, name, tuple(float(v) for v in np.asarray(value, dtype=float)))

    def _validate(self) -> None:
        check_number(self, "mu", low=0.0, low_open=True)
        check_number(self, "facets", low=3, integer=True)
        if not isinstance(self.contact_model, str) or self.contact_model not in CONTACT_MODELS:
            raise ConfigError(
                unknown_choice(
                    "contact model", self.contact_model, sorted(CONTACT_MODELS), where="ControllerParams.contact_model"
                )
            )
        check_number(self, "f_min", low=0.0)
        check_number(self, "f_max", low=0.0, allow_inf=True)
        if not self.f_min <= self.f_max:
            raise ConfigError(f"ControllerParams: f_min ({self.f_min:g} N) must not exceed f_max ({self.f_max:g} N)")
        check_solver(self.solver, where="ControllerParams.solver")
        if not isinstance(self.fast_path, bool):
            raise ConfigError(f"ControllerParams.fast_path must be true or false, got {shorten(self.fast_path)}")
        check_number(self, "regularization", low=0.0)
        check_number(self, "torque_fraction", low=0.0, low_open=True, high=1.0)
        for name in ("kp", "kd", "joint_damping"):
            _check_gain(self, name)
        posture = self.posture
        if not (posture is None or isinstance(posture, str) or (_numeric(posture) and np.ndim(posture) == 1)):
            raise ConfigError(
                f"ControllerParams.posture must be a posture name, joint angles or None, got {shorten(self.posture)}"
            )
        for name in ("force_gain", "ramp_time", "wrench_weight", "force_integral_gain"):
            check_number(self, name, low=0.0)
        for name in ("singular_damping", "wrench_length"):
            check_number(self, name, low=0.0, low_open=True)
        check_number(self, "integral_bound", low=0.0)
        check_number(self, "integral_bound_rel", low=0.0)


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
