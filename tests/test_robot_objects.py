"""The prism replica: geometry matches the layout, mass properties closed form, pads read a
known normal force (a free sphere pushed with a known force onto one pad)."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from pbd.errors import SceneError
from pbd.robot.objects import add_prism_replica, prism_inertia
from pbd.sensing import SensorLayout, matsuo_prism

LAYOUT = matsuo_prism()


def _spec_with_ball(radius: float = 0.01, mass: float = 0.2) -> tuple[mujoco.MjSpec, object]:
    spec = mujoco.MjSpec()
    spec.option.timestep = 0.001
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = 10.0
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    replica = add_prism_replica(spec, LAYOUT, pos=np.zeros(3), quat=np.array([1.0, 0, 0, 0]), fixture="fixed")
    ball = spec.worldbody.add_body(name="ball", pos=[0.0, 0.0, 0.0])
    ball.add_freejoint(name="ball_free")
    ball.add_geom(name="ball", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[radius, 0, 0], mass=mass, condim=4)
    return spec, replica


def test_prism_inertia_closed_form() -> None:
    # hexagon of side s = 6 equilateral triangles; polar moment by numeric integration over the area
    s, m, h = 0.025, 0.253, 0.2
    rng = np.random.default_rng(0)
    pts = rng.uniform(-s, s, size=(400_000, 2))
    inside = np.all(
        np.abs(pts @ np.array([[math.cos(a), math.sin(a)] for a in np.arange(6) * math.pi / 3]).T)
        <= s * math.cos(math.pi / 6),
        axis=1,
    )
    pts = pts[inside]
    izz_mc = m * np.mean(np.sum(pts**2, axis=1))
    inertia = prism_inertia(m, s, h)
    assert inertia[2] == pytest.approx(izz_mc, rel=5e-3)
    assert inertia[0] == pytest.approx(m * np.mean(pts[:, 0] ** 2) + m * h**2 / 12, rel=5e-3)


def test_replica_geometry_matches_layout() -> None:
    spec, replica = _spec_with_ball()
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    assert len(replica.pad_sites) == LAYOUT.n_sensors == 60
    for i, site in enumerate(replica.pad_sites):
        np.testing.assert_allclose(data.site(site).xpos, LAYOUT.positions[i], atol=1e-12)
        # site z axis = outward normal
        np.testing.assert_allclose(data.site(site).xmat.reshape(3, 3)[:, 2], LAYOUT.normals[i], atol=1e-12)
    body = model.body(replica.body)
    assert body.mass[0] == pytest.approx(LAYOUT.object["mass"])
    # face geoms: outer face exactly at the apothem along each face normal
    for k in range(6):
        g = model.geom(f"object_face{k}")
        n = np.array([math.cos(k * math.pi / 3), math.sin(k * math.pi / 3), 0.0])
        outer = data.geom(g.name).xpos + g.size[0] * data.geom(g.name).xmat.reshape(3, 3)[:, 0]
        assert float(outer @ n) == pytest.approx(LAYOUT.object["apothem"], abs=1e-12)


def _press(pad: str, offset: np.ndarray, force: float = 7.5, radius: float = 0.01) -> np.ndarray:
    """Sphere (0.2 kg, no gravity) pushed with ``force`` along -n onto ``pad`` + offset; readings (60,)."""
    spec, replica = _spec_with_ball(radius)
    spec.option.gravity = [0.0, 0.0, 0.0]
    model = spec.compile()
    data = mujoco.MjData(model)
    i = LAYOUT.index(pad)
    p, n = LAYOUT.positions[i] + offset, LAYOUT.normals[i]
    data.qpos[:3] = p + (radius - 1e-4) * n
    data.qpos[3:7] = [1, 0, 0, 0]
    ball = model.body("ball").id
    for _ in range(2000):
        data.xfrc_applied[ball, :3] = -force * n
        data.qvel[3:] = 0.0  # no rolling: the test is about the normal force
        mujoco.mj_step(model, data)
    mujoco.mj_forward(model, data)
    return data.sensordata[[model.sensor(s).adr[0] for s in replica.pad_sensors]]


@pytest.mark.parametrize("pad", ["f0p4", "f3p9", "f5p0"])
def test_pad_reads_pressing_force(pad: str) -> None:
    """The pressed pad reads the applied normal force within 2 %, every other pad 0."""
    readings = _press(pad, np.zeros(3))
    i = LAYOUT.index(pad)
    assert readings[i] == pytest.approx(7.5, rel=0.02)
    assert np.delete(readings, i).max() < 1e-9


def test_pad_disc_edge() -> None:
    """Contact 3 mm off the pad centre (inside the 4.75 mm disc) reads; 7 mm off (between pads) does not."""
    along_axis = np.array([0.0, 0.0, 1.0])
    inside = _press("f2p5", 0.003 * along_axis)
    assert inside[LAYOUT.index("f2p5")] == pytest.approx(7.5, rel=0.02)
    outside = _press("f2p5", 0.007 * along_axis)
    assert outside.max() < 1e-9


def test_unknown_object_and_fixture() -> None:
    plain = SensorLayout.from_dict({**LAYOUT.to_dict(), "object": {"kind": "mug"}})
    with pytest.raises(SceneError, match="hexagonal_prism"):
        add_prism_replica(mujoco.MjSpec(), plain, pos=np.zeros(3), quat=np.array([1.0, 0, 0, 0]))
    with pytest.raises(SceneError, match="free"):
        add_prism_replica(mujoco.MjSpec(), LAYOUT, pos=np.zeros(3), quat=np.array([1.0, 0, 0, 0]), fixture="glued")


def test_every_replica_builder_takes_the_same_options() -> None:
    """The prism, any-object and mug builders share ReplicaOptions: one fixture check, one message."""
    from pbd.robot.mug import MUG, add_mug
    from pbd.robot.objects import add_object_replica
    from pbd.robot.replica import FIXTURES, ReplicaOptions

    pose = {"pos": np.zeros(3), "quat": np.array([1.0, 0, 0, 0])}
    messages = set()
    for build in (
        lambda **kw: add_prism_replica(mujoco.MjSpec(), LAYOUT, **pose, **kw),
        lambda **kw: add_object_replica(mujoco.MjSpec(), LAYOUT, **pose, **kw),
        lambda **kw: add_mug(mujoco.MjSpec(), MUG, **pose, **kw),
    ):
        with pytest.raises(SceneError) as err:
            build(fixture="glued")
        messages.add(str(err.value))
        for fixture in FIXTURES:
            replica = build(fixture=fixture, hinge_damping=0.02, friction=(0.5, 0.01, 0.0))
            assert replica.joint == {"free": "object_free", "hinge": "object_hinge", "fixed": None}[fixture]
    assert messages == {"unknown object fixture 'glued'; valid: free, hinge, fixed"}
    assert ReplicaOptions().fixture == "free" and ReplicaOptions().hinge_damping == 0.005


def test_replica_options_reach_the_geoms() -> None:
    spec = mujoco.MjSpec()
    add_prism_replica(
        spec,
        LAYOUT,
        pos=np.zeros(3),
        quat=np.array([1.0, 0, 0, 0]),
        fixture="hinge",
        hinge_damping=0.03,
        friction=(0.5, 0.01, 0.0002),
        solref=(0.01, 0.9),
    )
    model = spec.compile()
    face = model.geom("object_face0")
    np.testing.assert_allclose(face.friction, [0.5, 0.01, 0.0002])
    np.testing.assert_allclose(face.solref, [0.01, 0.9])
    assert face.condim == 4
    assert model.joint("object_hinge").damping[0] == pytest.approx(0.03)


def test_robot_and_objects_modules_form_no_import_cycle() -> None:
    """No module of pbd.robot or pbd.objects imports, even lazily, one that imports it back."""
    import ast
    from pathlib import Path

    import pbd

    root = Path(pbd.__file__).parent
    edges: dict[str, set[str]] = {}
    for pkg in ("robot", "objects"):
        for f in (root / pkg).glob("*.py"):
            if f.name == "__init__.py":
                continue
            name = f"pbd.{pkg}.{f.stem}"
            edges[name] = set()
            for node in ast.walk(ast.parse(f.read_text(encoding="utf-8"))):
                if isinstance(node, ast.ImportFrom) and node.module:
                    edges[name].add(node.module)

    def imported_by(start: str) -> set[str]:
        """Every module ``start`` imports, directly or through the others."""
        seen: set[str] = set()
        todo = [start]
        while todo:
            for nxt in edges.get(todo.pop(), set()):
                if nxt not in seen:
                    seen.add(nxt)
                    todo.append(nxt)
        return seen

    cyclic = sorted(m for m in edges if m in imported_by(m))
    assert not cyclic, cyclic
