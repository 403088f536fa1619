"""Robot hands: the hand model, the MuJoCo scene around it, what the object senses, grasp postures.

HandModel (Pinocchio, from a robot TOML + URDF), the Scene (hand + instrumented object replica +
floor, or the glove tasks' mug on its support), pad readings and fingertip contacts, grasp postures.

Importing this package sets ``MUJOCO_GL=egl`` when it is unset (before MuJoCo is imported), so
offscreen rendering works on machines without a display or GPU.
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

from pbd.robot.config import FARIA_REGIONS, RobotConfig, known_robots, load_robot_config, robots_dir
from pbd.robot.contact_sensing import fingertip_contact_forces, fingertip_contacts, pad_readings
from pbd.robot.grasp_posture import (
    ContactSpec,
    GraspCheck,
    check_grasp,
    contact_targets,
    default_prism_contacts,
    grasp_posture,
    solve_fingertip_ik,
)
from pbd.robot.hand_model import HandModel, load_hand
from pbd.robot.input_error import HandInputError
from pbd.robot.mug import MUG, MugGeometry, add_mug, is_glove_layout
from pbd.robot.objects import FIXTURES, ObjectReplica, add_prism_replica, prism_inertia
from pbd.robot.replica import ReplicaOptions
from pbd.robot.scene import CONTACT_SETTINGS, ContactSettings, FingertipContacts, Scene, build_scene, rpy_to_quat

__all__ = [
    "CONTACT_SETTINGS",
    "FARIA_REGIONS",
    "FIXTURES",
    "MUG",
    "ContactSettings",
    "ContactSpec",
    "FingertipContacts",
    "GraspCheck",
    "HandInputError",
    "HandModel",
    "MugGeometry",
    "ObjectReplica",
    "ReplicaOptions",
    "RobotConfig",
    "Scene",
    "add_mug",
    "add_prism_replica",
    "build_scene",
    "check_grasp",
    "contact_targets",
    "default_prism_contacts",
    "fingertip_contact_forces",
    "fingertip_contacts",
    "grasp_posture",
    "is_glove_layout",
    "known_robots",
    "load_hand",
    "load_robot_config",
    "pad_readings",
    "prism_inertia",
    "robots_dir",
    "rpy_to_quat",
    "solve_fingertip_ik",
]
