"""``pbd targets`` (pbd.targets.commands): thin CLI over make_targets."""

from __future__ import annotations

import json

import numpy as np
import pytest

from pbd.cli import main
from pbd.primitives import Primitive, PrimitiveSequence, Segment
from pbd.robot import load_hand
from pbd.sensing import matsuo_prism
from pbd.targets import ForceTargets, default_contact_set


@pytest.fixture()
def sequence_file(tmp_path):
    lay = matsuo_prism()
    idx = [lay.index(k) for k in ("f4p7", "f4p4", "f1p6", "f1p3")]
    f = -np.array([6.0, 4.0, 6.0, 4.0])[:, None] * lay.normals[idx]
    w_t = (np.cross(lay.positions[idx], f) / lay.radius).T
    u_f, s_f, _ = np.linalg.svd(f.T)
    u_t, s_t, _ = np.linalg.svd(w_t)
    prim = Primitive(id=1, kind="contact", cfi_mean=np.concatenate([s_f[:3], s_t[:3]]), U_f=u_f, U_t=u_t)
    off = Primitive(id=0, kind="noncontact", cfi_mean=np.zeros(6))
    seq = PrimitiveSequence([off, prim], [Segment(0, 0.0, 1.0), Segment(1, 1.03, 2.0)], method="cfi", layout=lay)
    return seq.save(tmp_path / "prims.json")


def test_targets_command_writes_targets_and_embedded_copy(sequence_file, tmp_path, capsys) -> None:
    out, emb = tmp_path / "targets.json", tmp_path / "with_targets.json"
    argv = ["targets", str(sequence_file), "--robot", "allegro_right", "-o", str(out), "--embed", str(emb)]
    assert main([*argv, "--no-posture", "--no-select"]) == 0
    text = capsys.readouterr().out
    default = default_contact_set(load_hand("allegro_right"), matsuo_prism())
    assert ",".join(default.sensors) in text and "wrote" in text
    ft = ForceTargets.load(out)
    assert ft.robot == "allegro_right" and ft.ids == [0, 1]
    assert ft.params["select"] is False and ft.params["check_posture"] is False
    assert json.loads(emb.read_text())["targets"] == ft.to_dict()
    # refuses to overwrite without --force, exit status 2 and one line on stderr
    assert main([*argv, "--no-posture", "--no-select"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("pbd: error:") and "--force" in err
    assert main([*argv, "--no-posture", "--no-select", "--force", "--wrench", "zero", "--fixture", "free"]) == 0
    assert ForceTargets.load(out).params["fixture"] == "free"


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--robot", "nope", "-o", "x.json"], "unknown robot"),
        (["--robot", "allegro_right"], "--output"),
        (["--robot", "allegro_right", "-o", "x.json", "--wrench", "1,2"], "6 comma-separated finite numbers"),
    ],
)
def test_targets_command_errors(sequence_file, tmp_path, capsys, extra, message, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(["targets", str(sequence_file), *extra]) == 2
    assert message in capsys.readouterr().err


def test_targets_command_on_a_glove_sequence_matches_the_pipeline(tmp_path, capsys) -> None:
    """`pbd targets` on a tactile sequence scales the human's forces to the hand, as `pbd run` does."""
    from pbd.segmentation import TactilePrimitiveClassifier
    from pbd.synth import TASKS
    from pbd.targets.glove import HUMAN_FORCE_SCALE_KEY, glove_params, glove_targets

    clf = TactilePrimitiveClassifier().fit([TASKS["glove-training"](seed=0)])
    seq = clf.sequence(TASKS["mug-displacement"](seed=1))
    seq_path = tmp_path / "glove.json"
    seq.save(seq_path)
    out = tmp_path / "t.json"
    assert main(["targets", str(seq_path), "--robot", "trifinger", "-o", str(out)]) == 0
    assert "object mug" in capsys.readouterr().out
    got = ForceTargets.load(out)
    want = glove_targets(seq, load_hand("trifinger"), **glove_params(None))
    scale = got.params[HUMAN_FORCE_SCALE_KEY]
    assert 0.0 < scale <= 1.0 and scale == pytest.approx(want.params[HUMAN_FORCE_SCALE_KEY])
    for pid in want.ids:
        np.testing.assert_allclose(got.for_primitive(pid).forces, want.for_primitive(pid).forces, atol=1e-9)
    assert (
        main(
            [
                "targets",
                str(seq_path),
                "--robot",
                "trifinger",
                "-o",
                str(tmp_path / "u.json"),
                "--human-force-scale",
                "3",
            ]
        )
        == 2
    )
    assert "--human-force-scale" in capsys.readouterr().err
