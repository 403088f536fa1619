r"""GraspForceController: one call per control step, contact-force QP -> joint torques.

The controller composes its parts, as mink stacks tasks and limits, one concept per module:

* :class:`~pbd.control.contact_kinematics.ContactKinematics` — one Pinocchio pass at the measured
  joint positions ``q`` (``computeJointJacobians``, ``updateFramePlacement`` of the fingertip
  frames whose contact point is not measured, ``computeGeneralizedGravity``) and the contact-point
  Jacobians :math:`J_j = J_\mathrm{lin} - [p_j]_\times J_\mathrm{ang}` (world frame); with no
  contact under force control there is no Jacobian and no QP (``f = 0``);
* :class:`~pbd.control.force_qp.ContactForceQP` — the QP over the stacked contact forces ``f``
  (3M,), solved warm-started,

  .. math::

      \min_f \|f - f^*(t)\|^2 + \varepsilon\|f\|^2 \quad\text{s.t.}\quad
      a_{jk}\cdot f_j \le 0,\;
      f_\min \le n_j\cdot f_j \le f_\max,\;
      l \le J^T f \le u ,

  where :math:`f^*(t)` are the ramped targets (:mod:`pbd.control.ramp`), the ``a_jk`` the inner
  friction pyramid (:class:`~pbd.control.FrictionPyramid`), and
  :math:`l = \min(-\rho\,\tau_\max - g, 0)`, :math:`u = \max(\rho\,\tau_\max - g, 0)` the joint
  torque limits less gravity (``ρ = torque_fraction`` leaves head-room for the posture term; the
  bounds are widened to include ``Jᵀf = 0`` so gravity alone never makes the QP infeasible);
* :class:`~pbd.control.soft_wrench.SoftWrenchTerm` — the optional ``ρ‖S(G f − w)‖²`` in its objective;
* :class:`~pbd.control.integral_feedback.IntegralForceFeedback` — the integral term ``z``,
  :math:`z_j \leftarrow \mathrm{clip}(z_j + K_i \Delta t\,(f_j - f_{\mathrm{meas},j}), \pm b_j)`;
* :class:`~pbd.control.torque_law.TorqueLaw` — the command

  .. math::

      \tau = g(q) + J^T f + (I - J^T (J J^T + \lambda^2 I)^{-1} J)\,(K_p (q_d - q) - K_d \dot q)
             + J^T K_f (f - f_\mathrm{meas}) + J^T z - D \dot q ,

  clipped to ±``torque_limit``. Rows of ``J`` of fingers without an active contact are zero, so
  those fingers follow the posture PD fully (approach, release).

The parameters are one :class:`~pbd.control.params.ControllerParams` (one default each).
Per step nothing is allocated but the returned torque and small temporaries: the QP matrices,
Jacobians and the :class:`ControllerStep` record :attr:`GraspForceController.last` are
preallocated and overwritten; the friction-pyramid rows are rebuilt only when a contact normal
changes.

If the QP has no solution the documented fallback of :mod:`pbd.control.fallback` is used and
counted (:attr:`GraspForceController.n_fallbacks`); the simulator never receives NaN or over-limit
torques.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np
import qpsolvers

from pbd.control.contact_kinematics import ContactKinematics
from pbd.control.fallback import project_into_cone, scale_into_limits
from pbd.control.force_qp import ContactForceQP
from pbd.control.friction import FrictionPyramid
from pbd.control.input_error import ControlInputError, float_array, shaped_array
from pbd.control.integral_feedback import IntegralForceFeedback
from pbd.control.params import ControllerParams
from pbd.control.ramp import ForceRamp
from pbd.control.soft_wrench import SoftWrenchTerm
from pbd.control.step_record import ControllerStep
from pbd.control.targets_like import TargetsLike
from pbd.control.torque_law import TorqueLaw, per_joint
from pbd.errors import ConfigError, shorten

if TYPE_CHECKING:
    from pbd.robot.hand_model import HandModel

__all__ = ["ControllerStep", "GraspForceController"]


def _resolve_params(params: ControllerParams | Mapping[str, Any] | None, overrides: dict[str, Any]) -> ControllerParams:
    """``params`` (or the defaults) with the keyword ``overrides`` applied (unknown names refused)."""
    if isinstance(params, ControllerParams):
        base = params
    else:
        base = ControllerParams.from_mapping(params, where="GraspForceController params")
    return base.replace(**overrides) if overrides else base


def _checked_forces(forces: np.ndarray, active: np.ndarray | None, m: int) -> tuple[np.ndarray, np.ndarray]:
    """Force targets ``(M, 3)`` [N] (inactive rows zeroed) and the ``(M,)`` bool contacts under force control."""
    f = float_array(forces, "forces")
    if f.shape != (m, 3):
        raise ControlInputError(f"forces must be a ({m}, 3) array [N] (one row per fingertip), got {f.shape}")
    finite = np.isfinite(f).all(axis=1)
    if active is None:
        act = finite & (np.linalg.norm(np.where(finite[:, None], f, 0.0), axis=1) > 0)
    else:
        act = np.asarray(active, dtype=bool)
    if act.shape != (m,):
        raise ControlInputError(f"active must have shape ({m},), got {act.shape}")
    if np.any(act & ~finite):
        bad = int(np.flatnonzero(act & ~finite)[0])
        raise ControlInputError(f"force target of active contact {bad} is not finite")
    f[~act] = 0.0  # rows of inactive contacts are ignored (may be NaN)
    return f, act


def _ramp_duration(ramp_time: float) -> float:
    """``ramp_time`` [s] as a float >= 0 (:class:`ControlInputError` otherwise)."""
    try:
        duration = float(ramp_time)
    except (TypeError, ValueError):
        duration = math.nan
    if not duration >= 0:  # NaN too
        raise ControlInputError(f"ramp_time must be a number of seconds >= 0, got {ramp_time!r}")
    return duration


class GraspForceController:
    """Contact-force controller of a hand (see module docstring for the law).

    Parameters
    ----------
    hand:
        The hand (uses ``model``, ``fingertips``, ``tip_radius``, ``torque_limit``,
        ``lower``/``upper``, ``postures``, ``joint_names``).
    targets:
        Optional initial targets (e.g. :class:`pbd.targets.PrimitiveTargets`), see
        :class:`~pbd.control.targets_like.TargetsLike` and :meth:`set_targets_from`.
    params:
        Gains, bounds and solver options (:class:`~pbd.control.params.ControllerParams`, or a
        mapping of its fields); default: every field's default.
    **overrides:
        Fields of :class:`~pbd.control.params.ControllerParams` that replace those of ``params``
        (``GraspForceController(hand, mu=0.8, solver="osqp")``); an unknown name or a bad value is
        a :class:`~pbd.errors.ConfigError` naming it.

    Attributes
    ----------
    params:
        The :class:`~pbd.control.params.ControllerParams` in use (``kp``/``kd`` there are the
        initial posture gains; :meth:`set_posture` may change them, see :attr:`kp`, :attr:`kd`).
    last:
        The :class:`ControllerStep` of the latest :meth:`step` (None before the first one).
    n_steps, n_fallbacks:
        Steps taken and fallbacks used since construction or :meth:`reset`.
    """

    def __init__(
        self,
        hand: HandModel,
        targets: TargetsLike | None = None,
        params: ControllerParams | Mapping[str, Any] | None = None,
        **overrides: Any,
    ) -> None:
        self.params = p = _resolve_params(params, overrides)
        if p.contact_model != "point":
            raise ConfigError(
                f"ControllerParams.contact_model={p.contact_model!r} is not supported by GraspForceController yet "
                "(point contacts only); soft-finger contacts: pbd.control.optimal_contact_forces(contact_model='soft')"
            )
        self.hand = hand
        self.model = hand.model
        self.n_joints = n = int(self.model.nv)
        self.n_contacts = m = len(hand.fingertips)
        self.pyramid = FrictionPyramid(p.mu, p.facets)
        self.torque_limit = per_joint(hand.torque_limit, n, "torque_limit")
        self.torque_limit.flags.writeable = False  # the parts hold it (and its negation)
        lower = np.asarray(getattr(hand, "lower", np.full(n, -np.inf)), dtype=float)
        upper = np.asarray(getattr(hand, "upper", np.full(n, np.inf)), dtype=float)
        self._kin = ContactKinematics(hand)
        qp = ContactForceQP(
            m, n, self.pyramid, p.torque_fraction * self.torque_limit, p.regularization, p.solver, p.fast_path
        )
        self._qp = qp
        self._law = TorqueLaw(
            m,
            self.torque_limit,
            lower,
            upper,
            kp=p.kp,
            kd=p.kd,
            force_gain=p.force_gain,
            joint_damping=p.joint_damping,
            singular_damping=p.singular_damping,
        )
        self._wrench = SoftWrenchTerm(m, p.wrench_weight, p.wrench_length, qp.h)
        self._integral = IntegralForceFeedback(m, p.force_integral_gain, p.integral_bound, p.integral_bound_rel)
        self._init_modes()
        self._zero_forces = np.zeros((m, 3))
        self.n_steps = 0
        self.n_fallbacks = 0
        # one record, overwritten by every step (see ControllerStep); None until the first step
        self._record = ControllerStep(
            0.0, np.zeros(n), np.zeros((m, 3)), np.zeros((m, 3)), self._kin.points, np.zeros(m, dtype=bool),
            "", False, 0.0, False,
        )  # fmt: skip
        self.last: ControllerStep | None = None
        self._rec_targets_final = False  # True once last.targets holds the final ramp value
        self.set_posture(self._default_posture(p.posture))
        if targets is not None:
            self.set_targets_from(targets)

    def _init_modes(self) -> None:
        """No contact under force control; placeholder normals until :meth:`set_targets` gives some."""
        m = self.n_contacts
        self._normals = np.tile(np.array([1.0, 0.0, 0.0]), (m, 1))
        self._normals_given = False
        self._points = np.full((m, 3), np.nan)
        self._goal_active = np.zeros(m, dtype=bool)
        self._releasing = np.zeros(m, dtype=bool)
        self._force_active = np.zeros(m, dtype=bool)
        self._all_active_before = False
        self._ramp = ForceRamp(m)
        self._qp.set_normal_rows(self._normals, np.arange(m))
        self._kin.set_normals(self._normals)
        self._set_mode_bounds()

    def _default_posture(self, posture: str | tuple[float, ...] | np.ndarray | None) -> str | np.ndarray:
        """``posture``, else the hand's ``pre_grasp`` posture if it has one, else mid-range."""
        if isinstance(posture, str):
            return posture
        if posture is not None:
            return np.asarray(posture, dtype=float)
        postures = getattr(self.hand, "postures", {}) or {}
        if "pre_grasp" in postures:
            return np.asarray(postures["pre_grasp"], dtype=float)
        return self._law.q_des.copy()

    # ------------------------------------------------------------------ parameters
    @property
    def f_min(self) -> float:
        """Lower bound [N] on the normal force of an active contact."""
        return float(self.params.f_min)

    @property
    def f_max(self) -> float:
        """Upper bound [N] on the normal force of an active contact."""
        return float(self.params.f_max)

    @property
    def solver(self) -> str:
        """Name of the QP solver (qpsolvers naming)."""
        return self.params.solver

    @property
    def ramp_time(self) -> float:
        """Default ramp duration [s] between targets."""
        return float(self.params.ramp_time)

    @property
    def tip_radius(self) -> float:
        """Fingertip radius [m] of the kinematic contact point."""
        return self._kin.tip_radius

    @property
    def force_gain(self) -> float:
        """``K_f`` of the proportional force feedback."""
        return self._law.force_gain

    @property
    def kp(self) -> np.ndarray:
        """``(n,)`` [N·m/rad] posture stiffness in use."""
        return self._law.kp

    @property
    def kd(self) -> np.ndarray:
        """``(n,)`` [N·m·s/rad] posture damping in use."""
        return self._law.kd

    @property
    def joint_damping(self) -> np.ndarray:
        """``(n,)`` [N·m·s/rad] joint damping ``D``."""
        return self._law.joint_damping

    @property
    def wrench_weight(self) -> float:
        """``ρ`` of the soft object-wrench term."""
        return self._wrench.weight

    @property
    def force_integral_gain(self) -> float:
        """``K_i`` [1/s] of the integral force feedback (settable; validated like the parameter)."""
        return self._integral.gain

    @force_integral_gain.setter
    def force_integral_gain(self, value: float) -> None:
        self.params = self.params.replace(force_integral_gain=value)
        self._integral.gain = float(self.params.force_integral_gain)

    @property
    def integral_bound(self) -> float:
        """``b`` [N] of the integral term's clamp ``±(b + b_rel |f|)``."""
        return self._integral.bound

    @property
    def integral_bound_rel(self) -> float:
        """``b_rel`` of the integral term's clamp ``±(b + b_rel |f|)``."""
        return self._integral.bound_rel

    # ------------------------------------------------------------------ configuration
    @property
    def active(self) -> np.ndarray:
        """``(M,)`` bool: contacts with an active force target (the latest :meth:`set_targets`)."""
        return self._goal_active.copy()

    @property
    def posture(self) -> np.ndarray:
        """``(n,)`` [rad] desired posture of the posture / null-space term."""
        return self._law.q_des.copy()

    def set_posture(
        self, q_des: str | np.ndarray, kp: float | np.ndarray | None = None, kd: float | np.ndarray | None = None
    ) -> None:
        """Set the posture the PD term pulls toward (clipped to the joint limits) and optionally its gains.

        Fingers without an active contact follow it fully (approach and release); fingers in contact
        only in the null space of their contact Jacobian.
        """
        if isinstance(q_des, str):
            q_des = self.hand.posture(q_des)
        q = float_array(q_des, "posture")
        if q.shape != (self.n_joints,) or not np.isfinite(q).all():
            raise ControlInputError(f"posture must be a finite ({self.n_joints},) vector in hand.joint_names order")
        self._law.set_posture(q)
        self._law.set_gains(kp, kd)

    def set_targets_from(self, targets: TargetsLike, *, ramp_time: float | None = None) -> None:
        """:meth:`set_targets` from an object with ``forces``, ``normals`` (+ ``points``, ``active``)."""
        if not (hasattr(targets, "forces") and hasattr(targets, "normals")):
            raise ControlInputError(
                f"targets must have forces and normals (M, 3) arrays (e.g. PrimitiveTargets), got {shorten(targets)}"
            )
        points = getattr(targets, "points", None)
        if points is None:
            points = getattr(targets, "positions", None)
        self.set_targets(
            np.asarray(targets.forces),
            points,
            np.asarray(targets.normals),
            getattr(targets, "active", None),
            ramp_time=ramp_time,
        )

    def set_targets(
        self,
        forces: np.ndarray,
        points: np.ndarray | None = None,
        normals: np.ndarray | None = None,
        active: np.ndarray | None = None,
        *,
        ramp_time: float | None = None,
        wrench: np.ndarray | None = None,
        origin: np.ndarray | None = None,
        reset_integral: bool | None = None,
    ) -> None:
        """New contact-force targets, reached along a minimum-jerk ramp from the current ones.

        Parameters
        ----------
        forces:
            ``(M, 3)`` [N] force each fingertip should apply to the object, world frame
            (fingertips in ``hand.fingertips`` order); rows of inactive contacts are ignored.
        points:
            ``(M, 3)`` [m] planned contact points (kept for reference in :attr:`target_points`;
            the Jacobians use the measured or kinematic contact point).
        normals:
            ``(M, 3)`` unit inward normals (into the object, world frame); rows of inactive contacts
            may be zero or NaN. Default: keep the previous ones (required the first time).
        active:
            ``(M,)`` bool: contacts under force control. Default: contacts with a non-zero force.
            A contact that becomes inactive ramps its force to zero first, then follows the posture.
        ramp_time:
            Ramp duration [s] (default the controller's ``ramp_time``); 0 jumps.
        wrench:
            ``(6,)`` object wrench (force [N], torque about ``origin`` [N·m]) the active contacts
            should apply, enforced softly with weight ``wrench_weight`` (ramped like the forces);
            ``None`` switches the term off.
        origin:
            ``(3,)`` [m] torque reference point of ``wrench``, world frame (default world origin).
        reset_integral:
            Integral force feedback (``force_integral_gain > 0``): ``None`` (default) resets the
            integral of the contacts whose ``active`` flag changes (made or released), ``True`` of all
            contacts, ``False`` of none. Re-expressing the same targets (e.g. for a turned object) keeps
            it, as it should: the friction it compensates has not changed.
        """
        m = self.n_contacts
        f, act = _checked_forces(forces, active, m)
        if normals is None and act.any() and not self._normals_given:
            raise ControlInputError("set_targets needs normals (M, 3) the first time a contact is made active")
        if normals is not None:
            self._set_normals(normals, act)
        if points is not None:
            self._points = shaped_array(points, (m, 3), "points", "[m]").copy()
        duration = self.ramp_time if ramp_time is None else _ramp_duration(ramp_time)
        # a wrench switched on ramps from the one the current targets apply at the last contact points
        points_now = self.last.contact_points if self.last is not None else self._points
        self._wrench.set(wrench, origin, duration, self._ramp.current, points_now)
        self._retarget(f, act, duration, reset_integral)

    def _set_normals(self, normals: np.ndarray, act: np.ndarray) -> None:
        """Take the unit normals of ``normals`` ``(M, 3)`` for the contacts they may change."""
        m = self.n_contacts
        self._normals_given = True
        nv = float_array(normals, "normals")
        if nv.shape != (m, 3):
            raise ControlInputError(f"normals must be a ({m}, 3) array, got {nv.shape}")
        nv[~np.isfinite(nv).all(axis=1)] = 0.0  # unknown normal: treated as absent
        norm = np.linalg.norm(nv, axis=1)
        bad = act & (norm < 1e-9)
        if np.any(bad):
            raise ControlInputError(f"active contact {int(np.flatnonzero(bad)[0])} has a zero normal")
        # contacts being released keep the normal they were pushed along
        update = act | ~self._force_active
        update &= norm >= 1e-9
        unit = nv / np.where(norm > 0, norm, 1.0)[:, None]
        update &= (unit != self._normals).any(axis=1)  # the pyramid rows depend on the normal only
        if update.any():
            self._normals[update] = unit[update]
            self._qp.set_normal_rows(self._normals, np.flatnonzero(update))
            self._kin.set_normals(self._normals)

    def _retarget(self, f: np.ndarray, act: np.ndarray, duration: float, reset_integral: bool | None) -> None:
        """Ramp to the goal ``f`` on contacts ``act``; release the others; new modes and integral bounds."""
        m = self.n_contacts
        self._releasing = self._force_active & ~act
        goal = np.where(act[:, None], f, 0.0)
        changed = act != self._goal_active if reset_integral is None else np.full(m, bool(reset_integral))
        self._goal_active = act.copy()
        self._ramp.retarget(goal, duration)
        self._qp.unfreeze()
        self._rec_targets_final = False
        self._force_active = act | self._releasing
        self._set_mode_bounds()
        # integral force feedback: bound from the larger of the ramp's start and goal, reset where asked
        self._integral.set_bounds(self._ramp.start, self._ramp.goal)
        self._integral.reset_contacts(changed)

    def _set_mode_bounds(self) -> None:
        """Propagate the contact modes to the Jacobian mask and the QP bounds."""
        fa = self._force_active
        self._rec_active_stale = True
        self._any_active = bool(fa.any())
        self._all_active = bool(fa.all())
        self._any_releasing = bool(self._releasing.any())
        self._kin.set_force_active(fa)
        self._qp.set_mode_bounds(fa & self._goal_active, self.f_min, self.f_max)

    @property
    def target_points(self) -> np.ndarray:
        """``(M, 3)`` [m] planned contact points of the latest targets (NaN if none given)."""
        return self._points.copy()

    @property
    def normals(self) -> np.ndarray:
        """``(M, 3)`` inward unit normals in use."""
        return self._normals.copy()

    def qp_problem(self) -> qpsolvers.Problem:
        """The contact-force QP of the latest :meth:`step` that solved one, as a ``qpsolvers.Problem`` (a copy).

        One-sided form ``G x ≤ h`` (absent bounds dropped), variables ``f`` (3M,) [N]; solve it with
        any solver, e.g. ``qpsolvers.solve_problem(ctrl.qp_problem(), solver="clarabel")``. Steps with
        no contact under force control solve no QP (``f = 0``) and leave it as it was.
        """
        wrench_on = self._wrench.on and self._any_active
        return self._qp.problem(self._wrench.hessian_now if wrench_on else None)

    # ------------------------------------------------------------------ control step
    def step(
        self,
        q: np.ndarray,
        dq: np.ndarray,
        t: float,
        *,
        measured_forces: np.ndarray | None = None,
        contact_points: np.ndarray | None = None,
    ) -> np.ndarray:
        """Joint torques ``(n,)`` [N·m] for the measured state; always finite and within ±torque_limit.

        The returned array is new each step; :attr:`last` (and :attr:`jacobians`) are overwritten.

        Parameters
        ----------
        q, dq:
            ``(n,)`` measured joint positions [rad] and velocities [rad/s] (``hand.joint_names`` order).
        t:
            Time [s] (drives the target ramps and the integral term's time step).
        measured_forces:
            ``(M, 3)`` [N] measured contact forces (world frame, applied by the tips); rows with NaN
            are "not measured". Used when ``force_gain > 0`` (proportional term) or
            ``force_integral_gain > 0`` (integral term; a NaN row resets that contact's integral).
        contact_points:
            ``(M, 3)`` [m] measured contact points; rows with NaN fall back to the kinematic point
            ``tip centre + r n`` (``n`` inward, ``r`` the tip radius).
        """
        n = self.n_joints
        q = np.asarray(q, dtype=float)
        dq = np.asarray(dq, dtype=float)
        t = float(t)
        ramp = self._ramp
        targets = ramp.value(t)
        if self._any_releasing and ramp.done:
            self._releasing[:] = False
            self._force_active = self._goal_active.copy()
            self._set_mode_bounds()
        if q.shape != (n,) or dq.shape != (n,):
            raise ControlInputError(
                f"q and dq must have shape ({n},) in hand.joint_names order, got {q.shape}, {dq.shape}"
            )
        if not math.isfinite(q.dot(q) + dq.dot(dq)):  # ndarray.dot: cheaper than @ on vectors
            return self._emergency(t, targets, "invalid_input")
        active = self._force_active
        kin, integral = self._kin, self._integral
        g = kin.update(q, contact_points, self._any_active)
        if self._any_active:
            f, status, fallback, solve_time = self._contact_forces(t, targets, g, measured_forces)
            contact: tuple[np.ndarray, np.ndarray] | None = (kin.jstack, f)
        else:  # no contact under force control: no Jacobian, no QP (f = 0)
            if integral.gain > 0:
                integral.idle(t)
            f, status, fallback, solve_time, contact = self._zero_forces, "optimal", False, 0.0, None
        law = self._law
        tau = law.torque(q, dq, g, contact, measured_forces, active, integral.z_flat if integral.any else None)
        clipped = law.clip(tau)
        if clipped is None:
            return self._emergency(t, targets, "invalid_torque")
        self.n_steps += 1
        self._write_record(t, clipped[0], f, targets, status, fallback, solve_time, clipped[1])
        return clipped[0]

    def _contact_forces(
        self, t: float, targets: np.ndarray, g: np.ndarray, measured_forces: np.ndarray | None
    ) -> tuple[np.ndarray, str, bool, float]:
        """Solve the contact-force QP: ``(f (M, 3) [N], status, fallback?, solve time [s])``."""
        qp, kin, active = self._qp, self._kin, self._force_active
        qp.set_torque_rows(kin.jstack, g)
        # targets of contacts not under force control are zero (ramp goal and release both end at 0);
        # once the ramp is done (and no soft wrench term rewrites it) c stays as it is
        c_changed = not qp.c_final and qp.set_targets(targets, self._ramp.done)
        h_new = None
        if self._wrench.on:
            h_new = self._wrench.add_to(qp.c, kin.points, active, t)
            qp.unfreeze()
            c_changed = True
        if self._integral.gain > 0:
            steady = self._all_active and self._all_active_before
            self._integral.integrate(t, measured_forces, self.last, active, steady)
        x, status, solve_time = qp.solve(h_new, c_changed)
        if x is None:
            self.n_fallbacks += 1
            return self._fallback_forces(targets), status, True, solve_time
        return x.reshape(self.n_contacts, 3), status, False, solve_time

    def _fallback_forces(self, targets: np.ndarray) -> np.ndarray:
        """The documented fallback (:mod:`pbd.control.fallback`): targets into the cones, then the limits."""
        qp = self._qp
        f = project_into_cone(targets, self._normals, self._force_active, self.pyramid.inner_mu, self.f_min, self.f_max)
        tau_c = self._kin.jstack.T @ f.reshape(-1)
        f *= scale_into_limits(tau_c, qp.lower_tau, qp.upper_tau)
        return f

    def _write_record(
        self,
        t: float,
        tau: np.ndarray,
        f: np.ndarray,
        targets: np.ndarray,
        status: str,
        fallback: bool,
        solve_time: float,
        saturated: bool,
    ) -> None:
        """Overwrite :attr:`last` (the one :class:`ControllerStep`) with this step."""
        rec = self._record
        rec.t = t
        rec.tau = tau
        np.copyto(rec.forces, f)
        if not self._rec_targets_final:  # the ramp's output changes only while it runs
            np.copyto(rec.targets, targets)
            self._rec_targets_final = self._ramp.done
        rec.contact_points = self._kin.points
        if self._rec_active_stale:  # the mode changes only in set_targets / at the end of a release
            np.copyto(rec.active, self._force_active)
            self._rec_active_stale = False
            self._all_active_before = self._all_active
        rec.status = status
        rec.fallback = fallback
        rec.solve_time = solve_time
        rec.saturated = saturated
        self.last = rec

    @property
    def integral(self) -> np.ndarray:
        """``(M, 3)`` [N] state ``z`` of the integral force feedback (a copy; zero when it is off)."""
        return self._integral.z.copy()

    @property
    def jacobians(self) -> np.ndarray:
        """``(M, 3, n)`` contact-point Jacobians of the last :meth:`step` (read-only view).

        ``J_j`` maps joint velocities [rad/s] to the velocity [m/s] of contact ``j``'s point
        (``last.contact_points[j]``, world frame); rows of contacts not under force control are
        zero. The view is overwritten by the next step: copy it to keep it.
        """
        return self._kin.jac_view

    def _emergency(self, t: float, targets: np.ndarray, status: str) -> np.ndarray:
        """Zero torque (finite, within limits) when the inputs or the torque law are not finite."""
        self.n_steps += 1
        self.n_fallbacks += 1
        tau = np.zeros(self.n_joints)
        rec = self._record
        rec.t = t
        rec.tau = tau
        rec.forces.fill(0.0)
        np.copyto(rec.targets, targets)
        self._rec_targets_final = False
        rec.contact_points = self._kin.points
        rec.contact_points.fill(np.nan)
        np.copyto(rec.active, self._force_active)
        self._all_active_before = self._all_active
        rec.status = status
        rec.fallback = True
        rec.solve_time = 0.0
        rec.saturated = False
        self.last = rec
        return tau

    def reset(self) -> None:
        """Forget targets, wrench, ramps, warm starts and counters (keeps gains, posture and normals)."""
        self._goal_active[:] = False
        self._releasing[:] = False
        self._force_active[:] = False
        self._ramp = ForceRamp(self.n_contacts)
        self._wrench.reset()
        self._set_mode_bounds()
        self._qp.reset()
        self.n_steps = 0
        self.n_fallbacks = 0
        self.last = None
        self._rec_targets_final = False
        self._integral.reset()
        self._kin.clear()
