"""The glove path: the mug scene, the virtual glove on the robot hand, glove targets, and the
pipeline round trip (``pbd run <mug demo> --method tactile --model <model>``)."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from pbd.execution.virtual_glove import VirtualGlove, make_virtual_glove, region_weights
from pbd.primitives import Primitive, PrimitiveSequence, Segment
from pbd.robot import build_scene, load_hand
from pbd.robot.mug import MUG, cfi_frame, cylinder_inertia, is_glove_layout, support_feet
from pbd.sensing import matsuo_prism, tekscan_grip_glove
from pbd.targets.glove import HUMAN_FORCE_SCALE_KEY, glove_targets, scaled_sequence, torque_usage
from pbd.targets.tactile import region_gains

GLOVE = tekscan_grip_glove()


@pytest.fixture(scope="module")
def trifinger():
    return load_hand("trifinger")


@pytest.fixture(scope="module")
def tri_scene(trifinger):
    return build_scene(trifinger, GLOVE, fixture="free")


@pytest.fixture(scope="module")
def allegro():
    return load_hand("allegro_right")


def _sequence(levels: dict[str, str], means: dict[str, float]) -> PrimitiveSequence:
    prims = [
        Primitive(id=0, kind="noncontact", label="P7"),
        Primitive(id=1, kind="tactile", label="P5", region_levels=levels, region_means=means),
    ]
    segs = [Segment(0, 0.0, 0.998), Segment(1, 1.0, 2.998)]
    return PrimitiveSequence(method="tactile", primitives=prims, segments=segs, layout=GLOVE, rate=500.0)


# ----------------------------------------------------------------------------------------- mug
def test_cylinder_inertia_matches_mujoco() -> None:
    # MuJoCo computes a solid cylinder geom's inertia from its density: an independent closed form
    spec = mujoco.MjSpec()
    body = spec.worldbody.add_body(name="b")
    body.add_freejoint()
    r, h, m = 0.041, 0.095, 0.3
    body.add_geom(type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[r, h / 2, 0], mass=m)
    model = spec.compile()
    np.testing.assert_allclose(model.body_inertia[1], cylinder_inertia(m, r, h), rtol=1e-9)


def test_glove_layout_detection() -> None:
    assert is_glove_layout(GLOVE)
    assert not is_glove_layout(matsuo_prism())
    assert cfi_frame(matsuo_prism()) is not None and cfi_frame(matsuo_prism()).radius == matsuo_prism().radius
    frame = cfi_frame(GLOVE)
    assert frame.radius == pytest.approx(math.hypot(MUG.radius, MUG.height / 2))
    np.testing.assert_array_equal(frame.torque_origin, np.zeros(3))


@pytest.mark.parametrize("rpy", [(0.0, 0.0, 0.0), (-math.pi / 2, math.pi / 6, 0.0)])
def test_support_feet_lie_on_the_mug_surface(rpy: tuple[float, float, float]) -> None:
    import pinocchio as pin

    rot = pin.rpy.rpyToMatrix(np.array(rpy))
    feet = support_feet(MUG, rot)
    upright = abs(rot[2, 2]) > 0.7
    assert len(feet) == (3 if upright else 4)
    down = np.array([0.0, 0.0, -1.0])
    for p, n in feet:
        if upright:  # under the bottom rim, pads facing up
            assert abs(p[2]) == pytest.approx(MUG.height / 2)
            assert np.hypot(p[0], p[1]) < MUG.radius
        else:  # on the wall near the ends, below the axis
            assert np.hypot(p[0], p[1]) == pytest.approx(MUG.radius)
            assert abs(p[2]) > 0.4 * MUG.height
        assert float((rot @ n) @ down) > 0.5  # the support pushes the mug up


def test_mug_scene_rests_on_its_support(tri_scene) -> None:
    sc = tri_scene
    sc.reset("open")
    m = sc.model
    assert m.geom("object_mug").size[0] == pytest.approx(MUG.radius)
    assert m.geom("object_mug").size[1] == pytest.approx(MUG.height / 2)
    assert sc.replica.pad_sensors == () and sc.pad_readings().shape == (0,)
    assert float(m.body("object").mass[0]) == pytest.approx(MUG.mass)
    p0 = sc.object_pose.copy()
    for _ in range(500):  # 0.5 s, hand open, gravity on
        sc.step()
    sc.forward()
    assert np.linalg.norm(sc.object_pose[:3] - p0[:3]) < 5e-4  # settles on its pads (sub-mm)
    assert sc.unwanted_contacts() == []
    pairs = set(sc.contact_pairs())
    assert pairs == {("object", "mug_support")}


def test_handle_stays_away_from_the_fingertips(allegro) -> None:
    sc = build_scene(allegro, GLOVE, fixture="fixed")
    tips = allegro.fingertip_positions(allegro.posture("pre_grasp"))
    handle = sc.data.geom_xpos[sc.model.geom("object_handle1").id]
    assert np.min(np.linalg.norm(tips - handle, axis=1)) > 0.05


# ----------------------------------------------------------------------------------------- glove
def test_counts_invert_the_calibration(tri_scene) -> None:
    glove = VirtualGlove(tri_scene, force_scale=0.25)
    gains, offsets = region_gains(GLOVE, "total")
    h = np.arange(len(glove.regions)) * 15.0  # 0 .. 210 counts
    force = 0.25 * (h * np.array([gains[r] for r in glove.regions]) + np.array([offsets[r] for r in glove.regions]))
    np.testing.assert_array_equal(glove.counts(force, 0.25), h)
    # saturation and quantisation
    assert glove.counts(np.full(len(h), 1e3), 0.25).max() == GLOVE.saturation
    assert np.all(glove.counts(force * 1.001, 0.25) % 1 == 0)


def test_pattern_split_preserves_each_finger_force(tri_scene) -> None:
    levels = {
        "thumb_distal": "HighActive",
        "thumb_proximal": "LowActive",
        "index_distal": "HighActive",
        "middle_distal": "LowActive",
        "ring_distal": "LowActive",
        "palm": "LowActive",
    }
    means = {
        "thumb_distal": 220.0,
        "thumb_proximal": 60.0,
        "index_distal": 200.0,
        "middle_distal": 50.0,
        "ring_distal": 40.0,
        "palm": 80.0,
    }
    seq = _sequence(levels, means)
    glove = VirtualGlove(tri_scene, seq, force_scale=1.0)
    link_force = np.linspace(0.5, 2.0, len(glove.links))
    rf = glove.region_forces(1, link_force)
    w = region_weights(seq.primitives[1], GLOVE)
    fingers = glove._region_finger
    for j in range(tri_scene.hand.n_fingers):
        mk = fingers == j
        links = np.unique(glove._region_link[mk])
        assert rf[mk].sum() == pytest.approx(link_force[links].sum())
        wj = np.array([w.get(r, 0.0) for r in np.array(glove.regions)[mk]])
        if wj.sum() > 0:
            np.testing.assert_allclose(rf[mk], link_force[links].sum() * wj / wj.sum())
    # the palm has no finger: it reads its own link
    palm = glove.regions.index("palm")
    assert rf[palm] == pytest.approx(link_force[glove._region_link[palm]])
    # a noncontact primitive (no pattern): shared links split equally among their regions
    rf7 = glove.region_forces(0, link_force)
    share = np.bincount(glove._region_link, minlength=len(glove.links))
    np.testing.assert_allclose(rf7, link_force[glove._region_link] / share[glove._region_link])


def test_link_forces_match_mujoco_contact_forces(trifinger) -> None:
    # press finger0's tip on a welded mug with a constant joint torque; the glove's link forces are
    # the normal forces MuJoCo reports for the link-mug contacts (mj_contactForce, independent)
    sc = build_scene(trifinger, GLOVE, fixture="fixed")
    tg = glove_targets(
        _sequence({"thumb_distal": "HighActive"}, {"thumb_distal": 200.0}),
        trifinger,
        wrench="zero",
        clearance=0.0,
        pointing_weight=0.0,
    )
    pt = tg.for_primitive(1)
    q = pt.posture
    sc.reset(q)
    glove = VirtualGlove(sc)
    n_world = sc.world_directions(pt.normals)  # inward normals
    jac = trifinger.contact_jacobians(q, sc.world_points(pt.points))
    tau = trifinger.gravity(q) + jac[0].T @ (2.0 * n_world[0])  # finger0 pushes 2 N into the mug
    sc.ctrl = np.clip(tau, -trifinger.torque_limit, trifinger.torque_limit)
    sc.step(300)
    sc.forward()
    m, d = sc.model, sc.data
    mug = {m.geom(g).id for g in sc.replica.geoms if "foot" not in g}
    expected = np.zeros(len(glove.links))
    f6 = np.zeros(6)
    for i in range(d.ncon):
        c = d.contact[i]
        for g_link, g_obj in ((c.geom1, c.geom2), (c.geom2, c.geom1)):
            if g_obj in mug:
                body = m.body(m.geom_bodyid[g_link]).name
                if body in glove.links:
                    mujoco.mj_contactForce(m, d, i, f6)
                    expected[glove.links.index(body)] += f6[0]
    got = glove.link_forces()
    np.testing.assert_allclose(got, expected, atol=1e-9)
    assert got.sum() == pytest.approx(2.0, rel=0.1)  # the commanded push, on finger0's links


def test_make_virtual_glove_only_for_glove_scenes(trifinger, tri_scene) -> None:
    prism = build_scene(trifinger, matsuo_prism(), fixture="fixed")
    assert make_virtual_glove(prism) is None
    assert isinstance(make_virtual_glove(tri_scene), VirtualGlove)


# ----------------------------------------------------------------------------------------- targets
def test_glove_targets_fit_the_hand(trifinger) -> None:
    levels = {"thumb_distal": "HighActive", "index_distal": "HighActive", "middle_distal": "HighActive"}
    means = {"thumb_distal": 230.0, "index_distal": 220.0, "middle_distal": 210.0}
    seq = _sequence(levels, means)
    tg = glove_targets(seq, trifinger, wrench="zero", torque_share=0.5)
    s = tg.params[HUMAN_FORCE_SCALE_KEY]
    assert 0.0 < s < 1.0  # the human's 10-40 N per finger are beyond 1 N m joints
    assert torque_usage(tg, trifinger) <= 0.5 + 1e-9
    pt = tg.for_primitive(1)
    assert pt.extra[HUMAN_FORCE_SCALE_KEY] == s
    # the planned glove forces are the human's times s (one scale for the whole demo)
    unscaled = glove_targets(seq, trifinger, wrench="zero", force_scale=1.0, clearance=0.0, pointing_weight=0.0)
    np.testing.assert_allclose(
        pt.extra["glove_normal_forces"],
        s * np.asarray(unscaled.for_primitive(1).extra["glove_normal_forces"]),
        rtol=1e-9,
    )
    # balanced forces: zero net wrench
    assert np.abs(pt.forces.sum(axis=0)).max() < 1e-6
    scaled = scaled_sequence(seq, 0.5)
    assert scaled.primitives[1].region_means == {k: 0.5 * v for k, v in means.items()}
    assert scaled.primitives[1].region_levels == levels
    assert seq.primitives[1].region_means == means  # the original is untouched


def test_clearance_posture_keeps_tips_and_clears_links(allegro) -> None:
    from pbd.robot.mug_posture import clearance_posture, distal_clearance
    from pbd.targets.contact_selection import object_pose

    levels = {"thumb_distal": "HighActive", "index_distal": "HighActive", "middle_distal": "HighActive"}
    seq = _sequence(levels, {"thumb_distal": 230.0, "index_distal": 220.0, "middle_distal": 210.0})
    tg = glove_targets(seq, allegro, wrench="zero", clearance=0.0, pointing_weight=0.0)
    pt = tg.for_primitive(1)
    sc = build_scene(allegro, GLOVE, fixture="fixed")
    pos, rot = object_pose(allegro)
    nw = pt.normals @ rot.T
    centres = pt.points @ rot.T + pos - allegro.tip_radius * nw
    before = min(distal_clearance(sc, pt.posture).values())
    q, err, dmin = clearance_posture(
        sc, pt.posture, centres, pt.active, clearance=0.003, normals=nw, pointing_weight=1.0
    )
    assert err < 1e-4
    np.testing.assert_allclose(allegro.fingertip_positions(q)[pt.active], centres[pt.active], atol=1e-4)
    after = min(distal_clearance(sc, q).values())
    assert after > before + 5e-4  # measured: 0.2 mm -> 1.9 mm on Allegro
    assert dmin >= after - 1e-9  # over the active fingers' links only


# ----------------------------------------------------------------------------------------- end to end
def test_pipeline_round_trip_on_a_glove_demo(tmp_path) -> None:
    # ~12 s on the 2-core machine (execution of a 6.7 s demo on Allegro + training the classifier)
    from pbd import logs
    from pbd.pipeline import run_pipeline
    from pbd.segmentation.tactile import TactilePrimitiveClassifier
    from pbd.synth import TASKS

    model = TactilePrimitiveClassifier().fit([TASKS["glove-training"](seed=0)])
    model.save(tmp_path / "model.json")
    demo = TASKS["mug-displacement"](seed=1)
    logs.save(demo, tmp_path / "demo.h5")
    s = run_pipeline(
        tmp_path / "demo.h5", method="tactile", model=tmp_path / "model.json", out_dir=tmp_path / "out", progress=False
    )
    assert s["fixture"] == "free"
    assert s["fallbacks"] == 0 and s["nonfinite_torques"] == 0
    assert s["force_rms_rel_steady"] <= 0.02
    assert s["same_order"]
    assert s["roundtrip_agreement"] >= 0.9
    assert s["object_drift_m"] < 0.002
    assert s["wall_time_s"] < 180.0
    ex = logs.load(tmp_path / "out" / "exec.h5")
    assert ex.layout.name == GLOVE.name and ex.readings.shape[1] == GLOVE.n_sensors
    assert ex.rate == pytest.approx(500.0)
    assert np.all(ex.readings == np.rint(ex.readings)) and ex.readings.max() <= 255
    assert ex.meta["virtual_glove"]["split"] == "pattern"
