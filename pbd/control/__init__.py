"""Grasp-force control: the grasp-force QP (build / solve split), the torque law, fallbacks.

* :func:`optimal_contact_forces` — contact forces applying a wrench within inner friction pyramids
  (point contacts by default, soft-finger contacts with ``contact_model="soft"``).
* :class:`GraspForceController` — one call per control step: Pinocchio kinematics, a QP over the
  contact forces with torque limits and friction cones, ``τ = g + Σ Jᵀf`` + null-space posture.
  It composes :class:`ContactKinematics`, :class:`ContactForceQP`, :class:`SoftWrenchTerm`,
  :class:`IntegralForceFeedback` and :class:`TorqueLaw`, configured by one
  :class:`ControllerParams`.
"""

from pbd.control.backends import check_solver, make_backend
from pbd.control.contact_forces import ContactForces
from pbd.control.contact_kinematics import ContactKinematics
from pbd.control.controller import ControllerStep, GraspForceController
from pbd.control.fallback import project_into_cone, scale_into_limits
from pbd.control.force_qp import ContactForceQP
from pbd.control.friction import FrictionPyramid, cone_violation, tangent_basis
from pbd.control.gfo import (
    build_grasp_force_problem,
    least_violation_forces,
    optimal_contact_forces,
    solve_grasp_force_problem,
)
from pbd.control.grasp_matrix import grasp_matrix, skew
from pbd.control.input_error import ControlInputError
from pbd.control.integral_feedback import IntegralForceFeedback
from pbd.control.params import ControllerParams
from pbd.control.ramp import ForceRamp, minimum_jerk
from pbd.control.soft_finger import (
    SCENE_TORSIONAL_FRICTION,
    SoftFingerPyramid,
    soft_cone_violation,
    soft_grasp_matrix,
)
from pbd.control.soft_wrench import SoftWrenchTerm
from pbd.control.targets_like import TargetsLike
from pbd.control.torque_law import TorqueLaw

__all__ = [
    "SCENE_TORSIONAL_FRICTION",
    "ContactForceQP",
    "ContactForces",
    "ContactKinematics",
    "ControlInputError",
    "ControllerParams",
    "ControllerStep",
    "ForceRamp",
    "FrictionPyramid",
    "GraspForceController",
    "IntegralForceFeedback",
    "SoftFingerPyramid",
    "SoftWrenchTerm",
    "TargetsLike",
    "TorqueLaw",
    "build_grasp_force_problem",
    "check_solver",
    "cone_violation",
    "grasp_matrix",
    "least_violation_forces",
    "make_backend",
    "minimum_jerk",
    "optimal_contact_forces",
    "project_into_cone",
    "scale_into_limits",
    "skew",
    "soft_cone_violation",
    "soft_grasp_matrix",
    "solve_grasp_force_problem",
    "tangent_basis",
]
