"""Replicas of generated objects (no object entry: inferred): pads at the layout's places, a sphere
pressed onto a pad with a known force reads it, mass properties those of the shape; the scene
places any object where the robot TOML puts the reference prism, or at an explicit object_pose."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
from object_layouts import box_layout, cylinder_layout, prism_layout, random_rotation

from pbd.errors import SceneError
from pbd.objects import object_of_layout
from pbd.robot.objects import add_object_replica
from pbd.robot.scene import build_scene
from pbd.sensing import SensorLayout


def _layouts():
    rng = np.random.default_rng(21)
    rot, shift = random_rotation(rng), np.array([0.01, -0.02, 0.03])
    return {
        "octagon": prism_layout(8, 0.015, 64, rng=rng, rot=rot, shift=shift, pitch=0.014),
        "square": prism_layout(4, 0.024, 40, rng=rng, lateral_cols=2, pitch=0.014),
        "box": box_layout([0.05, 0.08, 0.12], 48, rng=rng, rot=rot),
        "cylinder": cylinder_layout(0.03, 0.12, 60, rng=rng, columns=12),
    }


LAYOUTS = _layouts()


def _press(layout: SensorLayout, i: int, force: float = 6.0, radius: float = 0.008) -> np.ndarray:
    spec = mujoco.MjSpec()
    spec.option.timestep = 0.001
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = 10.0
    spec.option.gravity = [0.0, 0.0, 0.0]
    replica = add_object_replica(spec, layout, pos=np.zeros(3), quat=np.array([1.0, 0, 0, 0]), fixture="fixed")
    ball = spec.worldbody.add_body(name="ball")
    ball.add_freejoint(name="ball_free")
    ball.add_geom(name="ball", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[radius, 0, 0], mass=0.2, condim=4)
    model = spec.compile()
    data = mujoco.MjData(model)
    p, n = layout.positions[i], layout.normals[i]
    data.qpos[:3] = p + (radius - 1e-4) * n
    data.qpos[3:7] = [1, 0, 0, 0]
    b = model.body("ball").id
    for _ in range(1500):
        data.xfrc_applied[b, :3] = -force * n
        data.qvel[3:] = 0.0
        mujoco.mj_step(model, data)
    mujoco.mj_forward(model, data)
    return data.sensordata[[model.sensor(s).adr[0] for s in replica.pad_sensors]]


@pytest.mark.parametrize("name", sorted(LAYOUTS))
def test_replica_pads_read_the_pressing_force(name: str) -> None:
    layout = LAYOUTS[name]
    for i in (0, layout.n_sensors // 2 + 1):
        readings = _press(layout, i)
        assert readings[i] == pytest.approx(6.0, rel=0.03), (name, i)
        assert np.delete(readings, i).max() < 1e-6


@pytest.mark.parametrize("name", sorted(LAYOUTS))
def test_replica_geometry_and_mass(name: str) -> None:
    layout = LAYOUTS[name]
    shape = object_of_layout(layout)
    spec = mujoco.MjSpec()
    replica = add_object_replica(spec, layout, pos=np.zeros(3), quat=np.array([1.0, 0, 0, 0]), fixture="fixed")
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    for i, site in enumerate(replica.pad_sites):
        np.testing.assert_allclose(data.site(site).xpos, layout.positions[i], atol=1e-12)
        np.testing.assert_allclose(data.site(site).xmat.reshape(3, 3)[:, 2], layout.normals[i], atol=1e-12)
    body = model.body(replica.body)
    assert body.mass[0] == pytest.approx(shape.mass_kg)
    np.testing.assert_allclose(np.sort(body.inertia), np.sort(np.linalg.eigvalsh(shape.inertia)), rtol=1e-6)
    np.testing.assert_allclose(data.xipos[body.id], shape.com, atol=1e-9)


def test_scene_puts_any_object_where_the_toml_puts_the_prism_or_at_object_pose() -> None:
    layout = LAYOUTS["octagon"]
    shape = object_of_layout(layout)
    scene = build_scene("allegro_right", layout, fixture="fixed")
    cfg = scene.hand.config
    np.testing.assert_allclose(scene.world_points(shape.centre), cfg.object_pos, atol=1e-12)
    # the object's axis goes where the prism's axis (its z) goes: world +y for the Allegro
    np.testing.assert_allclose(scene.world_directions(shape.axis), [0.0, 1.0, 0.0], atol=1e-9)
    q = np.array([math.cos(0.2), 0.0, math.sin(0.2), 0.0])
    moved = build_scene("allegro_right", layout, fixture="fixed", object_pose=([0.08, 0.0, 0.03], q))
    np.testing.assert_allclose(moved.object_pose[:3], [0.08, 0.0, 0.03], atol=1e-12)
    np.testing.assert_allclose(np.abs(moved.object_pose[3:] @ q), 1.0, atol=1e-12)
    assert moved.pad_readings().shape == (layout.n_sensors,)
    with pytest.raises(SceneError, match="object_pose"):
        build_scene("allegro_right", layout, object_pose=([0.0, 0.0], q))


def test_hull_and_mesh_objects_get_a_convex_mesh_replica(tmp_path) -> None:
    # pads on an irregular convex solid (a hull of random points): no prism, box or cylinder fits
    from pbd.objects import convex_hull

    rng = np.random.default_rng(4)
    solid = convex_hull(rng.uniform(-0.03, 0.03, (14, 3)))
    pts, nrm = solid.sample_surface(200, rng)
    keep = []
    for i in range(len(pts)):  # pads well inside a facet, 1 cm apart
        if all(np.linalg.norm(pts[i] - pts[j]) > 0.01 for j in keep) and len(keep) < 45:
            keep.append(i)
    layout = SensorLayout(name="pebble", names=tuple(f"q{i}" for i in keep), positions=pts[keep], normals=nrm[keep])
    shape = object_of_layout(layout)
    assert shape.kind == "hull"
    spec = mujoco.MjSpec()
    replica = add_object_replica(spec, layout, pos=np.zeros(3), quat=np.array([1.0, 0, 0, 0]), fixture="free")
    model = spec.compile()
    assert replica.geoms == ("object_hull",) and model.body("object").mass[0] == pytest.approx(shape.mass_kg)
    assert replica.joint == "object_free" and len(replica.pad_sensors) == len(keep)
