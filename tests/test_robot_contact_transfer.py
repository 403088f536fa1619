"""The default grasp as geometry (pbd.robot.contact_transfer): any instrumented object gets a
valid default contact set for every robot, not only the reference prism whose pad names the TOMLs use."""

from __future__ import annotations

import numpy as np
import pytest
from object_layouts import box_layout, cylinder_layout, prism_layout, random_rotation

from pbd.robot import load_hand
from pbd.robot.contact_transfer import transfer_pads
from pbd.robot.grasp_posture import default_prism_contacts
from pbd.robot.scene import layout_pose
from pbd.sensing import SensorLayout, matsuo_prism
from pbd.targets import default_contact_set

ROBOTS = ("allegro_right", "allegro_left", "trifinger")


def _layouts() -> dict[str, SensorLayout]:
    rng = np.random.default_rng(10)
    return {
        "hex-26mm": prism_layout(6, 0.013, 60, rng=rng, pitch=0.011, name="heldout-prism"),
        "square": prism_layout(4, 0.02, 48, rng=rng, name="square"),
        "octagon": prism_layout(8, 0.018, 64, rng=rng, name="octagon", prefix="pad"),
        "hex-two-columns": prism_layout(6, 0.03, 72, rng=rng, lateral_cols=2, pos_noise=3e-4, name="hex2"),
        "box": box_layout((0.04, 0.03, 0.08), 48, rng=rng),
        "box-ends": box_layout((0.05, 0.05, 0.06), 60, rng=rng, ends=True),
        "cylinder": cylinder_layout(0.02, 0.08, 60, rng=rng),
        "cylinder-helix": cylinder_layout(0.025, 0.1, 48, rng=rng, helix=True),
        "square-moved": prism_layout(
            4, 0.02, 48, rng=rng, rot=random_rotation(np.random.default_rng(3)), shift=np.array([0.01, -0.02, 0.03])
        ),
    }


LAYOUTS = _layouts()


def _renamed_reference() -> SensorLayout:
    ref = matsuo_prism()
    names = tuple(f"s{i + 1:02d}" for i in range(ref.n_sensors))
    return SensorLayout(
        name="renamed", names=names, positions=ref.positions, normals=ref.normals, reading_units="N", saturation=100.0
    )


@pytest.mark.parametrize("robot", ROBOTS)
def test_reference_prism_keeps_the_named_pads(robot) -> None:
    hand = load_hand(robot)
    table = hand.config.raw["grasp"]["default_contacts"]
    assert {c.finger: c.pad for c in default_prism_contacts(hand, matsuo_prism())} == table
    ref = matsuo_prism()
    assert transfer_pads(ref, list(table.values()), ref) == list(table.values())


@pytest.mark.parametrize("robot", ROBOTS)
def test_same_geometry_other_names_gets_the_same_pads(robot) -> None:
    hand = load_hand(robot)
    ref, renamed = matsuo_prism(), _renamed_reference()
    table = hand.config.raw["grasp"]["default_contacts"]
    got = {c.finger: c.pad for c in default_prism_contacts(hand, renamed)}
    assert got == {f: renamed.names[ref.index(p)] for f, p in table.items()}


@pytest.mark.parametrize("name", sorted(LAYOUTS))
@pytest.mark.parametrize("robot", ROBOTS)
def test_default_contact_set_on_any_object(robot, name) -> None:
    """One distinct pad of the object per finger, in hand order, each facing its pre_grasp fingertip."""
    hand, layout = load_hand(robot), LAYOUTS[name]
    cs = default_contact_set(hand, layout)
    assert cs.fingertips == hand.fingertips
    assert all(s in layout.names for s in cs.sensors)
    assert len(set(cs.sensors)) == len(cs.sensors)
    idx = [layout.index(str(s)) for s in cs.sensors]
    np.testing.assert_allclose(cs.points, layout.positions[idx])
    np.testing.assert_allclose(cs.normals, -layout.normals[idx] / np.linalg.norm(layout.normals[idx], axis=1)[:, None])
    pos, rot = layout_pose(hand, layout)  # where the scene puts the layout's frame
    tips = hand.fingertip_positions(hand.posture("pre_grasp"))
    world_p = layout.positions[idx] @ rot.T + pos
    world_n = layout.normals[idx] @ rot.T
    assert np.all(np.einsum("ij,ij->i", tips - world_p, world_n) > 0)
    assert default_contact_set(hand, layout).sensors == cs.sensors  # deterministic


@pytest.mark.parametrize("robot", ROBOTS)
def test_the_layout_frame_does_not_matter(robot) -> None:
    """The grasp is chosen in the object's own frame: a rotated, shifted copy of a layout gets the same pads."""
    hand = load_hand(robot)
    assert (
        default_contact_set(hand, LAYOUTS["square-moved"]).sensors
        == default_contact_set(hand, LAYOUTS["square"]).sensors
    )


def test_transfer_follows_the_face_direction() -> None:
    """On a prism with other faces the reference's pad normal is matched as closely as the object allows."""
    hand = load_hand("allegro_right")
    ref = matsuo_prism()
    table = hand.config.raw["grasp"]["default_contacts"]
    for name in ("square", "octagon", "hex-26mm"):
        layout = LAYOUTS[name]
        got = {c.finger: c.pad for c in default_prism_contacts(hand, layout)}
        face_normals = np.unique(np.round(layout.normals, 6), axis=0)
        for finger, pad in table.items():
            n_ref = ref.normals[ref.index(pad)]
            best = float(np.max(face_normals @ n_ref))
            assert float(layout.normals[layout.index(got[finger])] @ n_ref) == pytest.approx(best, abs=1e-6)


@pytest.mark.slow
@pytest.mark.parametrize("robot", ["allegro_right", "trifinger"])
def test_pipeline_runs_a_screw_demo_on_a_square_prism(robot, tmp_path) -> None:
    """Issue 10's first failure: a demo on the user's own object (pads named s01.., not ours) no
    longer stops at the pad names; the run completes with finite figures on the object's pads."""
    import json

    from pbd import logs
    from pbd.pipeline import run_pipeline
    from pbd.synth import synthesize

    layout = prism_layout(4, 0.02, 48, rng=np.random.default_rng(0), name="user-square")
    demo = tmp_path / "square.h5"
    logs.save(synthesize("screw", seed=0, duration_scale=0.4, layout=layout), demo)
    summary = run_pipeline(demo, robot=robot, out_dir=tmp_path / "run", progress=False)
    for key in ("force_rms_rel_target", "force_rms_rel_steady", "cfi_rel_error_max", "roundtrip_agreement"):
        assert np.isfinite(summary[key]), key
    assert summary["nonfinite_torques"] == 0
    targets = json.loads((tmp_path / "run" / "targets.json").read_text())
    used = {s for p in targets["primitives"] if p["kind"] == "contact" for s in p["sensors"] if s is not None}
    assert used and used <= set(layout.names)


def test_targets_use_the_scene_pose_of_a_moved_layout() -> None:
    """The weight direction and the static joint torques of the targets are taken in the frame the
    scene gives the layout (layout_pose), not at the robot file's pose of the reference prism."""
    from pbd.targets.contact_selection import joint_torques, object_pose
    from pbd.targets.force_targets import weight_wrench
    from pbd.targets.mapping import task_wrench

    hand = load_hand("allegro_right")
    moved = LAYOUTS["square-moved"]
    pos, rot = layout_pose(hand, moved)
    toml_rot = object_pose(hand)[1]
    assert not np.allclose(rot, toml_rot)  # the case that matters: the layout frame is rotated
    np.testing.assert_allclose(task_wrench("weight", 0.2, hand, moved), weight_wrench(0.2, rot))
    assert not np.allclose(task_wrench("weight", 0.2, hand, moved), task_wrench("weight", 0.2, hand))
    q = np.asarray(hand.posture("pre_grasp"), dtype=float)
    points = moved.positions[:4]
    forces = -moved.normals[:4]
    tau = joint_torques(hand, q, points, forces, layout=moved)
    jac = hand.contact_jacobians(q, points @ rot.T + pos)
    expected = np.asarray(hand.gravity(q)) + sum(jac[j].T @ (rot @ forces[j]) for j in range(4))
    np.testing.assert_allclose(tau, expected, atol=1e-12)
    # the reference prism keeps the robot file's pose exactly
    ref = matsuo_prism()
    np.testing.assert_array_equal(object_pose(hand, ref)[1], toml_rot)
