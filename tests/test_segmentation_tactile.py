"""Faria's Bayesian grasp-primitive classifier (pbd.segmentation.tactile) and its CLI."""

from __future__ import annotations

import argparse
import json
from functools import cache

import numpy as np
import pytest
from sklearn.base import clone
from sklearn.exceptions import NotFittedError
from sklearn.utils.estimator_checks import parametrize_with_checks

from pbd.errors import ModelFormatError, OutputExistsError, PbdError, SegmentationError
from pbd.logs.demo_log import DemoLog
from pbd.primitives import PrimitiveSequence
from pbd.segmentation.tactile import TACTILE_SCHEMA, NotFittedClassifierError, TactilePrimitiveClassifier
from pbd.segmentation.tactile_boundaries import refine_boundaries
from pbd.sensing.glove import FARIA_REGIONS
from pbd.synth.glove_tasks import glove_training, mug_displacement, mug_reorientation


@cache
def _training(seed: int) -> DemoLog:
    return glove_training(seed=seed)


@cache
def _model(seed: int, smoothing: str = "none") -> TactilePrimitiveClassifier:
    return TactilePrimitiveClassifier(smoothing=smoothing).fit(_training(seed))


def _window_truth(clf: TactilePrimitiveClassifier, log: DemoLog) -> tuple[np.ndarray, np.ndarray]:
    """(predicted, majority ground-truth) label of every 500 ms window."""
    lv, starts, fw, _ = clf.window_levels(log.readings, log.time, log.layout)
    truth = []
    for w in range(starts.size):
        vals, counts = np.unique(log.labels[fw == w], return_counts=True)
        truth.append(vals[np.argmax(counts)])
    return clf.predict(lv), np.array(truth)


def _order(clf: TactilePrimitiveClassifier, seq: PrimitiveSequence) -> list[str]:
    """Labels of the segments in order."""
    return [str(clf.classes_[s.primitive]) for s in seq.segments]


def _order_without_blips(
    clf: TactilePrimitiveClassifier, seq: PrimitiveSequence, log: DemoLog
) -> tuple[list[str], int]:
    """Segment labels after dropping single-window segments that disagree with the ground truth of
    their frames (repeats merged), and how many were dropped."""
    out: list[str] = []
    dropped = 0
    for s in seq.segments:
        lab = str(clf.classes_[s.primitive])
        frames = log.labels[(log.time >= s.start) & (log.time <= s.end)]
        vals, counts = np.unique(frames, return_counts=True)
        if vals[np.argmax(counts)] != lab and s.duration < clf.window:
            dropped += 1
            continue
        if not out or out[-1] != lab:
            out.append(lab)
    return out, dropped


# --------------------------------------------------------------------------- the model on level arrays
def test_histograms_closed_form() -> None:
    X = np.array([[0, 2], [0, 2], [1, 2], [0, 0], [0, 0], [0, 1]])
    y = np.array(["B", "B", "B", "A", "A", "A"])
    clf = TactilePrimitiveClassifier(alpha=1.0).fit(X, y, regions=["r0", "r1"])
    assert clf.classes_.tolist() == ["A", "B"]
    # P(S^i = s | G) = (n + alpha) / (n_k + 3 alpha)
    p = np.exp(clf.feature_log_prob_)
    assert np.allclose(p[1, 0], np.array([2 + 1, 1 + 1, 0 + 1]) / 6)
    assert np.allclose(p[1, 1], np.array([1, 1, 4]) / 6)
    assert np.allclose(p[0, 1], np.array([3, 2, 1]) / 6)
    assert np.allclose(p.sum(axis=2), 1.0)
    # an unseen level keeps its class alive: B never had region 1 NotActive, yet P(B | s) > 0
    post = clf.predict_proba([[1, 0]])[0]
    # independent Bayes with a uniform prior: P(B|s) ∝ P(r0=1|B) P(r1=0|B)
    lb, la = (2 / 6) * (1 / 6), (1 / 6) * (3 / 6)
    assert np.allclose(post, [la / (la + lb), lb / (la + lb)])
    assert clf.predict([[1, 0], [0, 2]]).tolist() == ["A", "B"]
    assert np.allclose(clf.predict_proba(X).sum(axis=1), 1.0)
    assert clf.score(X, y) == pytest.approx(1.0)
    # alpha: the larger it is, the flatter the histograms
    flat = TactilePrimitiveClassifier(alpha=100.0).fit(X, y)
    assert np.ptp(np.exp(flat.feature_log_prob_)) < 0.02
    assert flat.regions_ == ("region0", "region1")


def test_natural_class_order_and_noncontact() -> None:
    X = np.array([[0, 0], [2, 1], [1, 2], [2, 2]])
    y = ["P10", "P2", "P1", "P2"]
    clf = TactilePrimitiveClassifier().fit(X, y)
    assert clf.classes_.tolist() == ["P1", "P2", "P10"]
    assert clf.noncontact_.tolist() == [False, False, True]


def test_sklearn_conventions() -> None:
    clf = TactilePrimitiveClassifier(window=0.25, thresholds=(5, 100), alpha=0.5, smoothing="hmm", dwell=2.0)
    assert clf.get_params() == {"window": 0.25, "thresholds": (5, 100), "alpha": 0.5, "smoothing": "hmm", "dwell": 2.0}
    c = clone(clf)
    assert c.get_params() == clf.get_params() and not hasattr(c, "classes_")
    X, y = np.array([[0], [2]]), ["a", "b"]
    assert clf.fit(X, y) is clf
    with pytest.raises(SegmentationError, match="not fitted"):
        TactilePrimitiveClassifier().predict(X)
    for bad, match in (
        ({"alpha": 0.0}, "alpha"),
        ({"window": -1.0}, "window"),
        ({"smoothing": "viterbi"}, "smoothing"),
        ({"thresholds": (190, 10)}, "thresholds"),
        ({"dwell": 0}, "dwell"),
    ):
        with pytest.raises(SegmentationError, match=match):
            TactilePrimitiveClassifier(**bad).fit(X, y)
    with pytest.raises(SegmentationError, match="levels must be integers"):
        TactilePrimitiveClassifier().fit(np.array([[0], [3]]), y)
    with pytest.raises(SegmentationError, match="at least two"):
        TactilePrimitiveClassifier().fit(X, ["a", "a"])
    with pytest.raises(SegmentationError, match="labels y are required"):
        TactilePrimitiveClassifier().fit(X)


_LEVELS_NOT_FEATURES = (
    "X is activation levels in {0, 1, 2} (Faria eq. 5.6), refused otherwise; the check fits continuous features"
)
_EXPECTED_FAILED_CHECKS = {
    name: _LEVELS_NOT_FEATURES
    for name in (
        "check_classifier_data_not_an_array",
        "check_classifiers_classes",
        "check_classifiers_one_label",
        "check_classifiers_train",
        "check_dict_unchanged",
        "check_dont_overwrite_parameters",
        "check_dtype_object",
        "check_estimators_dtypes",
        "check_estimators_fit_returns_self",
        "check_estimators_nan_inf",
        "check_estimators_overwrite_params",
        "check_estimators_pickle",
        "check_f_contiguous_array_estimator",
        "check_fit2d_1feature",
        "check_fit2d_1sample",
        "check_fit2d_predict1d",
        "check_fit_check_is_fitted",
        "check_fit_idempotent",
        "check_fit_score_takes_y",
        "check_methods_sample_order_invariance",
        "check_methods_subset_invariance",
        "check_n_features_in",
        "check_n_features_in_after_fitting",
        "check_pipeline_consistency",
        "check_positive_only_tag_during_fit",
        "check_readonly_memmap_input",
        "check_supervised_y_2d",
    )
}


@parametrize_with_checks([TactilePrimitiveClassifier()], expected_failed_checks=lambda _: _EXPECTED_FAILED_CHECKS)
def test_sklearn_estimator_checks(estimator, check) -> None:
    check(estimator)


def test_unfitted_is_sklearn_not_fitted_error() -> None:
    with pytest.raises(NotFittedClassifierError, match="not fitted") as info:
        TactilePrimitiveClassifier().predict_proba(np.array([[0, 1]]))
    assert isinstance(info.value, NotFittedError) and isinstance(info.value, SegmentationError)
    with pytest.raises(SegmentationError, match="Unknown label type"):
        TactilePrimitiveClassifier().fit(np.array([[0], [2], [1]]), [0.1, 0.7, 0.35])


# --------------------------------------------------------------------------- Faria's reproduction
def test_training_on_glove_training() -> None:
    clf = _model(0)
    assert clf.classes_.tolist() == ["P1", "P2", "P3", "P4", "P5", "P6", "P7"]
    assert clf.regions_ == FARIA_REGIONS
    assert clf.noncontact_.tolist() == [False] * 6 + [True]
    # the 5 runs of a primitive are one block of equal labels, cut into 250-frame windows; a last
    # partial window counts if it has at least 125 frames
    n = np.array([np.sum(_training(0).labels == c) for c in clf.classes_])
    assert clf.class_count_.tolist() == (n // 250 + (n % 250 >= 125)).tolist()
    lv, lab = clf.training_windows(_training(0))
    assert np.mean(clf.predict(lv) == lab) == 1.0


@pytest.mark.parametrize("train_seed,test_seed", [(0, 1), (3, 0), (7, 8)])
def test_mug_tasks_decode_to_the_papers_sequences(train_seed: int, test_seed: int) -> None:
    """Trained on one subject's training runs, another subject's mug tasks decode (Faria Fig. 5.9-5.10)."""
    clf = _model(train_seed)
    hmm = _model(train_seed, "hmm")
    reo = mug_reorientation(seed=test_seed)
    dis = mug_displacement(seed=test_seed)
    for log, want, min_acc in (
        (reo, ["P7"] + ["P1", "P5", "P7"] * 3, 0.75),
        (dis, ["P7", "P3", "P5"], 0.9),
    ):
        assert [p["label"] for p in log.meta["phases"]] == want
        pred, truth = _window_truth(clf, log)
        assert np.mean(pred == truth) >= min_acc
        # window MAP: the paper's sequence, apart from isolated single windows (e.g. a release tail)
        order, blips = _order_without_blips(clf, clf.sequence(log), log)
        assert order == want and blips <= 1
        # frame-rate HMM: exactly the paper's sequence, frames mostly right
        seq_h = hmm.sequence(log)
        assert _order(hmm, seq_h) == want
        assert np.mean(hmm.classes_[hmm.predict_log(log)] == log.labels) >= 0.95


def test_sequence_content() -> None:
    clf = _model(0)
    log = mug_displacement(seed=1)
    seq = clf.sequence(log)
    assert seq.method == "tactile"
    assert seq.params["classes"] == [f"P{k}" for k in range(1, 8)] and seq.params["window"] == 0.5
    ids = clf.predict_log(log)
    assert ids.shape == (log.n_frames,)
    assert np.array_equal(seq.frame_labels(log.time), ids)  # same ids as the sequence
    assert seq.segments[0].start == log.time[0] and seq.segments[-1].end == log.time[-1]
    prims = {p.label: p for p in seq.primitives}
    assert set(prims) == {"P7", "P3", "P5"}
    # ids are the class index: P<k> is id k-1, whatever the log
    assert {p.label: p.id for p in seq.primitives} == {"P3": 2, "P5": 4, "P7": 6}
    assert prims["P7"].kind == "noncontact" and prims["P3"].kind == "tactile"
    assert prims["P3"].region_levels["palm"] == "HighActive"
    assert prims["P5"].region_levels["thumb_distal"] == "HighActive"
    assert prims["P7"].region_levels == dict.fromkeys(FARIA_REGIONS, "NotActive")
    assert prims["P3"].region_means["palm"] > 190
    assert sum(p.n_frames for p in seq.primitives) == log.n_frames
    assert prims["P3"].extra["ground_truth_label"] == "P3"
    assert np.allclose(np.sum(prims["P3"].extra["level_probabilities"]["palm"]), 1.0)
    back = PrimitiveSequence.from_dict(json.loads(json.dumps(seq.to_dict())))
    assert back.order == seq.order


def test_log_without_a_region_is_refused() -> None:
    clf = _model(0)
    log = mug_displacement(seed=0)
    d = log.layout.to_dict()
    d["sensors"] = [dict(s, region="wrist" if s["region"] == "palm" else s["region"]) for s in d["sensors"]]
    from pbd.sensing.layout import SensorLayout

    other = DemoLog(time=log.time, readings=log.readings, layout=SensorLayout.from_dict(d), meta=log.meta)
    with pytest.raises(SegmentationError, match=r"region\(s\) \['palm'\]"):
        clf.predict_log(other)
    unlabelled = DemoLog(time=log.time, readings=log.readings, layout=log.layout, meta=log.meta)
    with pytest.raises(SegmentationError, match="no per-frame labels"):
        TactilePrimitiveClassifier().fit(unlabelled)


def test_prism_log_with_a_glove_model_gets_a_short_clear_error() -> None:
    """QA regression: a glove model on a prism log listed all 15 regions twice; now one short hint."""
    from pbd.sensing import matsuo_prism

    clf = _model(0)
    prism = DemoLog(time=np.arange(40) / 33.0, readings=np.zeros((40, 60)), layout=matsuo_prism(), meta={})
    with pytest.raises(
        SegmentationError, match=r"has none of the 15 regions of the tactile model .*--method cfi"
    ) as info:
        clf.predict_log(prism)
    assert "'face0'" in str(info.value) and len(str(info.value)) < 400
    # a prism log among glove training logs: the error names that log
    prism.labels = np.array(["P1"] * 40)
    with pytest.raises(SegmentationError, match=r"^prism\.h5: layout 'matsuo-prism'"):
        TactilePrimitiveClassifier().fit([_training(0), prism], sources=["glove.h5", "prism.h5"])


# --------------------------------------------------------------------------- JSON
def test_json_round_trip(tmp_path) -> None:
    clf = _model(0)
    path = clf.save(tmp_path / "model.json")
    d = json.loads(path.read_text())
    assert d["schema"] == TACTILE_SCHEMA and d["classes"][0] == "P1" and len(d["regions"]) == 15
    back = TactilePrimitiveClassifier.load(path)
    assert back.get_params() == TactilePrimitiveClassifier(thresholds=[10.0, 190.0], smoothing="none").get_params()
    assert np.allclose(back.feature_log_prob_, clf.feature_log_prob_)
    log = mug_reorientation(seed=2)
    assert np.array_equal(back.predict_log(log), clf.predict_log(log))
    with pytest.raises(OutputExistsError):
        clf.save(path)
    clf.save(path, overwrite=True)


@pytest.mark.parametrize(
    "edit,match",
    [
        (lambda d: d.update(schema="pbd.tactile-classifier/0"), "schema"),
        (lambda d: d.pop("level_counts"), "level_counts"),
        (lambda d: d.update(level_counts=[[[1, 2, 3]]]), "shape"),
        (lambda d: d["params"].update(alpha=-1), "alpha"),
        (lambda d: d["params"].update(gamma=1), "unknown params"),
        (lambda d: d.update(classes=["P1"]), "at least two"),
    ],
)
def test_bad_model_files(tmp_path, edit, match) -> None:
    d = _model(0).to_dict()
    edit(d)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(d))
    with pytest.raises(ModelFormatError, match=match):
        TactilePrimitiveClassifier.load(path)
    path.write_text("{not json")
    with pytest.raises(ModelFormatError, match=r"bad.json:1: not valid JSON"):
        TactilePrimitiveClassifier.load(path)


# --------------------------------------------------------------------------- CLI
def _cli(argv: list[str]) -> int:
    from pbd.segmentation import tactile_commands

    parser = argparse.ArgumentParser(prog="pbd")
    tactile_commands.register(parser.add_subparsers())
    args = parser.parse_args(argv)
    return args.func(args)


def test_train_tactile_cli(tmp_path, capsys) -> None:
    logs = pytest.importorskip("pbd.logs")
    if not hasattr(logs, "save"):
        pytest.skip("pbd.logs.save not available")
    train = tmp_path / "train.h5"
    logs.save(_training(0), train)
    out = tmp_path / "model.json"
    assert _cli(["train-tactile", str(train), "-o", str(out), "--alpha", "2", "--thresholds", "12", "180"]) == 0
    text = capsys.readouterr().out
    assert "id 6  P7     noncontact" in text and "training window accuracy 1.000" in text
    model = TactilePrimitiveClassifier.load(out)
    assert model.alpha == 2.0 and tuple(model.thresholds) == (12.0, 180.0)
    assert model.training_["sources"] == [str(train)]
    with pytest.raises(OutputExistsError, match="--force"):
        _cli(["train-tactile", str(train), "-o", str(out)])
    assert _cli(["train-tactile", str(train), "-o", str(out), "--force"]) == 0
    with pytest.raises(OutputExistsError, match="input"):
        _cli(["train-tactile", str(train), "-o", str(train), "--force"])
    unlabelled = tmp_path / "unlabelled.h5"
    log = mug_displacement(seed=0)
    logs.save(DemoLog(time=log.time, readings=log.readings, layout=log.layout, meta=log.meta), unlabelled)
    with pytest.raises(PbdError, match=r"unlabelled.h5.*no per-frame labels"):
        _cli(["train-tactile", str(unlabelled), "-o", str(tmp_path / "m2.json")])


# --------------------------------------------------------------------------- HMM decoding
def _viterbi_reference(ll: np.ndarray, log_a: np.ndarray, log_pi: np.ndarray) -> np.ndarray:
    """Textbook max-product recursion with back-pointers (independent of hmmlearn)."""
    t, k = ll.shape
    delta = log_pi + ll[0]
    back = np.zeros((t, k), dtype=int)
    for i in range(1, t):
        scores = delta[:, None] + log_a
        back[i] = np.argmax(scores, axis=0)
        delta = scores[back[i], np.arange(k)] + ll[i]
    path = [int(np.argmax(delta))]
    for i in range(t - 1, 0, -1):
        path.append(int(back[i, path[-1]]))
    return np.array(path[::-1])


def test_viterbi_matches_reference_and_switch_cost() -> None:
    clf = TactilePrimitiveClassifier(smoothing="hmm", dwell=0.1).fit(np.array([[0], [1], [2]]), ["a", "b", "c"])
    rate = 100.0
    t = np.arange(60) / rate
    stay = 1 - 1 / (0.1 * rate)
    log_a = np.log(np.where(np.eye(3, dtype=bool), stay, (1 - stay) / 2))
    rng = np.random.default_rng(3)
    for _ in range(5):
        ll = rng.normal(0.0, 1.5, (60, 3))
        assert np.array_equal(clf._viterbi(ll, t, rate), _viterbi_reference(ll, log_a, np.full(3, -np.log(3))))
    # a blip of L frames with evidence d per frame survives iff L d exceeds the cost of two switches
    cost = 2 * (np.log(stay) - np.log((1 - stay) / 2))
    for length, d in ((5, 0.9 * cost / 5), (5, 1.1 * cost / 5)):
        ll = np.zeros((60, 3))
        ll[:, 0] = 1.0
        ll[30 : 30 + length, 1] = 1.0 + d
        states = clf._viterbi(ll, t, rate)
        assert (states == 1).any() == (length * d > cost)


# --------------------------------------------------------------------------- boundary placement
def _generator_labels(log: DemoLog) -> np.ndarray:
    """Per-frame labels at the generator's own switches (``meta["phases"]``), without the annotator."""
    out = np.array(log.labels, dtype=object)
    for ph in log.meta["phases"]:
        out[(log.time >= ph["start"] - 1e-9) & (log.time <= ph["end"] + 1e-9)] = ph["label"]
    return out.astype(str)


def test_refine_boundaries_moves_to_contact_onset_release_and_crossfade_middle() -> None:
    t = np.arange(400) / 100.0  # 4 s at 100 Hz, 2 regions
    h = np.zeros((400, 2))
    h[100:110, 0] = np.linspace(2.0, 200.0, 10)  # contact starts at frame 100, slowly at first
    h[110:300, 0] = 200.0
    # grasp A (region 0) cross-fades into grasp B (region 1) over frames 260..300 (middle 280)
    w = np.clip((np.arange(400) - 260) / 40.0, 0.0, 1.0)
    h[:, 1] = 200.0 * w
    h[260:, 0] = 200.0 * (1.0 - w[260:])
    h[350:, 1] = 0.0  # B released at frame 350
    truth = np.r_[np.full(100, 2), np.zeros(180, int), np.ones(70, int), np.full(50, 2)]
    late = np.r_[np.full(115, 2), np.zeros(155, int), np.ones(78, int), np.full(52, 2)]  # a decoder's path
    noncontact = np.array([False, False, True])
    got = refine_boundaries(late, h, h, noncontact, search=25, floor=1.0)
    assert np.array_equal(got, truth)
    assert np.array_equal(refine_boundaries(late, h, h, noncontact, search=0, floor=1.0), late)
    assert t.size == got.size


def test_refine_boundaries_keeps_the_sequence_and_a_noise_floor() -> None:
    rng = np.random.default_rng(0)
    h = np.abs(rng.normal(0.0, 0.3, (300, 3)))  # noncontact noise well above the floor
    h[100:200] += 150.0
    ids = np.r_[np.full(110, 1), np.zeros(95, int), np.full(95, 1)]
    got = refine_boundaries(ids, h, h, np.array([False, True]), search=20, floor=0.01)
    change = np.flatnonzero(got[1:] != got[:-1]) + 1
    assert change.tolist() == [100, 200] and got[0] == 1 and got[150] == 0
    # a baseline that never falls to the floor in reach: no onset to find, the decoded boundary stays
    up = h.copy()
    up[80:100] += 50.0  # contact-like intensity through the whole search span before the decoded onset
    got = refine_boundaries(ids, up, up, np.array([False, True]), search=20, floor=0.01)
    assert (np.flatnonzero(got[1:] != got[:-1]) + 1).tolist() == [110, 200]


@pytest.mark.parametrize("rate", [50.0, 120.0, 500.0])
def test_frame_rate_decoding_at_any_rate_puts_the_switches_where_the_generator_does(rate: float) -> None:
    """Default settings, another glove make (heldout family's ``other1``), rates 50-500 Hz: the paper's
    sequences exactly and frame accuracy >= 0.98 against the generator's own switches."""
    clf = TactilePrimitiveClassifier().fit(glove_training(seed=0, family="heldout", rate=rate))
    for fn, want in (
        (mug_reorientation, ["P7"] + ["P1", "P5", "P7"] * 3),
        (mug_displacement, ["P7", "P3", "P5"]),
    ):
        log = fn(seed=11, family="heldout", rate=rate)
        seq = clf.sequence(log)
        assert [str(clf.classes_[s.primitive]) for s in seq.segments] == want
        assert np.mean(clf.classes_[clf.predict_log(log)] == _generator_labels(log)) >= 0.98
