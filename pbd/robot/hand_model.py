"""HandModel: the Pinocchio model of a robot hand, in the scene's world frame.

Joint vectors ``q`` (and torques) are ordered as :attr:`HandModel.joint_names` (Pinocchio's
order). MuJoCo orders joints differently: always map by name (``Scene`` does it for you).
"""

from __future__ import annotations

from functools import cached_property
from pathlib import Path

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from pbd.errors import ConfigError, RobotModelError, unknown_choice
from pbd.robot.config import RobotConfig, load_robot_config
from pbd.robot.input_error import HandInputError
from pbd.robot.urdf import PreparedUrdf, prepare_urdf
from pbd.sensing.regions import expand_region_map

__all__ = ["HandModel", "load_hand"]

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def _skew(v: NDArray[np.float64]) -> NDArray[np.float64]:
    """(..., 3) -> (..., 3, 3) cross-product matrices."""
    out = np.zeros((*v.shape[:-1], 3, 3))
    out[..., 0, 1], out[..., 0, 2] = -v[..., 2], v[..., 1]
    out[..., 1, 0], out[..., 1, 2] = v[..., 2], -v[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -v[..., 1], v[..., 0]
    return out


class HandModel:
    """Kinematics and dynamics of one hand (fixed palm), built from its robot config.

    Attributes
    ----------
    config : RobotConfig
    urdf : PreparedUrdf
        The URDF texts given to Pinocchio and MuJoCo (identical kinematics and inertias).
    model : pinocchio.Model
        Fixed-base model; its world frame is the scene's world frame.
    data : pinocchio.Data
        Scratch data used by the methods below (not thread-safe).
    joint_names : tuple of str, (n,)
        Order of every joint vector (q, torques, Jacobian columns).
    fingers : tuple of str, (M,)
        Finger names, e.g. ("index", "middle", "ring", "thumb").
    fingertips : tuple of str, (M,)
        Fingertip frame names (origin = centre of the tip sphere).
    tip_radius : float
        Tip sphere radius [m].
    torque_limit : ndarray, (n,)
        Symmetric joint torque limits [N m].
    lower, upper : ndarray, (n,)
        Joint position limits [rad].
    postures : dict[str, ndarray (n,)]
        Named postures ("open", "pre_grasp", ...), within the joint limits.
    regions : dict[str, str]
        Glove region -> link name.
    finger_joints : tuple of ndarray
        For each fingertip, the indices (into ``joint_names``) of the joints that move it.
    """

    def __init__(self, config: RobotConfig) -> None:
        self.config = config
        self.urdf: PreparedUrdf = prepare_urdf(config)
        try:
            self.model = pin.buildModelFromXML(self.urdf.pinocchio_xml)
        except (RuntimeError, ValueError) as exc:
            raise RobotModelError(f"{config.urdf_path}: Pinocchio cannot read the URDF: {exc}") from exc
        self.model.gravity = pin.Motion(np.array([0.0, 0.0, -9.81, 0.0, 0.0, 0.0]))
        self.data = self.model.createData()
        if self.model.nq != self.model.nv or self.model.nq != self.model.njoints - 1:
            raise RobotModelError(
                f"{config.urdf_path}: only 1-dof revolute/prismatic joints are supported "
                f"(nq={self.model.nq}, nv={self.model.nv}, joints={self.model.njoints - 1})"
            )
        self.joint_names: tuple[str, ...] = tuple(self.model.names[1:])
        self.fingers = config.fingers
        self.fingertips = config.fingertip_frames
        self.tip_radius = config.tip_radius
        body_frames = [f.name for f in self.model.frames if f.type == pin.FrameType.BODY]
        for frame in self.fingertips:
            if not self.model.existFrame(frame):
                raise RobotModelError(
                    f"{config.source}: fingertip frame {frame!r} is not in {config.urdf_path.name}; "
                    f"frames that exist: {body_frames}"
                )
        for region, link in config.regions.items():
            if not self.model.existFrame(link):
                raise RobotModelError(
                    f"{config.source} [regions]: {region} -> link {link!r} is not in "
                    f"{config.urdf_path.name}; links that exist: {body_frames}"
                )
        self._tip_ids = [int(self.model.getFrameId(f)) for f in self.fingertips]
        # the robot's map over the whole hand-region vocabulary (palm sub-areas fall back to the palm, ...)
        self.regions = expand_region_map(config.regions, f"{config.source} [regions]")
        self.lower = np.array(self.model.lowerPositionLimit, dtype=np.float64)
        self.upper = np.array(self.model.upperPositionLimit, dtype=np.float64)
        self.torque_limit = self._per_joint(config.torque_limit, "torque_limit")
        self.postures = {
            name: self.posture_vector(p, where=f"[postures.{name}]") for name, p in config.postures.items()
        }
        self.finger_joints = tuple(
            np.array(
                [j - 1 for j in self.model.supports[self.model.frames[int(fid)].parentJoint] if j > 0], dtype=np.intp
            )
            for fid in self._tip_ids
        )

    # ------------------------------------------------------------------ helpers
    @property
    def n_joints(self) -> int:
        """Number of joints n."""
        return len(self.joint_names)

    @property
    def n_fingers(self) -> int:
        """Number of fingertips M."""
        return len(self.fingertips)

    @property
    def name(self) -> str:
        """The robot's name (its config's)."""
        return self.config.name

    def _per_joint(self, value: float | dict[str, float], key: str) -> NDArray[np.float64]:
        if isinstance(value, dict):
            missing = [j for j in self.joint_names if j not in value]
            unknown = [j for j in value if j not in self.joint_names]
            if missing or unknown:
                raise ConfigError(
                    f"{self.config.source} [joints] {key}: missing joints {missing}, unknown joints {unknown}; "
                    f"joints: {list(self.joint_names)}"
                )
            return np.array([value[j] for j in self.joint_names], dtype=np.float64)
        return np.full(self.n_joints, float(value))

    def posture_vector(self, angles: dict[str, float], *, where: str = "posture") -> NDArray[np.float64]:
        """Joint vector (n,) from ``{joint name: angle [rad]}``; missing joints 0, clipped to the limits."""
        unknown = [j for j in angles if j not in self.joint_names]
        if unknown:
            raise ConfigError(unknown_choice("joint", unknown, self.joint_names, where=f"{self.config.source} {where}"))
        q = np.array([angles.get(j, 0.0) for j in self.joint_names], dtype=np.float64)
        return np.clip(q, self.lower, self.upper)

    def posture(self, name: str) -> NDArray[np.float64]:
        """A named posture (n,) [rad]; ConfigError listing the known ones."""
        if name not in self.postures:
            raise ConfigError(f"robot {self.name!r} has no posture {name!r}; postures: {sorted(self.postures)}")
        return self.postures[name].copy()

    def as_dict(self, q: ArrayLike) -> dict[str, float]:
        """Joint vector (n,) -> ``{joint name: value}``."""
        return dict(zip(self.joint_names, np.asarray(q, dtype=np.float64).tolist(), strict=True))

    def _q(self, q: ArrayLike) -> NDArray[np.float64]:
        arr = np.asarray(q, dtype=np.float64)
        if arr.shape != (self.n_joints,):
            raise HandInputError(f"q must have shape ({self.n_joints},) in joint_names order, got {arr.shape}")
        return arr

    @cached_property
    def frame_names(self) -> tuple[str, ...]:
        """Names of the body frames (links) of the model."""
        return tuple(f.name for f in self.model.frames if f.type == pin.FrameType.BODY)

    # ------------------------------------------------------------------ kinematics
    def fingertip_positions(self, q: ArrayLike) -> NDArray[np.float64]:
        """Tip sphere centres in the world, shape (M, 3) [m]."""
        qv = self._q(q)
        pin.framesForwardKinematics(self.model, self.data, qv)
        return np.array([self.data.oMf[fid].translation for fid in self._tip_ids])

    def fingertip_rotations(self, q: ArrayLike) -> NDArray[np.float64]:
        """Fingertip frame orientations in the world, shape (M, 3, 3)."""
        qv = self._q(q)
        pin.framesForwardKinematics(self.model, self.data, qv)
        return np.array([self.data.oMf[fid].rotation for fid in self._tip_ids])

    def frame_position(self, q: ArrayLike, frame: str) -> NDArray[np.float64]:
        """Origin of any frame in the world (3,) [m]."""
        if not self.model.existFrame(frame):
            raise RobotModelError(f"robot {self.name!r} has no frame {frame!r}; frames: {list(self.frame_names)}")
        pin.framesForwardKinematics(self.model, self.data, self._q(q))
        return np.array(self.data.oMf[self.model.getFrameId(frame)].translation)

    def contact_jacobians(self, q: ArrayLike, points: ArrayLike | None = None) -> NDArray[np.float64]:
        """Translational Jacobians of points rigidly attached to the fingertips, shape (M, 3, n).

        ``J_j = J_v(tip_j) - [p_j - o_j]_x J_w(tip_j)`` with the frame Jacobian in
        LOCAL_WORLD_ALIGNED (world axes at the tip centre ``o_j``), so ``v_{p_j} = J_j qdot``
        and a contact force ``f_j`` (world, applied BY the tip at ``p_j``) costs joint torques
        ``J_j^T f_j``.

        Parameters
        ----------
        q : (n,) [rad]
        points : (M, 3) [m], optional
            Contact points in the world, one per fingertip; default the tip sphere centres.
        """
        qv = self._q(q)
        pin.computeJointJacobians(self.model, self.data, qv)
        pin.updateFramePlacements(self.model, self.data)
        out = np.empty((self.n_fingers, 3, self.n_joints))
        centres = np.empty((self.n_fingers, 3))
        jw = np.empty((self.n_fingers, 3, self.n_joints))
        for j, fid in enumerate(self._tip_ids):
            jac = pin.getFrameJacobian(self.model, self.data, fid, _LWA)
            out[j] = jac[:3]
            jw[j] = jac[3:]
            centres[j] = self.data.oMf[fid].translation
        if points is None:
            return out
        pts = np.asarray(points, dtype=np.float64)
        if pts.shape != (self.n_fingers, 3):
            raise HandInputError(f"points must have shape ({self.n_fingers}, 3), got {pts.shape}")
        return out - _skew(pts - centres) @ jw

    def fingertip_kinematics(self, q: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Tip centres (M, 3) [m] and their translational Jacobians (M, 3, n) in one pass."""
        qv = self._q(q)
        pin.computeJointJacobians(self.model, self.data, qv)
        pin.updateFramePlacements(self.model, self.data)
        pos = np.empty((self.n_fingers, 3))
        jac = np.empty((self.n_fingers, 3, self.n_joints))
        for j, fid in enumerate(self._tip_ids):
            pos[j] = self.data.oMf[fid].translation
            jac[j] = pin.getFrameJacobian(self.model, self.data, fid, _LWA)[:3]
        return pos, jac

    def gravity(self, q: ArrayLike) -> NDArray[np.float64]:
        """Generalized gravity torques g(q), shape (n,) [N m] (torques that hold the hand still)."""
        return np.array(pin.computeGeneralizedGravity(self.model, self.data, self._q(q)))

    def mass_matrix(self, q: ArrayLike) -> NDArray[np.float64]:
        """Joint-space inertia M(q), shape (n, n) [kg m^2] (rigid bodies only, no armature)."""
        m = pin.crba(self.model, self.data, self._q(q))
        return np.triu(m) + np.triu(m, 1).T

    def nonlinear_effects(self, q: ArrayLike, v: ArrayLike) -> NDArray[np.float64]:
        """Coriolis, centrifugal and gravity torques C(q, v) v + g(q), shape (n,) [N m]."""
        return np.array(pin.nonLinearEffects(self.model, self.data, self._q(q), self._q(v)))

    def clip_torque(self, tau: ArrayLike) -> NDArray[np.float64]:
        """Torques clipped to ``±torque_limit`` (n,) [N m]."""
        return np.clip(np.asarray(tau, dtype=np.float64), -self.torque_limit, self.torque_limit)

    def __repr__(self) -> str:
        return f"HandModel({self.name!r}, n_joints={self.n_joints}, fingertips={list(self.fingertips)})"


def load_hand(name_or_path: str | Path | RobotConfig) -> HandModel:
    """Load a hand by robot name (``"allegro_right"``, ``"allegro_left"``, ``"trifinger"``) or TOML path.

    Raises
    ------
    RobotModelError
        Unknown robot (lists the known ones), missing URDF, or a config naming a frame the URDF
        lacks (lists the frames that exist).
    """
    config = name_or_path if isinstance(name_or_path, RobotConfig) else load_robot_config(name_or_path)
    return HandModel(config)
