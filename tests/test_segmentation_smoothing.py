"""``smoothing`` of ``segment()`` / ``pbd segment --smoothing`` is honoured for every method, also with a model."""

from __future__ import annotations

import json

import numpy as np
import pytest

from pbd.cli import main
from pbd.errors import SegmentationError
from pbd.logs import save
from pbd.segmentation import EMSegmenter, segment
from pbd.segmentation.tactile import TactilePrimitiveClassifier
from pbd.synth import TASKS


@pytest.fixture(scope="module")
def glove() -> tuple[TactilePrimitiveClassifier, object]:
    clf = TactilePrimitiveClassifier().fit(TASKS["glove-training"](seed=0))
    return clf, TASKS["mug-reorientation"](seed=1)


def test_tactile_default_is_frame_rate_decoding(glove) -> None:
    clf, log = glove
    assert clf.smoothing == "hmm"
    ids = clf.predict_log(log)
    # frame-rate decoding: switches fall inside 500 ms windows, not only on window boundaries
    switches = np.flatnonzero(ids[1:] != ids[:-1]) + 1
    on_grid = np.isclose(np.mod(log.time[switches] - log.time[0] + 1e-9, clf.window), 0.0, atol=2.5e-3)
    assert switches.size >= 9 and not np.all(on_grid)


def test_tactile_smoothing_override_matches_a_model_trained_with_it(glove) -> None:
    clf, log = glove
    seq_none, used = segment(log, method="tactile", model=clf, smoothing="none")
    ref = TactilePrimitiveClassifier(smoothing="none").fit(TASKS["glove-training"](seed=0))
    want = ref.predict_log(log)
    np.testing.assert_array_equal(seq_none.frame_labels(log.time), want)
    # window MAP: every switch is on a 500 ms window boundary
    sw = np.flatnonzero(want[1:] != want[:-1]) + 1
    assert np.allclose(np.mod(log.time[sw] - log.time[0] + 1e-9, 0.5), 0.0, atol=2.5e-3)
    assert used.smoothing == "none" and clf.smoothing == "hmm"  # the caller's model is not changed
    seq_hmm, _ = segment(log, method="tactile", model=clf, smoothing="hmm")
    assert len(seq_hmm.segments) < len(seq_none.segments) or seq_hmm.segments != seq_none.segments


def test_em_model_smoothing_override_is_per_frame_map() -> None:
    log = TASKS["screw"](seed=2, duration_scale=0.3)
    m = EMSegmenter(3).fit_log(log)
    assert m.smoothing == "hmm"
    seq, used = segment(log, model=m, smoothing="none")
    map_ids = np.argmax(used.predict_proba(used.log_features(log), rate=log.rate), axis=1)
    np.testing.assert_array_equal(seq.frame_labels(log.time), map_ids)
    assert m.smoothing == "hmm"


def test_unknown_smoothing_is_refused() -> None:
    log = TASKS["screw"](seed=2, duration_scale=0.2)
    with pytest.raises(SegmentationError, match="smoothing"):
        segment(log, smoothing="viterbi")


def test_cli_smoothing_overrides_the_stored_model(tmp_path, glove) -> None:
    clf, log = glove
    model = tmp_path / "m.json"
    clf.save(model)
    path = tmp_path / "reo.h5"
    save(log, path)
    frames = {}
    for mode in ("hmm", "none"):
        out = tmp_path / f"{mode}.json"
        args = ["segment", str(path), "--method", "tactile", "--model", str(model), "-o", str(out), "--smoothing", mode]
        assert main(args) == 0
        d = json.loads(out.read_text())
        frames[mode] = [p["n_frames"] for p in d["primitives"]]
    stored = tmp_path / "stored.json"
    assert main(["segment", str(path), "--method", "tactile", "--model", str(model), "-o", str(stored)]) == 0
    # default: the model's own decoding (hmm); --smoothing none decodes other frames
    assert [p["n_frames"] for p in json.loads(stored.read_text())["primitives"]] == frames["hmm"]
    assert frames["none"] != frames["hmm"] and sum(frames["none"]) == sum(frames["hmm"]) == log.n_frames
