"""The MuJoCo scene: a hand (from its HandModel's URDF), the instrumented object replica, a floor.

Contact and solver settings live in ONE place, :data:`CONTACT_SETTINGS` (documented in
docs/robots.md). The hand is torque-controlled: one motor per joint (gear 1, control range
±torque_limit), written by joint name through :attr:`Scene.ctrl`; the simulator adds no
gravity compensation (the controller adds g(q)).

Joint vectors going in or out of a Scene are in ``hand.joint_names`` order; the mapping to
MuJoCo's own order is by name.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass

import mujoco
import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from pbd.errors import SceneError
from pbd.objects import MugGeometry, ObjectShape, handle_angle, is_hand_mounted
from pbd.robot.fingertip_contacts import FingertipContacts, read_fingertip_contacts
from pbd.robot.hand_model import HandModel, load_hand
from pbd.robot.mug import add_mug
from pbd.robot.objects import add_object_replica, replica_shape
from pbd.robot.replica import (
    DEFAULT_FRICTION,
    DEFAULT_HINGE_DAMPING,
    DEFAULT_SOLIMP,
    DEFAULT_SOLREF,
    ObjectReplica,
    ReplicaKeywords,
    check_fixture,
)
from pbd.robot.urdf import WORLD_LINK
from pbd.sensing import SensorLayout, matsuo_prism

__all__ = [
    "CONTACT_SETTINGS",
    "ContactSettings",
    "FingertipContacts",
    "Scene",
    "build_scene",
    "default_object_pose",
    "layout_pose",
    "rpy_to_quat",
]


@dataclass(frozen=True)
class ContactSettings:
    """Simulator settings that make a fingertip grasp hold (one place for all of them).

    Attributes
    ----------
    timestep : float
        [s] (1 ms).
    integrator : str
        "implicitfast" (implicit in joint damping, stable with light fingers).
    cone : str
        "elliptic" friction cones (exact Coulomb cone, not a pyramid).
    impratio : float
        Ratio of frictional to normal constraint impedance (10: friction barely slips).
    solver : str
        "Newton".
    iterations, tolerance :
        Solver iterations and tolerance.
    noslip_iterations : int
        MuJoCo's noslip post-pass (0: off); chosen from ``bench/creep.py`` (docs/execution.md).
    tip_condim : int
        4 on fingertip spheres (tangential + torsional friction).
    friction : tuple
        (sliding, torsional, rolling) of fingertips and object; MuJoCo combines by maximum, so
        the effective sliding coefficient at a tip contact is ``friction[0]``.
    hand_friction : tuple
        Friction of the other hand geoms.
    solref, solimp : tuple
        Contact softness of fingertips and object (MuJoCo's defaults: time constant 20 ms,
        damping ratio 1): a 5 N fingertip contact penetrates ~0.7 mm.
    """

    timestep: float = 0.001
    integrator: str = "implicitfast"
    cone: str = "elliptic"
    impratio: float = 10.0
    solver: str = "Newton"
    iterations: int = 100
    tolerance: float = 1e-10
    noslip_iterations: int = 10
    tip_condim: int = 4
    friction: tuple[float, float, float] = DEFAULT_FRICTION
    hand_friction: tuple[float, float, float] = (0.8, 0.005, 0.0001)
    solref: tuple[float, float] = DEFAULT_SOLREF
    solimp: tuple[float, float, float, float, float] = DEFAULT_SOLIMP


CONTACT_SETTINGS = ContactSettings()
"""The settings every scene uses unless one is passed explicitly."""


def rpy_to_quat(rpy: ArrayLike) -> NDArray[np.float64]:
    """URDF roll-pitch-yaw [rad] -> unit quaternion (w, x, y, z)."""
    rot = pin.rpy.rpyToMatrix(np.asarray(rpy, dtype=np.float64))
    q = pin.Quaternion(rot)
    return np.array([q.w, q.x, q.y, q.z])


def _apply_options(spec: mujoco.MjSpec, cs: ContactSettings) -> None:
    opt = spec.option
    opt.timestep = cs.timestep
    opt.integrator = {
        "euler": mujoco.mjtIntegrator.mjINT_EULER,
        "rk4": mujoco.mjtIntegrator.mjINT_RK4,
        "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
        "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
    }[cs.integrator]
    opt.cone = {"pyramidal": mujoco.mjtCone.mjCONE_PYRAMIDAL, "elliptic": mujoco.mjtCone.mjCONE_ELLIPTIC}[cs.cone]
    opt.solver = {
        "PGS": mujoco.mjtSolver.mjSOL_PGS,
        "CG": mujoco.mjtSolver.mjSOL_CG,
        "Newton": mujoco.mjtSolver.mjSOL_NEWTON,
    }[cs.solver]
    opt.impratio = cs.impratio
    opt.iterations = cs.iterations
    opt.tolerance = cs.tolerance
    opt.noslip_iterations = cs.noslip_iterations
    opt.gravity = [0.0, 0.0, -9.81]


@dataclass(frozen=True)
class _Index:
    qpos: NDArray[np.intp]
    dof: NDArray[np.intp]
    act: NDArray[np.intp]
    tip_geoms: tuple[NDArray[np.intp], ...]
    hand_bodies: NDArray[np.intp]
    object_body: int
    object_geoms: NDArray[np.intp]
    pad_sensor_adr: NDArray[np.intp]
    object_qpos: int | None


class Scene:
    """A hand, an instrumented object and a floor in MuJoCo, ready to step.

    Build with :func:`build_scene`. Attributes: ``hand`` (HandModel), ``layout``
    (SensorLayout of the object), ``model``/``data`` (MuJoCo), ``fixture``, ``replica``,
    ``settings`` (ContactSettings), ``joint_names`` (= hand.joint_names), ``build_seconds``.
    """

    def __init__(
        self,
        hand: HandModel,
        layout: SensorLayout,
        model: mujoco.MjModel,
        replica: ObjectReplica,
        fixture: str,
        settings: ContactSettings,
        build_seconds: float,
    ) -> None:
        self.hand = hand
        self.layout = layout
        self.model = model
        self.data = mujoco.MjData(model)
        self.replica = replica
        self.fixture = fixture
        self.settings = settings
        self.build_seconds = build_seconds
        self.joint_names = hand.joint_names
        m = model
        tip_geoms = []
        for frame in hand.fingertips:
            bid = m.body(frame).id
            geoms = np.flatnonzero((m.geom_bodyid == bid) & (m.geom_contype != 0))
            if len(geoms) == 0:
                raise SceneError(f"fingertip body {frame!r} of {hand.name!r} has no collision geom")
            tip_geoms.append(geoms)
        obj_id = m.body(replica.body).id
        hand_bodies = [m.body(name).id for name in hand.frame_names if name != WORLD_LINK]
        self._ix = _Index(
            qpos=np.array([m.joint(j).qposadr[0] for j in self.joint_names], dtype=np.intp),
            dof=np.array([m.joint(j).dofadr[0] for j in self.joint_names], dtype=np.intp),
            act=np.array([m.actuator(f"motor_{j}").id for j in self.joint_names], dtype=np.intp),
            tip_geoms=tuple(tip_geoms),
            hand_bodies=np.array(sorted(set(hand_bodies)), dtype=np.intp),
            object_body=obj_id,
            object_geoms=np.array([m.geom(g).id for g in replica.geoms], dtype=np.intp),
            pad_sensor_adr=np.array([m.sensor(s).adr[0] for s in replica.pad_sensors], dtype=np.intp),
            object_qpos=None if replica.joint is None else int(m.joint(replica.joint).qposadr[0]),
        )
        self._tip_bodies = np.array([m.body(frame).id for frame in hand.fingertips], dtype=np.intp)
        self._tip_of_geom = np.full(m.ngeom, -1, dtype=np.intp)
        for j, geoms in enumerate(self._ix.tip_geoms):
            self._tip_of_geom[geoms] = j
        self._is_object_geom = np.zeros(m.ngeom, dtype=bool)
        self._is_object_geom[self._ix.object_geoms] = True
        self._is_hand_body = np.zeros(m.nbody, dtype=bool)
        self._is_hand_body[self._ix.hand_bodies] = True
        self.reset("open" if "open" in hand.postures else None)

    # ----------------------------------------------------------- state
    @property
    def n_joints(self) -> int:
        """Number of hand joints n."""
        return self.hand.n_joints

    @property
    def time(self) -> float:
        """Simulation time [s]."""
        return float(self.data.time)

    @property
    def timestep(self) -> float:
        """Simulation step [s]."""
        return float(self.model.opt.timestep)

    @property
    def q(self) -> NDArray[np.float64]:
        """Joint angles (n,) [rad] in ``joint_names`` order (a copy)."""
        return self.data.qpos[self._ix.qpos].copy()

    @property
    def qdot(self) -> NDArray[np.float64]:
        """Joint velocities (n,) [rad/s] in ``joint_names`` order (a copy)."""
        return self.data.qvel[self._ix.dof].copy()

    def set_q(self, q: ArrayLike, qdot: ArrayLike | None = None, *, forward: bool = True) -> None:
        """Set hand joint angles (n,) [rad] (and velocities), then ``mj_forward``."""
        self.data.qpos[self._ix.qpos] = self._vec(q, "q")
        self.data.qvel[self._ix.dof] = 0.0 if qdot is None else self._vec(qdot, "qdot")
        if forward:
            self.forward()

    @property
    def ctrl(self) -> NDArray[np.float64]:
        """Joint torque commands (n,) [N m] in ``joint_names`` order (a copy)."""
        return self.data.ctrl[self._ix.act].copy()

    @ctrl.setter
    def ctrl(self, tau: ArrayLike) -> None:
        """Write torques (n,) [N m] by joint name; MuJoCo clamps to ±torque_limit."""
        vec = self._vec(tau, "ctrl")
        if not np.all(np.isfinite(vec)):
            raise SceneError(f"non-finite torque command {vec.tolist()} (joints {list(self.joint_names)})")
        self.data.ctrl[self._ix.act] = vec

    def _vec(self, value: ArrayLike, what: str) -> NDArray[np.float64]:
        arr = np.asarray(value, dtype=np.float64)
        if arr.shape != (self.n_joints,):
            raise SceneError(f"{what} must have shape ({self.n_joints},) in joint_names order, got {arr.shape}")
        return arr

    def step(self, n: int = 1) -> None:
        """Advance ``n`` timesteps with the current ``ctrl``. Call :meth:`forward` before reading contacts."""
        for _ in range(int(n)):
            mujoco.mj_step(self.model, self.data)

    def forward(self) -> None:
        """``mj_forward``: positions, contacts, contact forces and sensors for the current state."""
        mujoco.mj_forward(self.model, self.data)

    def reset(self, posture: str | ArrayLike | None = None) -> None:
        """Reset the simulation (object at its configured pose, at rest) with the hand in ``posture``."""
        mujoco.mj_resetData(self.model, self.data)
        if posture is not None:
            q = self.hand.posture(posture) if isinstance(posture, str) else np.asarray(posture, dtype=np.float64)
            self.data.qpos[self._ix.qpos] = self._vec(q, "posture")
        self.forward()

    # ----------------------------------------------------------- object
    @property
    def object_pose(self) -> NDArray[np.float64]:
        """Object pose (7,): position [m] and orientation quaternion (w, x, y, z) in the world."""
        b = self._ix.object_body
        return np.concatenate([self.data.xpos[b], self.data.xquat[b]])

    def set_object_pose(self, pose: ArrayLike) -> None:
        """Place a free object at pose (7,) (pos [m], quat wxyz) at rest; SceneError otherwise."""
        if self.fixture != "free" or self._ix.object_qpos is None:
            raise SceneError(f"set_object_pose needs fixture 'free', the scene's is {self.fixture!r}")
        arr = np.asarray(pose, dtype=np.float64)
        if arr.shape != (7,):
            raise SceneError(f"object pose must be (7,) pos + quat wxyz, got shape {arr.shape}")
        a = self._ix.object_qpos
        self.data.qpos[a : a + 3] = arr[:3]
        self.data.qpos[a + 3 : a + 7] = arr[3:] / np.linalg.norm(arr[3:])
        dof = int(self.model.jnt_dofadr[self.model.joint(self.replica.joint).id])
        self.data.qvel[dof : dof + 6] = 0.0
        self.forward()

    def world_points(self, points_object: ArrayLike) -> NDArray[np.float64]:
        """Object-frame points (..., 3) [m] -> world (..., 3) with the current object pose."""
        b = self._ix.object_body
        rot = self.data.xmat[b].reshape(3, 3)
        return np.asarray(points_object, dtype=np.float64) @ rot.T + self.data.xpos[b]

    def world_directions(self, vectors_object: ArrayLike) -> NDArray[np.float64]:
        """Object-frame directions (..., 3) -> world (..., 3)."""
        rot = self.data.xmat[self._ix.object_body].reshape(3, 3)
        return np.asarray(vectors_object, dtype=np.float64) @ rot.T

    def object_points(self, points_world: ArrayLike) -> NDArray[np.float64]:
        """World points (..., 3) [m] -> object frame (..., 3)."""
        b = self._ix.object_body
        rot = self.data.xmat[b].reshape(3, 3)
        return (np.asarray(points_world, dtype=np.float64) - self.data.xpos[b]) @ rot

    # ----------------------------------------------------------- sensing (see contact_sensing.py)
    # ----------------------------------------------------------- MuJoCo side of the hand's quantities
    def fingertip_positions(self) -> NDArray[np.float64]:
        """Tip-sphere centres (M, 3) [m], world frame, at the last ``mj_forward`` (``set_q`` calls it)."""
        return self.data.xpos[self._tip_bodies].copy()

    def contact_jacobians(self, points: ArrayLike) -> NDArray[np.float64]:
        """Translational Jacobians (M, 3, n) at world points (M, 3) [m] fixed to each fingertip (``mj_jac``).

        Columns in ``joint_names`` order; the state is the last ``mj_forward``'s.
        """
        pts = np.asarray(points, dtype=np.float64)
        n_tips = len(self._tip_bodies)
        if pts.shape != (n_tips, 3) or not np.all(np.isfinite(pts)):
            raise SceneError(f"contact points must be finite, shape ({n_tips}, 3) (one per fingertip); got {pts.shape}")
        out = np.empty((n_tips, 3, self.n_joints))
        jacp = np.zeros((3, self.model.nv))
        for j, body in enumerate(self._tip_bodies):
            mujoco.mj_jac(self.model, self.data, jacp, None, pts[j], int(body))
            out[j] = jacp[:, self._ix.dof]
        return out

    def gravity(self) -> NDArray[np.float64]:
        """Gravity torques g(q) (n,) [N m] in ``joint_names`` order: MuJoCo's bias force at zero velocity.

        Uses ``mj_rne`` at the last ``mj_forward``'s positions; the state's velocities are restored.
        """
        m, d = self.model, self.data
        qvel = d.qvel.copy()
        d.qvel[:] = 0.0
        bias = np.zeros(m.nv)
        try:
            mujoco.mj_comVel(m, d)  # mj_rne reads the body velocities cvel, not qvel
            mujoco.mj_rne(m, d, 0, bias)
        finally:
            d.qvel[:] = qvel
            mujoco.mj_comVel(m, d)
        return bias[self._ix.dof]

    def pad_readings(self) -> NDArray[np.float64]:
        """Normal force on each pad (N,) [N], layout order, from the last forward/step."""
        return self.data.sensordata[self._ix.pad_sensor_adr].copy()

    def fingertip_contacts(self) -> FingertipContacts:
        """Force each fingertip applies to the object, contact points, and which tips touch it.

        See :func:`pbd.robot.fingertip_contacts.read_fingertip_contacts` (after ``mj_forward``).
        """
        return read_fingertip_contacts(self.model, self.data, self._tip_of_geom, self._is_object_geom, self._tip_bodies)

    def contact_pairs(self) -> list[tuple[str, str]]:
        """(body1, body2) names of every active contact (after forward)."""
        m, d = self.model, self.data
        out = []
        for i in range(d.ncon):
            c = d.contact[i]
            out.append((m.body(m.geom_bodyid[c.geom1]).name, m.body(m.geom_bodyid[c.geom2]).name))
        return out

    def unwanted_contacts(self) -> list[tuple[str, str]]:
        """Contacts other than fingertip–object and object–floor, as (body1, body2) names.

        Those are hand–object with a non-tip geom, hand–hand, hand–floor: empty for a clean fingertip grasp.
        """
        m, d = self.model, self.data
        bad = []
        for i in range(d.ncon):
            c = d.contact[i]
            g1, g2 = int(c.geom1), int(c.geom2)
            tip_obj = (self._tip_of_geom[g1] >= 0 and self._is_object_geom[g2]) or (
                self._tip_of_geom[g2] >= 0 and self._is_object_geom[g1]
            )
            hand1 = self._is_hand_body[m.geom_bodyid[g1]]
            hand2 = self._is_hand_body[m.geom_bodyid[g2]]
            if tip_obj or not (hand1 or hand2):
                continue
            bad.append((m.body(m.geom_bodyid[g1]).name, m.body(m.geom_bodyid[g2]).name))
        return bad


def _exclude_palm_neighbours(spec: mujoco.MjSpec, hand: HandModel) -> None:
    """Exclude the contacts of the world-welded root link with its children.

    They would collide otherwise: MuJoCo filters parent-child pairs only when the parent moves.
    """
    for child in hand.urdf.root_children:
        spec.add_exclude(bodyname1=hand.urdf.root_link, bodyname2=child)


def _finish_hand(spec: mujoco.MjSpec, hand: HandModel, cs: ContactSettings) -> None:
    cfg = hand.config
    tips = set(hand.fingertips)
    for geom in spec.geoms:
        if geom.contype == 0 and geom.conaffinity == 0:
            continue
        if geom.parent.name in tips:
            geom.condim = cs.tip_condim
            geom.friction = list(cs.friction)
            geom.solref = list(cs.solref)
            geom.solimp = list(cs.solimp)
        else:
            geom.friction = list(cs.hand_friction)
    for joint in spec.joints:
        if joint.name not in hand.joint_names:
            continue
        joint.damping = [cfg.damping, 0.0, 0.0]
        joint.armature = cfg.armature
        joint.frictionloss = cfg.frictionloss
    limits = dict(zip(hand.joint_names, hand.torque_limit.tolist(), strict=True))
    for name in hand.joint_names:
        act = spec.add_actuator(name=f"motor_{name}", target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.gear = [1.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        act.ctrllimited = True
        act.ctrlrange = [-limits[name], limits[name]]
        act.forcelimited = True
        act.forcerange = [-limits[name], limits[name]]
    _exclude_palm_neighbours(spec, hand)


def _add_world(spec: mujoco.MjSpec, hand: HandModel, floor: bool, target: NDArray[np.float64]) -> None:
    cfg = hand.config
    if floor:
        spec.worldbody.add_geom(
            name="floor",
            type=mujoco.mjtGeom.mjGEOM_PLANE,
            size=[1.0, 1.0, 0.05],
            pos=[0.0, 0.0, cfg.floor_z],
            rgba=[0.55, 0.6, 0.65, 1.0],
        )
    spec.worldbody.add_light(name="key", pos=[0.5, -0.5, 1.0], dir=[-0.5, 0.5, -1.0], diffuse=[0.8, 0.8, 0.8])
    spec.worldbody.add_light(name="fill", pos=[-0.5, 0.5, 0.8], dir=[0.5, -0.5, -0.8], diffuse=[0.4, 0.4, 0.4])
    eye = target + cfg.camera_offset
    fwd = target - eye
    fwd /= np.linalg.norm(fwd)
    right = np.cross(fwd, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, fwd)
    spec.worldbody.add_camera(name="overview", pos=list(eye), xyaxes=[*right, *up], fovy=45.0)
    spec.visual.global_.offwidth = 1280
    spec.visual.global_.offheight = 960


def _replica_options(settings: ContactSettings, fixture: str, hinge_damping: float) -> ReplicaKeywords:
    """The replica builders' keywords of a scene: its fixture, and the fingertips' contact parameters."""
    return ReplicaKeywords(
        fixture=fixture,
        hinge_damping=hinge_damping,
        friction=settings.friction,
        solref=settings.solref,
        solimp=settings.solimp,
    )


def _add_glove_mug(
    spec: mujoco.MjSpec,
    hand: HandModel,
    layout: SensorLayout,
    options: ReplicaKeywords,
    floor: bool,
    pose: tuple[NDArray[np.float64], NDArray[np.float64]],
) -> ObjectReplica:
    """The mug of the glove tasks (:mod:`pbd.robot.mug`), handle away from the fingertips and palm."""
    cfg = hand.config
    pos, quat = pose
    rot = _quat_mat(quat)
    q_pre = hand.posture("pre_grasp") if "pre_grasp" in hand.postures else np.zeros(hand.n_joints)
    avoid = np.vstack([hand.fingertip_positions(q_pre), np.asarray(cfg.palm_pos, dtype=np.float64)[None]])
    return add_mug(
        spec,
        MugGeometry.from_object(layout.object),
        pos=pos,
        quat=quat,
        handle=handle_angle(rot, pos, avoid),
        floor_z=cfg.floor_z if floor else None,
        **options,
    )


def _quat_mat(quat: ArrayLike) -> NDArray[np.float64]:
    mat = np.zeros(9)
    q = np.asarray(quat, dtype=np.float64)
    mujoco.mju_quat2Mat(mat, q / np.linalg.norm(q))
    return mat.reshape(3, 3)


def _mat_quat(rot: NDArray[np.float64]) -> NDArray[np.float64]:
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(rot, dtype=np.float64).reshape(9))
    return q


def default_object_pose(
    hand: HandModel, shape: ObjectShape | None = None
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """World pose (pos (3,) [m], quat wxyz (4,)) of the layout frame of ``shape`` in the robot's scene.

    The pose puts ``shape``'s own frame (centre, axis) where the robot TOML's ``[scene] object_pos`` /
    ``object_rpy`` put the reference prism's. For the reference prism (centre at the layout origin,
    axis z) that is the TOML pose itself.
    """
    pos = np.asarray(hand.config.object_pos, dtype=np.float64)
    rot = _quat_mat(rpy_to_quat(hand.config.object_rpy))
    if shape is None:
        return pos.copy(), rpy_to_quat(hand.config.object_rpy)
    r_local = np.asarray(shape.rotation)
    c_local = np.asarray(shape.centre)
    rot_w = rot @ r_local.T  # world <- layout
    return pos - rot_w @ c_local, _mat_quat(rot_w)


_LAYOUT_POSES: list[tuple[HandModel, SensorLayout, tuple[NDArray[np.float64], NDArray[np.float64]]]] = []
"""The last few :func:`layout_pose` results (inferring the object takes tens of ms)."""


def layout_pose(hand: HandModel, layout: SensorLayout) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """World pose of ``layout``'s frame as :func:`build_scene` places it by default: position (3,) [m], rotation (3, 3).

    The reference prism (``object.kind`` "hexagonal_prism") and hand-mounted sensors: the TOML's
    ``[scene] object_pos`` / ``object_rpy`` for the layout frame; any other object:
    :func:`default_object_pose` of its replica (its own centre and axis at the TOML pose), so
    contact targets computed on the layout land on the replica the scene builds.
    """
    for h, lay, pose in _LAYOUT_POSES:
        if h is hand and lay is layout:
            return pose[0].copy(), pose[1].copy()
    if is_hand_mounted(layout) or (layout.object or {}).get("kind") == "hexagonal_prism":
        cfg = hand.config
        pose = (np.asarray(cfg.object_pos, dtype=np.float64).copy(), np.asarray(pin.rpy.rpyToMatrix(cfg.object_rpy)))
    else:
        pos, quat = default_object_pose(hand, replica_shape(layout))
        pose = (np.asarray(pos, dtype=np.float64), _quat_mat(quat))
    _LAYOUT_POSES.insert(0, (hand, layout, pose))
    del _LAYOUT_POSES[8:]
    return pose[0].copy(), pose[1].copy()


def _palm_to_world(
    hand: HandModel, pose: tuple[ArrayLike, ArrayLike]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    try:
        pos = np.asarray(pose[0], dtype=np.float64).reshape(3)
        quat = np.asarray(pose[1], dtype=np.float64).reshape(4)
    except (TypeError, ValueError, IndexError):
        raise SceneError(f"object_pose must be (pos (3,) [m], quat wxyz (4,)), got {pose!r}") from None
    if not (np.all(np.isfinite(pos)) and np.all(np.isfinite(quat)) and np.linalg.norm(quat) > 1e-9):
        raise SceneError(f"object_pose must be finite with a non-zero quaternion, got {pose!r}")
    r_palm = _quat_mat(rpy_to_quat(hand.config.palm_rpy))
    p_palm = np.asarray(hand.config.palm_pos, dtype=np.float64)
    return p_palm + r_palm @ pos, _mat_quat(r_palm @ _quat_mat(quat))


def build_scene(
    hand: HandModel | str,
    layout: SensorLayout | None = None,
    *,
    fixture: str = "free",
    floor: bool = True,
    settings: ContactSettings = CONTACT_SETTINGS,
    hinge_damping: float = DEFAULT_HINGE_DAMPING,
    timestep: float | None = None,
    object_pose: tuple[ArrayLike, ArrayLike] | None = None,
    shape: ObjectShape | None = None,
) -> Scene:
    """Assemble hand + object replica + floor into a MuJoCo model (MjSpec) and return a Scene.

    Parameters
    ----------
    hand : HandModel or robot name
    layout : SensorLayout, optional
        The instrumented object (default ``matsuo_prism()``): its replica (:func:`add_object_replica`,
        the object of :func:`pbd.objects.object_of_layout`) with one pad per sensor. Hand-mounted
        sensors (:func:`pbd.objects.sensor_mount`: a glove) get the held mug of :mod:`pbd.robot.mug`
        on its support instead (no pads; the hand wears the virtual glove of the execution).
    fixture : {"free", "hinge", "fixed"}
        How the object is held: free (falls on the floor if released), hinge about its axis
        with ``hinge_damping`` [N m s/rad], or welded.
    floor : bool
        Add the floor plane at the config's ``floor_z`` (catches a released object).
    settings : ContactSettings
        Solver and contact settings (default :data:`CONTACT_SETTINGS`).
    hinge_damping : float
        Viscous damping of the hinge fixture [N m s/rad].
    timestep : float, optional
        Simulation step [s]; overrides ``settings.timestep`` (default 0.001).
    object_pose : (pos (3,) [m], quat wxyz (4,)), optional
        Pose of the object's body frame (the layout's frame; the mug's own frame for a glove)
        relative to the palm mount (the robot TOML's ``palm_pos`` / ``palm_rpy``). Default
        :func:`default_object_pose`: the TOML's ``object_pos`` / ``object_rpy`` for the object's
        own frame (centre, axis).
    shape : pbd.objects.ObjectShape, optional
        The object, if already known (default from the layout).
    """
    t0 = time.perf_counter()
    if timestep is not None:
        if not (isinstance(timestep, int | float) and math.isfinite(timestep) and 0.0 < timestep <= 0.01):
            raise SceneError(f"timestep must be a number of seconds in (0, 0.01], got {timestep!r}")
        settings = dataclasses.replace(settings, timestep=float(timestep))
    if isinstance(hand, str):
        hand = load_hand(hand)
    if layout is None:
        layout = matsuo_prism()
    check_fixture(fixture)
    try:
        spec = mujoco.MjSpec.from_string(hand.urdf.mujoco_xml)
    except ValueError as exc:
        raise SceneError(f"{hand.config.urdf_path}: MuJoCo cannot read the URDF: {exc}") from exc
    spec.modelname = f"pbd_{hand.name}"
    _apply_options(spec, settings)
    _finish_hand(spec, hand, settings)
    hand_mounted = is_hand_mounted(layout)
    if shape is None and not hand_mounted and (layout.object or {}).get("kind") != "hexagonal_prism":
        shape = replica_shape(layout)
    if object_pose is None:
        pose = default_object_pose(hand, None if hand_mounted else shape)
    else:
        pose = _palm_to_world(hand, object_pose)
    options = _replica_options(settings, fixture, hinge_damping)
    if hand_mounted:  # sensors on the hand (virtual glove): the object is the held mug
        replica = _add_glove_mug(spec, hand, layout, options, floor, pose)
    else:
        replica = add_object_replica(spec, layout, pos=pose[0], quat=pose[1], shape=shape, **options)
    centre = shape.centre if shape is not None else np.zeros(3)
    _add_world(spec, hand, floor, pose[0] + _quat_mat(pose[1]) @ centre)
    try:
        model = spec.compile()
    except ValueError as exc:
        raise SceneError(f"scene for {hand.name!r} does not compile: {exc}") from exc
    if not math.isclose(model.opt.timestep, settings.timestep):
        raise SceneError("timestep not applied")  # pragma: no cover - defensive
    return Scene(hand, layout, model, replica, fixture, settings, time.perf_counter() - t0)
