"""Scene: joint mapping by name, contact settings, object fixtures, pad readings and fingertip forces."""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest

from pbd.errors import SceneError
from pbd.robot import (
    CONTACT_SETTINGS,
    build_scene,
    contact_targets,
    default_prism_contacts,
    fingertip_contact_forces,
    grasp_posture,
    load_robot_config,
    pad_readings,
)
from pbd.robot.hand_model import HandModel
from pbd.sensing import matsuo_prism

LAYOUT = matsuo_prism()


@pytest.fixture(scope="module")
def allegro():
    return build_scene("allegro_right", LAYOUT, fixture="fixed")


@pytest.fixture(scope="module", params=["allegro_right", "trifinger"])
def pressed(request: pytest.FixtureRequest):
    """Hand without dry friction, at its default grasp, pressing each tip with a known force."""
    cfg = dataclasses.replace(load_robot_config(request.param), frictionloss=0.0)
    hand = HandModel(cfg)
    scene = build_scene(hand, LAYOUT, fixture="fixed")
    contacts = default_prism_contacts(hand, LAYOUT)
    scene.set_q(grasp_posture(hand, scene, contacts))
    fingers, points, normals, _ = contact_targets(hand, scene, contacts)
    commanded = np.zeros((hand.n_fingers, 3))
    commanded[fingers] = -normals * np.linspace(2.0, 5.0, len(fingers))[:, None]  # into the object
    for _ in range(1500):
        q = scene.q
        scene.ctrl = hand.gravity(q) + np.einsum("mkn,mk->n", hand.contact_jacobians(q), commanded)
        scene.step()
    scene.forward()
    return scene, contacts, fingers, points, normals, commanded


def test_contact_settings_in_model(allegro) -> None:
    m = allegro.model
    cs = CONTACT_SETTINGS
    assert m.opt.timestep == cs.timestep == 0.001
    assert m.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert m.opt.solver == mujoco.mjtSolver.mjSOL_NEWTON
    assert m.opt.impratio == pytest.approx(10.0)
    for geoms in allegro._ix.tip_geoms:
        assert np.all(m.geom_condim[geoms] == 4)
    # joint parameters replaced by the config's
    cfg = allegro.hand.config
    np.testing.assert_allclose(m.dof_damping[allegro._ix.dof], cfg.damping)
    np.testing.assert_allclose(m.dof_armature[allegro._ix.dof], cfg.armature)
    np.testing.assert_allclose(m.dof_frictionloss[allegro._ix.dof], cfg.frictionloss)
    np.testing.assert_allclose(m.actuator_ctrlrange[allegro._ix.act, 1], allegro.hand.torque_limit)


def test_ctrl_and_q_map_by_name(allegro) -> None:
    m, d = allegro.model, allegro.data
    names = allegro.joint_names
    assert names != tuple(m.joint(i).name for i in range(m.njnt))  # orders differ: mapping matters
    tau = np.linspace(-0.6, 0.6, len(names))
    allegro.ctrl = tau
    q = np.clip(np.linspace(0.1, 0.5, len(names)), allegro.hand.lower, allegro.hand.upper)
    allegro.set_q(q)
    for k, name in enumerate(names):
        j = m.joint(name)
        assert d.qpos[j.qposadr[0]] == q[k]
        assert d.qfrc_actuator[j.dofadr[0]] == pytest.approx(tau[k], abs=1e-12)
    np.testing.assert_array_equal(allegro.q, q)
    np.testing.assert_array_equal(allegro.ctrl, tau)
    allegro.ctrl = np.full(len(names), 5.0)  # beyond the limit: MuJoCo clamps to ±torque_limit
    allegro.forward()
    np.testing.assert_allclose(d.qfrc_actuator[allegro._ix.dof], allegro.hand.torque_limit)
    allegro.ctrl = np.zeros(len(names))
    with pytest.raises(SceneError, match="shape"):
        allegro.ctrl = np.zeros(3)
    with pytest.raises(SceneError, match="non-finite"):
        allegro.ctrl = np.full(len(names), np.nan)


def test_step_advances_time(allegro) -> None:
    allegro.reset("open")
    allegro.step(5)
    assert allegro.time == pytest.approx(0.005)
    allegro.reset("open")
    assert allegro.time == 0.0


def test_object_pose_and_frames(allegro) -> None:
    cfg = allegro.hand.config
    pose = allegro.object_pose
    assert pose.shape == (7,)
    np.testing.assert_allclose(pose[:3], cfg.object_pos, atol=1e-12)
    assert np.linalg.norm(pose[3:]) == pytest.approx(1.0)
    pts = allegro.world_points(LAYOUT.positions)
    np.testing.assert_allclose(allegro.object_points(pts), LAYOUT.positions, atol=1e-12)
    # prism axis across the fingers: world y
    np.testing.assert_allclose(allegro.world_directions([0.0, 0.0, 1.0]), [0.0, 1.0, 0.0], atol=1e-12)


def test_fixtures() -> None:
    free = build_scene("trifinger", LAYOUT, fixture="free")
    start = free.object_pose
    free.step(800)  # released: falls onto the floor
    free.forward()
    end = free.object_pose
    floor_z = free.hand.config.floor_z
    assert end[2] == pytest.approx(floor_z + LAYOUT.object["apothem"], abs=2e-3) or end[2] == pytest.approx(
        floor_z + LAYOUT.object["height"] / 2, abs=2e-3
    )
    assert end[2] < start[2] - 0.2
    with pytest.raises(SceneError, match="free"):
        build_scene("trifinger", LAYOUT, fixture="fixed").set_object_pose(start)

    hinge = build_scene("trifinger", LAYOUT, fixture="hinge")
    body = hinge.model.body("object").id
    start = hinge.object_pose
    for _ in range(200):
        hinge.data.xfrc_applied[body, 3:] = [0.0, 0.0, 0.01]  # torque about the (vertical) prism axis
        hinge.step()
    hinge.forward()
    end = hinge.object_pose
    np.testing.assert_allclose(end[:3], start[:3], atol=1e-9)
    np.testing.assert_allclose(hinge.world_directions([0.0, 0.0, 1.0]), [0.0, 0.0, 1.0], atol=1e-9)
    assert abs(hinge.world_directions([1.0, 0.0, 0.0])[1]) > 0.05  # it turned

    fixed = build_scene("trifinger", LAYOUT, fixture="fixed")
    start = fixed.object_pose
    fixed.step(100)
    np.testing.assert_array_equal(fixed.object_pose, start)
    with pytest.raises(SceneError, match=r"unknown object fixture 'welded'; valid: free, hinge, fixed$"):
        build_scene("trifinger", LAYOUT, fixture="welded")


def test_open_hand_has_no_contact(allegro) -> None:
    allegro.reset("open")
    contacts = allegro.fingertip_contacts()
    assert not contacts.in_contact.any()
    np.testing.assert_array_equal(contacts.forces, 0.0)
    np.testing.assert_allclose(contacts.points, allegro.hand.fingertip_positions(allegro.q), atol=1e-12)
    assert np.all(np.isfinite(contacts.points))
    assert allegro.unwanted_contacts() == []
    np.testing.assert_array_equal(pad_readings(allegro), 0.0)


def test_fingertip_forces_equal_commanded(pressed) -> None:
    """Static hand, fixed object, tau = g + J^T f: the contact force on the object is f."""
    scene, _, fingers, _, normals, commanded = pressed
    assert np.abs(scene.qdot).max() < 1e-6
    contacts = scene.fingertip_contacts()
    assert contacts.in_contact[fingers].all()
    np.testing.assert_allclose(contacts.forces, commanded, atol=1e-6)
    np.testing.assert_allclose(fingertip_contact_forces(scene), contacts.forces)
    # force ON the object points into it: negative along the outward pad normal
    assert np.all(np.einsum("ij,ij->i", contacts.forces[fingers], normals) < 0)
    assert scene.unwanted_contacts() == []


def test_pads_read_tip_normal_force(pressed) -> None:
    scene, contacts_spec, fingers, points, normals, _ = pressed
    readings = scene.pad_readings()
    assert readings.shape == (60,)
    forces = scene.fingertip_contacts()
    idx = [LAYOUT.index(c.pad) for c in contacts_spec]
    normal = -np.einsum("ij,ij->i", forces.forces[fingers], normals)
    np.testing.assert_allclose(readings[idx], normal, rtol=0.02)
    assert np.delete(readings, idx).max() < 1e-9
    # contact points on the pads (within the penetration depth)
    assert np.linalg.norm(forces.points[fingers] - points, axis=1).max() < 1e-3


@pytest.mark.parametrize("name", ["allegro_right", "trifinger"])
def test_free_object_held_by_balanced_forces(name: str) -> None:
    """Open-loop tau = g + J^T f with forces balancing the weight holds the free prism for 2 s.

    J is the Jacobian at the contact points (tip centre - r n), as force control needs: at the tip
    centres, a tangential force leaves an unbalanced moment r x f on the distal link that rolls the
    tips along the faces (trifinger: the prism then sinks ~20 mm in 2 s)."""
    import scipy.optimize

    scene = build_scene(name, LAYOUT, fixture="free")
    hand = scene.hand
    contacts = default_prism_contacts(hand, LAYOUT)
    scene.set_q(grasp_posture(hand, scene, contacts))
    fingers, points, normals, _ = contact_targets(hand, scene, contacts)
    weight = np.array([0.0, 0.0, LAYOUT.object["mass"] * 9.81])
    centre = scene.object_pose[:3]
    forces = np.zeros((hand.n_fingers, 3))
    if name == "trifinger":  # horizontal normals: squeeze 3 N, carry the weight by friction
        forces[fingers] = -3.0 * normals + weight / len(fingers)
    else:  # normals along z: normal forces alone balance force and moment
        wrench = np.vstack([-normals.T, np.cross(points - centre, -normals).T])
        sol = scipy.optimize.lsq_linear(wrench, np.r_[weight, 0.0, 0.0, 0.0], bounds=(1.5, 20.0))
        np.testing.assert_allclose(wrench @ sol.x, np.r_[weight, 0.0, 0.0, 0.0], atol=1e-9)
        forces[fingers] = -normals * sol.x[:, None]
    start = scene.object_pose
    for _ in range(2000):
        q = scene.q
        points = hand.fingertip_positions(q)
        points[fingers] -= hand.tip_radius * normals
        scene.ctrl = hand.gravity(q) + np.einsum("mkn,mk->n", hand.contact_jacobians(q, points), forces)
        scene.step()
    scene.forward()
    assert np.linalg.norm(scene.object_pose[:3] - start[:3]) < 5e-3
    assert scene.fingertip_contacts().in_contact[fingers].all()
    assert np.abs(scene.ctrl).max() < hand.torque_limit.min()


@pytest.mark.parametrize("name", ["allegro_right", "trifinger"])
def test_scene_model_matches_hand_model(name: str) -> None:
    """In the full scene (armature, damping, object, floor): positions, contact Jacobians and gravity
    agree with Pinocchio to 1e-9 at 50 random q; MuJoCo's mass matrix = Pinocchio's + armature."""
    scene = build_scene(name, LAYOUT, fixture="free")
    hand, m, d = scene.hand, scene.model, scene.data
    rng = np.random.default_rng(11)
    tips = [m.body(f).id for f in hand.fingertips]
    dof = scene._ix.dof
    worst = np.zeros(4)
    for _ in range(50):
        q = rng.uniform(hand.lower, hand.upper)
        scene.set_q(q)
        centres = hand.fingertip_positions(q)
        points = centres + rng.normal(scale=hand.tip_radius, size=centres.shape)
        jac = hand.contact_jacobians(q, points)
        mj_jac = np.zeros((hand.n_fingers, 3, m.nv))
        for j, body in enumerate(tips):
            mujoco.mj_jac(m, d, mj_jac[j], None, points[j], body)
        full = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, full)
        armature = np.diag(np.full(hand.n_joints, hand.config.armature))
        worst = np.maximum(
            worst,
            [
                np.abs(centres - d.xpos[tips]).max(),
                np.abs(jac - mj_jac[:, :, dof]).max(),
                np.abs(hand.gravity(q) - d.qfrc_bias[dof]).max(),
                np.abs(hand.mass_matrix(q) + armature - full[np.ix_(dof, dof)]).max(),
            ],
        )
    assert np.all(worst < 1e-9), worst


@pytest.mark.parametrize("name", ["allegro_right", "allegro_left", "trifinger"])
def test_scene_side_quantities_equal_pinocchio(name: str) -> None:
    """Scene.fingertip_positions / contact_jacobians / gravity (MuJoCo) = HandModel's (Pinocchio), 50 q, 1e-9."""
    scene = build_scene(name)
    hand = scene.hand
    rng = np.random.default_rng(11)
    worst = {"pos": 0.0, "jac": 0.0, "grav": 0.0}
    for _ in range(50):
        q = rng.uniform(hand.lower, hand.upper)
        scene.set_q(q, rng.normal(size=hand.n_joints))  # velocities must not enter gravity()
        tips = scene.fingertip_positions()
        dirs = rng.normal(size=tips.shape)
        points = tips + hand.tip_radius * dirs / np.linalg.norm(dirs, axis=1, keepdims=True)
        worst["pos"] = max(worst["pos"], np.abs(tips - hand.fingertip_positions(q)).max())
        jac_error = np.abs(scene.contact_jacobians(points) - hand.contact_jacobians(q, points)).max()
        worst["jac"] = max(worst["jac"], jac_error)
        worst["grav"] = max(worst["grav"], np.abs(scene.gravity() - hand.gravity(q)).max())
    assert max(worst.values()) < 1e-9, worst
    with pytest.raises(SceneError, match=r"shape \(\d, 3\)"):
        scene.contact_jacobians(np.zeros((1, 3)))


def test_build_scene_timestep() -> None:
    assert build_scene("trifinger", timestep=0.0005).model.opt.timestep == 0.0005
    with pytest.raises(SceneError, match=r"timestep must be .* \(0, 0.01\]"):
        build_scene("trifinger", timestep=0.0)
