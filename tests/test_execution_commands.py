"""`pbd execute` and `pbd replay` (MP4 offscreen) on the trifinger hand with hand-made targets."""

from __future__ import annotations

import numpy as np
import pytest

from pbd import logs
from pbd.cli import main
from pbd.control import optimal_contact_forces
from pbd.primitives import Primitive, PrimitiveSequence, Segment
from pbd.robot import load_hand
from pbd.robot.grasp_posture import ContactSpec, grasp_posture
from pbd.robot.scene import build_scene
from pbd.sensing import matsuo_prism
from pbd.targets import ForceTargets, PrimitiveTargets

RATE = 33.0


@pytest.fixture(scope="module")
def primitives_json(tmp_path_factory):
    hand = load_hand("trifinger")
    layout = matsuo_prism()
    scene = build_scene(hand, layout, fixture="hinge")
    # three tips on alternate faces, the grasp the trifinger's cage was designed around
    contacts = [ContactSpec(f, p) for f, p in zip(hand.fingers, ("f0p5", "f2p5", "f4p5"), strict=True)]
    q = grasp_posture(hand, scene, contacts)
    m = hand.n_fingers
    pts, nrm = np.zeros((m, 3)), np.zeros((m, 3))
    sensors: list[str | None] = [None] * m
    for c in contacts:
        j, i = hand.fingers.index(c.finger), layout.index(c.pad)
        pts[j], nrm[j], sensors[j] = layout.positions[i], -layout.normals[i], c.pad
    forces = optimal_contact_forces(pts, nrm, 0.5, np.zeros(6), f_min=2.0).forces
    z6, zm = np.zeros(6), np.zeros((m, 3))
    contact = PrimitiveTargets(
        1,
        "contact",
        hand.fingertips,
        np.ones(m, bool),
        tuple(sensors),
        pts,
        nrm,
        forces,
        z6,
        z6,
        z6,
        0.0,
        q,
        fingers=hand.fingers,
    )
    open_ = PrimitiveTargets(
        0,
        "noncontact",
        hand.fingertips,
        np.zeros(m, bool),
        (None,) * m,
        pts,
        nrm,
        zm,
        z6,
        z6,
        z6,
        0.0,
        None,
        fingers=hand.fingers,
    )
    targets = ForceTargets("trifinger", layout.name, 0.5, {0: open_, 1: contact}, lam=1 / layout.radius)
    p = 1 / RATE
    seq = PrimitiveSequence(
        [Primitive(0, "noncontact"), Primitive(1, "contact")],
        [Segment(0, 0.0, 0.8), Segment(1, 0.8 + p, 1.8), Segment(0, 1.8 + p, 2.2)],
        rate=RATE,
        layout=layout,
        targets=targets.to_dict(),
    )
    path = tmp_path_factory.mktemp("prims") / "primitives.json"
    seq.save(path)
    return path


def test_execute_and_replay(primitives_json, tmp_path, capsys):
    out = tmp_path / "exec.h5"
    video = tmp_path / "exec.mp4"
    rc = main(
        [
            "execute",
            str(primitives_json),
            "--robot",
            "trifinger",
            "-o",
            str(out),
            "--video",
            str(video),
            "--no-progress",
        ]
    )
    assert rc == 0
    assert "execution log" in capsys.readouterr().out
    log = logs.load(out)
    assert log.meta["robot"] == "trifinger"
    assert log.meta["scene_params"]["fixture"] == "hinge"
    assert log.channels["force_meas"].shape[1:] == (3, 3)
    assert video.stat().st_size > 1000
    # the execution records the targets it tracked: evaluation finds them without --targets
    seq = PrimitiveSequence.load(primitives_json)
    recorded = ForceTargets.from_dict(log.meta["targets"])
    assert recorded.ids == ForceTargets.from_dict(seq.targets).ids
    np.testing.assert_allclose(
        recorded.for_primitive(1).forces, ForceTargets.from_dict(seq.targets).for_primitive(1).forces
    )
    import json

    from pbd.evaluation import evaluate

    def cfi_json(lg, sq):
        return json.dumps(evaluate(lg, sq)["cfi"], sort_keys=True, default=str)

    with_embedded = cfi_json(log, seq)
    seq.targets = None
    assert cfi_json(log, seq) == with_embedded
    log.meta["targets"] = None
    assert cfi_json(log, seq) != with_embedded  # without any targets there is nothing to compare with
    # replay re-renders the same log (rebuilding the scene from the log's meta)
    again = tmp_path / "again.mp4"
    assert main(["replay", str(out), "--out", str(again), "--no-progress"]) == 0
    assert again.stat().st_size > 1000
    import imageio.v3 as iio

    frames = iio.imread(again, index=None)
    assert frames.shape[1:] == (480, 640, 3)
    assert frames.shape[0] == pytest.approx(log.n_frames / 2, abs=1)  # every 2nd prism frame: 16.5 fps
    assert frames.std() > 5  # not a blank image


def test_execute_refuses_to_overwrite(primitives_json, tmp_path, capsys):
    out = tmp_path / "x.h5"
    out.write_bytes(b"")
    assert main(["execute", str(primitives_json), "--robot", "trifinger", "-o", str(out), "--no-progress"]) == 2
    assert "output exists" in capsys.readouterr().err


def test_viewer_needs_a_display(primitives_json, tmp_path, monkeypatch, capsys):
    out = tmp_path / "exec.h5"
    assert main(["execute", str(primitives_json), "--robot", "trifinger", "-o", str(out), "--no-progress"]) == 0
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert main(["replay", str(out), "--viewer"]) == 2
    assert "no display" in capsys.readouterr().err
