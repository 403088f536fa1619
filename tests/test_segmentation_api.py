"""segment() / load_model() and the `pbd segment`, `pbd evaluate-segmentation` commands, and --plot."""

from __future__ import annotations

import json

import numpy as np
import pytest

from pbd.cli import main
from pbd.errors import ModelFormatError, SegmentationError
from pbd.logs import save
from pbd.primitives import PrimitiveSequence
from pbd.segmentation import EMSegmenter, TactilePrimitiveClassifier, load_model, segment
from pbd.synth import TASKS


@pytest.fixture(scope="module")
def screw_log():
    return TASKS["screw"](seed=2, duration_scale=0.5)


def test_segment_fits_and_applies_a_model(screw_log, tmp_path) -> None:
    seq, model = segment(screw_log, method="cfi", k=2)
    assert isinstance(model, EMSegmenter) and seq.method == "cfi" and seq.n_primitives == 2
    assert seq.primitives[0].kind == "noncontact" and seq.primitives[0].label == "noncontact"
    np.testing.assert_array_equal(seq.frame_labels(screw_log.time), model.labels_)
    path = model.save(tmp_path / "m.json")
    other = TASKS["screw"](seed=3, duration_scale=0.5)
    seq2, _ = segment(other, model=str(path))
    np.testing.assert_array_equal(seq2.frame_labels(other.time), model.predict_log(other))
    assert seq2.params["n_primitives_"] == 2
    with pytest.raises(SegmentationError, match="train-tactile"):
        segment(screw_log, method="tactile")
    with pytest.raises(SegmentationError, match="does not match"):
        segment(screw_log, method="tactile", model=model)
    with pytest.raises(SegmentationError, match="unknown method"):
        segment(screw_log, method="svm")


def test_load_model_dispatches_on_schema_and_tactile_method(tmp_path, capsys) -> None:
    train = TASKS["glove-training"](seed=0)
    clf = TactilePrimitiveClassifier().fit([train])
    p = clf.save(tmp_path / "tactile.json")
    loaded = load_model(p)
    assert isinstance(loaded, TactilePrimitiveClassifier)
    np.testing.assert_array_equal(loaded.classes_, clf.classes_)
    mug = TASKS["mug-reorientation"](seed=1)
    seq, used = segment(mug, method="tactile", model=str(p))
    assert isinstance(used, TactilePrimitiveClassifier)
    np.testing.assert_array_equal(seq.frame_labels(mug.time), used.predict_log(mug))
    mug_path = tmp_path / "mug.h5"
    save(mug, mug_path)
    assert (
        main(["segment", str(mug_path), "--method", "tactile", "--model", str(p), "-o", str(tmp_path / "t.json")]) == 0
    )
    assert PrimitiveSequence.load(tmp_path / "t.json").n_primitives >= 2
    (tmp_path / "x.json").write_text(json.dumps({"schema": "pbd.primitives/1"}))
    with pytest.raises(
        ModelFormatError, match=r"x\.json: unknown schema 'pbd\.primitives/1'; valid: .*\(not a segmentation model\)"
    ):
        load_model(tmp_path / "x.json")
    (tmp_path / "y.json").write_text("{not json")
    with pytest.raises(ModelFormatError, match=r"y\.json:1"):
        load_model(tmp_path / "y.json")


def test_cli_segment_evaluate_and_plot(screw_log, tmp_path, capsys) -> None:
    log_path = tmp_path / "screw.h5"
    save(screw_log, log_path)
    out, model, png = tmp_path / "p.json", tmp_path / "m.json", tmp_path / "seg.png"
    rc = main(["segment", str(log_path), "--k", "2", "-o", str(out), "--save-model", str(model), "--plot", str(png)])
    assert rc == 0
    text = capsys.readouterr().out
    assert "2 primitives" in text and "noncontact" in text
    seq = PrimitiveSequence.load(out)
    assert seq.source == str(log_path) and json.loads(model.read_text())["schema"] == "pbd.em-segmenter/1"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 20_000
    rc = main(
        [
            "evaluate-segmentation",
            str(out),
            str(log_path),
            "--merge",
            "clockwise,counterclockwise=rotation",
            "--ignore",
            "approach",
            "--ignore",
            "release",
            "--json",
        ]
    )
    assert rc == 0
    res = json.loads(capsys.readouterr().out)
    assert res["accuracy"] >= 0.97 and res["mapping"] == {"0": "noncontact", "1": "rotation"}
    # refuses to overwrite, --model applies the saved model, --k auto prints the scores
    assert main(["segment", str(log_path), "-o", str(out)]) == 2
    assert "exists" in capsys.readouterr().err
    assert main(["segment", str(log_path), "--model", str(model), "-o", str(out), "--force"]) == 0
    capsys.readouterr()
    assert main(["segment", str(log_path), "--k", "auto", "-o", str(tmp_path / "a.json")]) == 0
    assert "K selection" in capsys.readouterr().out
    assert main(["segment", str(log_path), "--method", "tactile", "-o", str(tmp_path / "t.json")]) == 2
    assert "--model" in capsys.readouterr().err


def _one_error_line(capsys, argv: list[str]) -> str:
    """Run the CLI, expect exit status 2 and one `pbd: error:` line (no traceback); return it."""
    rc = main([str(a) for a in argv])
    err = capsys.readouterr().err
    assert rc == 2 and "Traceback" not in err, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("pbd: error: "), err
    return lines[0]


def test_user_errors_name_the_file_and_never_trace_back(screw_log, tmp_path, capsys) -> None:
    """QA regressions: binary model files, bad --plot suffix, colliding outputs, 1-frame logs, k > frames."""
    log_path = tmp_path / "screw.h5"
    save(screw_log, log_path)
    png = tmp_path / "img.png"
    png.write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(range(256)))
    out = tmp_path / "p.json"
    # a PNG / an HDF5 log given as --model: ModelFormatError, not UnicodeDecodeError
    for bad in (png, log_path):
        with pytest.raises(ModelFormatError, match="not a JSON text file"):
            load_model(bad)
        with pytest.raises(ModelFormatError, match="not a JSON text file"):
            EMSegmenter.load(bad)
        with pytest.raises(ModelFormatError, match="not a JSON text file"):
            TactilePrimitiveClassifier.load(bad)
    line = _one_error_line(capsys, ["segment", log_path, "--model", png, "-o", out])
    assert "img.png" in line and "pbd.em-segmenter/1" in line
    # --plot with a suffix matplotlib cannot write: refused before any work, nothing written
    line = _one_error_line(capsys, ["segment", log_path, "-o", out, "--plot", tmp_path / "seg.json"])
    assert "seg.json" in line and ".png" in line
    assert not out.exists()
    # -o and --save-model on the same file
    line = _one_error_line(capsys, ["segment", log_path, "-o", out, "--save-model", tmp_path / "." / "p.json"])
    assert "are the same file" in line
    assert not out.exists()
    # k larger than the number of frames: names the log and the largest valid k
    line = _one_error_line(capsys, ["segment", log_path, "-o", out, "--k", "100000"])
    assert f"{log_path}:" in line and f"{screw_log.n_frames} frames cannot be split into 100000" in line
    # a one-frame log: a SegmentationError naming the log, not "rate ... nan"
    from dataclasses import replace

    one = replace(screw_log, time=screw_log.time[:1], readings=screw_log.readings[:1], labels=screw_log.labels[:1])
    one.meta = {**screw_log.meta, "rate": None}
    with pytest.raises(SegmentationError, match=r"one\.h5: the log has 1 frame\(s\); .* at least 2 frames"):
        segment(one, source="one.h5")
    # not a model at all
    with pytest.raises(SegmentationError, match="got dict"):
        segment(screw_log, model={"schema": "pbd.em-segmenter/1"})


def test_segment_cli_says_when_fewer_primitives_than_k_occur(tmp_path, capsys) -> None:
    """K=2 on a log without any contact: one primitive occurs, and the CLI says so."""
    from pbd.logs import DemoLog
    from pbd.sensing import matsuo_prism

    t = np.arange(40) / 33.0
    log = DemoLog(time=t, readings=np.zeros((40, 60)), layout=matsuo_prism(), meta={"rate": 33.0})
    p = tmp_path / "rest.h5"
    save(log, p)
    assert main(["segment", str(p), "--k", "2", "-o", str(tmp_path / "r.json")]) == 0
    text = capsys.readouterr().out
    assert "-> 1 primitives" in text and "--k 2 asked, but only 1 primitive(s) occur" in text


def test_evaluate_segmentation_refuses_typos_and_the_wrong_log(screw_log, tmp_path, capsys) -> None:
    log_path = tmp_path / "screw.h5"
    save(screw_log, log_path)
    out = tmp_path / "p.json"
    assert main(["segment", str(log_path), "-o", str(out)]) == 0
    capsys.readouterr()
    # a label that the log does not have (typo) in --merge or --ignore
    line = _one_error_line(capsys, ["evaluate-segmentation", out, log_path, "--merge", "clokwise,counterclockwise=r"])
    assert "'clokwise'" in line and "counterclockwise" in line and "noncontact" in line
    line = _one_error_line(capsys, ["evaluate-segmentation", out, log_path, "--ignore", "aproach"])
    assert "'aproach'" in line
    # --ignore may name a --merge group
    args = ["evaluate-segmentation", out, log_path, "--merge", "clockwise,counterclockwise=rot", "--ignore", "rot"]
    assert main([str(a) for a in args]) == 0
    capsys.readouterr()
    # a negative / nan tolerance
    for tol in ("-1", "nan"):
        line = _one_error_line(capsys, ["evaluate-segmentation", out, log_path, "--tolerance", tol])
        assert "tolerance" in line
    # the sequence of another log (different time span)
    other = TASKS["screw"](seed=3, duration_scale=0.8)
    other_path = tmp_path / "other.h5"
    save(other, other_path)
    line = _one_error_line(capsys, ["evaluate-segmentation", out, other_path])
    assert "covers" in line and str(log_path) in line
    # a binary file as primitives.json
    line = _one_error_line(capsys, ["evaluate-segmentation", log_path, log_path])
    assert "pbd.primitives/1" in line


def test_absurdly_large_readings_are_refused_with_frame_and_sensor() -> None:
    """QA regression: readings of 1e308 N (a layout without saturation) overflowed the CFI moments and
    ended in a NaN-in-JSON traceback (raw) or an unexplained "feature 0 is nan" (cfi)."""
    from pbd.logs import DemoLog
    from pbd.sensing import matsuo_prism

    R = np.zeros((30, 60))
    R[10:20, 3] = 5.0
    R[12, 7] = 1e308
    lay = matsuo_prism()
    lay = type(lay).from_dict({**lay.to_dict(), "saturation": None})
    log = DemoLog(time=np.arange(30) / 33.0, readings=R, layout=lay, meta={"rate": 33.0})
    expected = r"big\.h5: frame 12, sensor 'f0p7': reading 1e\+308 N is too large"
    for method in ("cfi", "raw"):
        with pytest.raises(SegmentationError, match=expected):
            segment(log, method=method, source="big.h5")


def test_plot_title_without_task_names_the_recording(screw_log) -> None:
    """QA regression: an imported CSV has meta task None and the figure was titled "None — ..."."""
    from dataclasses import replace

    from pbd.segmentation.plot import plot_segmentation

    log = replace(screw_log, meta={**screw_log.meta, "task": None, "source": "/data/subject07.csv"})
    seq, _ = segment(log, k=2)
    fig = plot_segmentation(seq, log)
    title = fig._suptitle.get_text()
    assert title.startswith("subject07.csv — ") and "None" not in title
    import matplotlib.pyplot as plt

    plt.close(fig)


def test_noncontact_threshold_option_for_pads_with_offsets(screw_log, tmp_path, capsys) -> None:
    """QA finding: pads with small offsets (0.5 N on every pad, ||W_f||_F ≈ 3.9 N at rest) made the
    noncontact primitive 'contact' (the robot would grasp while the human lets go); the CLI had no way
    to raise the threshold. `--noncontact-threshold` does it."""
    from dataclasses import replace

    offset = replace(screw_log, readings=screw_log.readings + 0.5)
    p = tmp_path / "offset.h5"
    save(offset, p)
    out = tmp_path / "p.json"
    assert main(["segment", str(p), "--k", "2", "-o", str(out)]) == 0
    assert [q.kind for q in PrimitiveSequence.load(out).primitives] == ["contact", "contact"]
    assert main(["segment", str(p), "--k", "2", "-o", str(out), "--force", "--noncontact-threshold", "6"]) == 0
    assert [q.kind for q in PrimitiveSequence.load(out).primitives] == ["noncontact", "contact"]
    capsys.readouterr()
    line = _one_error_line(capsys, ["segment", p, "-o", out, "--force", "--noncontact-threshold", "0"])
    assert "--noncontact-threshold: expected a finite number > 0" in line


def test_seed_out_of_range_is_a_segmentation_error(screw_log, tmp_path, capsys) -> None:
    """QA regression: `pbd segment --seed -1` ended in sklearn's InvalidParameterError traceback."""
    for seed in (-1, 2**32, 1.5):
        with pytest.raises(
            SegmentationError, match=r"random_state \(--seed\) must be an integer in \[0, 2\*\*32 - 1\]"
        ):
            segment(screw_log, random_state=seed)
    segment(screw_log, random_state=np.int64(3))  # numpy integers are fine
    p = tmp_path / "s.h5"
    save(screw_log, p)
    assert "--seed" in _one_error_line(capsys, ["segment", p, "-o", tmp_path / "p.json", "--seed", "-1"])
