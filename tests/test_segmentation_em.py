"""EMSegmenter on small synthetic feature arrays with known blocks."""

from __future__ import annotations

import json

import numpy as np
import pytest
from sklearn.base import clone

from pbd.errors import ModelFormatError, SegmentationError
from pbd.logs import DemoLog
from pbd.segmentation import EMSegmenter, load_model
from pbd.sensing import matsuo_prism


def blocks(
    rng: np.random.Generator, spec: list[tuple[int, list[float]]], noise: float = 0.05
) -> tuple[np.ndarray, np.ndarray]:
    """Features (T, d) made of consecutive blocks (n frames around a mean vector) and block ids."""
    X, y = [], []
    for b, (n, mean) in enumerate(spec):
        m = np.asarray(mean, dtype=float)
        X.append(m * np.exp(noise * rng.normal(size=(n, m.size))) + 0.01 * rng.random((n, m.size)))
        y.append(np.full(n, b))
    return np.concatenate(X), np.concatenate(y)


LOW, MID, HIGH = [0.3, 0.2, 0.0, 0.2, 0.1, 0.0], [4.0, 2.0, 0.0, 1.0, 0.5, 0.0], [15.0, 9.0, 0.0, 3.5, 2.0, 0.0]


def test_two_blocks_ids_by_first_appearance_and_noncontact() -> None:
    rng = np.random.default_rng(0)
    X, y = blocks(rng, [(80, HIGH), (60, LOW), (80, HIGH), (50, LOW)])
    m = EMSegmenter(n_primitives=2).fit(X, rate=33.0)
    # the first frame is a HIGH frame -> id 0; LOW -> id 1 and it is the noncontact primitive
    np.testing.assert_array_equal(m.labels_, np.where(np.isin(y, [0, 2]), 0, 1))
    assert m.noncontact_id_ == 1
    assert m.contact_magnitude_[1] < 1.0 < m.contact_magnitude_[0]
    assert m.n_primitives_ == 2 and m.scores_ == []
    np.testing.assert_array_equal(m.predict(X), m.labels_)


def test_same_input_and_seed_same_labels_and_clone() -> None:
    rng = np.random.default_rng(1)
    X, _ = blocks(rng, [(50, LOW), (70, MID), (60, HIGH), (40, MID), (50, LOW)])
    a = EMSegmenter(n_primitives=3, random_state=7).fit(X).labels_
    b = EMSegmenter(n_primitives=3, random_state=7).fit(X).labels_
    np.testing.assert_array_equal(a, b)
    est = EMSegmenter(n_primitives=3, smoothing="none", mean_dwell=0.3)
    c = clone(est)
    assert c.get_params() == est.get_params()
    assert list(dict.fromkeys(a.tolist())) == [0, 1, 2]  # first appearance order


def test_hmm_removes_flicker_of_overlapping_clusters() -> None:
    """Two primitives whose CFI clouds overlap: per-frame MAP flickers, the sticky HMM does not."""
    rng = np.random.default_rng(2)
    y = np.repeat([0, 1, 0, 1], 150)
    mean = np.where(y[:, None] == 0, 4.0, 6.0) * np.array([1.0, 0.6, 0.0, 0.3, 0.2, 0.0])
    X = mean * np.exp(0.25 * rng.normal(size=mean.shape))
    none = EMSegmenter(n_primitives=2, smoothing="none").fit(X, rate=33.0).labels_
    hmm = EMSegmenter(n_primitives=2, smoothing="hmm", mean_dwell=1.0).fit(X, rate=33.0).labels_
    switches = lambda lab: int(np.count_nonzero(lab[1:] != lab[:-1]))  # noqa: E731
    acc = lambda lab: max(np.mean(lab == y), np.mean(lab != y))  # noqa: E731
    assert switches(none) > 20
    assert switches(hmm) <= 5
    assert acc(hmm) > 0.97 and acc(hmm) > acc(none) + 0.03


def test_auto_picks_the_number_of_blocks_and_reports_scores() -> None:
    rng = np.random.default_rng(3)
    X, _ = blocks(rng, [(120, LOW), (150, MID), (150, HIGH), (120, MID), (100, LOW), (120, HIGH)])
    m = EMSegmenter(n_primitives="auto", k_max=5, k_selection="criterion").fit(X, rate=33.0)
    assert [s["k"] for s in m.scores_] == [1, 2, 3, 4, 5]
    assert m.n_primitives_ == 3
    best = min(m.scores_, key=lambda s: s["criterion"])
    assert best["k"] == 3 and best["n_switches"] == 5
    for key in ("bic", "icl", "criterion", "path_logprob"):
        assert all(np.isfinite(s[key]) for s in m.scores_)
    # the default, change points: the same three levels, six blocks
    c = EMSegmenter(n_primitives="auto", k_max=5).fit(X, rate=33.0)
    assert c.n_primitives_ == 3 and c.scores_[0]["n_segments"] == 6


def test_save_load_roundtrip_predicts_the_same(tmp_path) -> None:
    rng = np.random.default_rng(4)
    X, _ = blocks(rng, [(60, LOW), (60, MID), (60, HIGH)])
    m = EMSegmenter(n_primitives=3, covariance_type="full").fit(X)  # K >= 3 defaults to diagonal since issue 14
    path = m.save(tmp_path / "m.json")
    d = json.loads(path.read_text())
    assert d["schema"] == "pbd.em-segmenter/1"
    assert np.asarray(d["gmm"]["covariances"]).shape == (3, 6, 6)
    for loaded in (EMSegmenter.load(path), load_model(path)):
        np.testing.assert_array_equal(loaded.predict(X), m.labels_)
        np.testing.assert_allclose(loaded.predict_proba(X), m.predict_proba(X), rtol=1e-12)
    with pytest.raises(Exception, match="exists"):
        m.save(path)
    d["gmm"]["means"] = d["gmm"]["means"][:2]
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(d))
    with pytest.raises(ModelFormatError, match=r"gmm\.means"):
        EMSegmenter.load(bad)
    bad.write_text(json.dumps({"schema": "something/9"}))
    with pytest.raises(ModelFormatError, match="something/9"):
        load_model(bad)


def test_fit_log_raw_features_and_layout_check() -> None:
    lay = matsuo_prism()
    rng = np.random.default_rng(5)
    F = np.abs(0.05 * rng.normal(size=(200, 60)))
    F[60:140, [3, 4, 23, 24, 43, 44]] += 12.0
    log = DemoLog(time=np.arange(200) / 33.0, readings=F, layout=lay, meta={"rate": 33.0})
    for feats in ("cfi", "raw"):
        m = EMSegmenter(n_primitives=2, features=feats).fit_log(log)
        expected = np.zeros(200, int)
        expected[60:140] = 1
        np.testing.assert_array_equal(m.labels_, expected)
        assert m.noncontact_id_ == 0
        np.testing.assert_array_equal(m.predict_log(log), expected)
    assert m.sensor_names_ == list(lay.names)
    other = DemoLog(time=log.time, readings=F[:, :59], layout=_drop_last(lay), meta={"rate": 33.0})
    with pytest.raises(SegmentationError, match="raw-feature model"):
        m.predict_log(other)


def _drop_last(lay):
    from pbd.sensing import SensorLayout

    return SensorLayout(name="cut", names=lay.names[:-1], positions=lay.positions[:-1], normals=lay.normals[:-1])


@pytest.mark.parametrize(
    ("kw", "msg"),
    [
        ({"n_primitives": 0}, "n_primitives"),
        ({"features": "xyz"}, "features"),
        ({"smoothing": "viterbi"}, "smoothing"),
        ({"scaling": "cube"}, "scaling"),
        ({"mean_dwell": -1.0}, "mean_dwell"),
        ({"temporal": "slope"}, "temporal"),
        ({"temporal": "rate", "temporal_window": 0.0}, "temporal_window"),
    ],
)
def test_bad_hyperparameters_raise(kw, msg) -> None:
    with pytest.raises(SegmentationError, match=msg):
        EMSegmenter(**kw).fit(np.ones((10, 6)))


def test_bad_features_raise() -> None:
    with pytest.raises(SegmentationError, match="frame 3"):
        X = np.ones((10, 6))
        X[3, 2] = np.nan
        EMSegmenter().fit(X)
    with pytest.raises(SegmentationError, match="cannot be split"):
        EMSegmenter(n_primitives=5).fit(np.ones((3, 6)))
    with pytest.raises(SegmentationError, match="not fitted"):
        EMSegmenter().predict(np.ones((3, 6)))


def test_temporal_rate_column_roundtrip_and_a_log_at_another_rate(tmp_path) -> None:
    """temporal="rate" appends one column (model dimension 7 on the CFI); the JSON model applied to
    the same demonstration sampled at twice the rate gives the same primitives (window in [s])."""
    from pbd.synth import TASKS

    log = TASKS["screw"](seed=3, duration_scale=0.5)
    m = EMSegmenter(n_primitives=3, temporal="rate", covariance_type="full").fit_log(log)  # full: as measured
    d = json.loads(m.save(tmp_path / "m.json").read_text())
    assert d["params"]["temporal"] == "rate" and d["params"]["temporal_window"] == 0.2
    assert np.asarray(d["gmm"]["means"]).shape == (3, 7) and d["n_features"] == 6
    loaded = load_model(tmp_path / "m.json")
    np.testing.assert_array_equal(loaded.predict_log(log), m.labels_)
    # the ramp primitive: highest mean speed of change (last model column), not the noncontact one;
    # it takes every approach/release frame (and, in this half-length log, as many frames of the
    # grip still rising at the start of a rotation)
    ramp = int(np.argmax(m.means_[:, -1]))
    assert ramp != m.noncontact_id_
    assert np.mean(m.labels_[np.isin(log.labels, ["approach", "release"])] == ramp) >= 0.95
    # the same recording at 66 Hz (linear interpolation of the pad readings)
    t2 = np.arange(2 * log.n_frames - 1) / (2 * log.rate)
    F2 = np.stack([np.interp(t2, log.time, log.readings[:, j]) for j in range(log.n_sensors)], axis=1)
    fast = DemoLog(time=t2, readings=F2, layout=log.layout, meta={**log.meta, "rate": 2 * log.rate})
    ids = loaded.predict_log(fast)
    assert np.mean(ids[::2] == m.labels_) >= 0.97


def test_models_saved_before_the_temporal_option_load_without_it() -> None:
    rng = np.random.default_rng(6)
    X, _ = blocks(rng, [(60, LOW), (60, MID), (60, HIGH)])
    m = EMSegmenter(n_primitives=3).fit(X, rate=33.0)
    d = m.to_dict()
    for key in ("temporal", "temporal_window"):
        del d["params"][key]
    old = EMSegmenter.from_dict(d)
    assert old.temporal == "none"
    np.testing.assert_array_equal(old.predict(X), m.labels_)


def test_saved_model_with_unknown_keys_or_params_names_the_valid_ones() -> None:
    """Issue 16: "unknown X; valid: ..." built by pbd.errors.unknown_choice, prefixed by where it is."""
    rng = np.random.default_rng(5)
    X, _ = blocks(rng, [(60, LOW), (60, HIGH)])
    d = EMSegmenter(n_primitives=2).fit(X).to_dict()
    with pytest.raises(ModelFormatError, match=r"^m\.json: unknown key\(s\) 'colour'; valid: contact_magnitude, "):
        EMSegmenter.from_dict({**d, "colour": "red"}, where="m.json")
    with pytest.raises(ModelFormatError, match=r"^m\.json: unknown params 'kp_posture'; valid: covariance_type, "):
        EMSegmenter.from_dict({**d, "params": {**d["params"], "kp_posture": 1}}, where="m.json")
    assert np.array_equal(EMSegmenter.from_dict(d, where="m.json").predict(X), EMSegmenter(2).fit(X).labels_)
