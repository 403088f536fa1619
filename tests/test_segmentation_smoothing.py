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


@pytest.mark.parametrize("rate", [50.0, 120.0])
def test_default_decoding_at_other_glove_rates(glove, rate: float) -> None:
    clf, _ = glove  # trained at 500 Hz
    want = ["P7"] + ["P1", "P5", "P7"] * 3
    log = TASKS["mug-reorientation"](seed=3, rate=rate)
    assert log.rate == rate
    decoded = clf.classes_[clf.predict_log(log)]
    assert np.mean(decoded == log.labels) >= 0.95  # measured 0.977 (50 Hz), 0.974 (100 Hz)
    assert [str(clf.classes_[s.primitive]) for s in clf.sequence(log).segments] == want


def test_another_glove_at_100_hz_through_csv(tmp_path) -> None:
    """A glove make with its own 15-region layout (other element counts, order and names), recorded
    at 100 Hz, brought in as an independent user would: CSV + layout JSON, then pbd import csv."""
    from pbd.logs.csv_import import import_csv
    from pbd.synth.settings import DemoSettings

    glove2 = DemoSettings(rate=100.0, glove_layout="other1")

    def via_csv(log, name: str):
        lay = tmp_path / f"{name}.json"
        log.layout.save_json(lay)
        rows = ["time," + ",".join(log.layout.names) + ",label"]
        for t, r, lab in zip(log.time, log.readings.astype(int), log.labels, strict=True):
            rows.append(f"{t:.4f}," + ",".join(map(str, r.tolist())) + f",{lab}")
        (tmp_path / f"{name}.csv").write_text("\n".join(rows) + "\n")
        return import_csv(tmp_path / f"{name}.csv", lay)

    train = via_csv(TASKS["glove-training"](seed=0, settings=glove2), "train")
    assert train.layout.region_names[0] == "zone00" and train.n_sensors < 360 and train.rate == pytest.approx(100.0)
    clf = TactilePrimitiveClassifier().fit(train)
    test = via_csv(TASKS["mug-displacement"](seed=2, settings=glove2), "test")
    decoded = clf.classes_[clf.predict_log(test)]
    assert np.mean(decoded == test.labels) >= 0.95
    assert [str(clf.classes_[s.primitive]) for s in clf.sequence(test).segments] == ["P7", "P3", "P5"]
