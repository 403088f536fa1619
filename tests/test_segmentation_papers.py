"""Reproduction of Matsuo et al. 2009 Sec. IV on the synthetic demonstrator, over several subjects.

Ground-truth groupings (the paper's "segmentations by human intuition"):
* K = 2 (Fig. 8): noncontact vs rotation (clockwise and counterclockwise together); the synthetic
  approach/release transitions (0.2–0.5 s, which the paper's 3-group labelling folds into its
  neighbours) are left out of the score in ``M2`` and counted as rotation in ``M2_ALL``;
* K = 3 (Fig. 9): noncontact, rotation, approach-or-release;
* writing, K = 8 (Fig. 13): the 8 groups I–VIII.
"""

from __future__ import annotations

import numpy as np
import pytest

from pbd.segmentation import EMSegmenter, evaluate_labels
from pbd.synth import TASKS

ROT = {"clockwise": "rotation", "counterclockwise": "rotation"}
TRANSITIONS = ("approach", "release")
M2_ALL = {**ROT, "approach": "rotation", "release": "rotation"}
M3 = {**ROT, "approach": "approach/release", "release": "approach/release"}
PAPER = {"scaling": "none", "smoothing": "none", "covariance_type": "full"}  # EM on the features as they are


def score(model: EMSegmenter, log, **kw) -> dict:
    return evaluate_labels(model.labels_, log.labels, log.time, **kw)


def screw_k2(seeds) -> list[tuple[float, float]]:
    out = []
    for seed in seeds:
        log = TASKS["screw"](seed=seed)
        m = EMSegmenter(n_primitives=2).fit_log(log)
        res = score(m, log, label_map=ROT, ignore=TRANSITIONS)
        assert res["mapping"] == {"0": "noncontact", "1": "rotation"}
        assert m.noncontact_id_ == 0
        out.append((res["accuracy"], score(m, log, label_map=M2_ALL)["accuracy"]))
    return out


def test_screw_k2_noncontact_vs_rotation() -> None:
    accs = screw_k2(range(5))
    assert min(a for a, _ in accs) >= 0.97
    assert min(b for _, b in accs) >= 0.93  # counting the ambiguous transition frames as rotation


def test_screw_k3_third_primitive_is_approach_release() -> None:
    """Fig. 9: with K = 3 the approach/release transitions get a primitive of their own.

    Measured over 20 other subjects (bench/segmentation.py --reproduce): the transitions always
    land mostly in the third primitive (recall >= 0.67), but for ~1/4 of the subjects that
    primitive also takes their weaker rotations (precision < 0.5); hence the loose bounds.
    """
    accs = []
    for seed in range(5):
        log = TASKS["screw"](seed=seed)
        m = EMSegmenter(n_primitives=3).fit_log(log)
        res = score(m, log, label_map=M3)
        assert sorted(res["mapping"].values()) == ["approach/release", "noncontact", "rotation"]
        third = {v: int(k) for k, v in res["mapping"].items()}["approach/release"]
        transition = np.isin(log.labels, TRANSITIONS)
        assert np.mean(m.labels_[transition] == third) >= 0.6
        assert third not in (m.noncontact_id_, int(np.bincount(m.labels_[~transition]).argmax()))
        accs.append(res["accuracy"])
    assert min(accs) >= 0.7 and np.mean(accs) >= 0.85


def test_screw_k3_temporal_rate_takes_the_transitions_where_the_cfi_alone_does_not() -> None:
    """temporal="rate" (speed of change of the grip, beyond the paper): on subjects whose third
    CFI-only primitive takes weaker rotations (measured 0.69-0.81), the ramp primitive holds the
    approach/release frames. Figures over seeds 100-119 and 40-59: docs/segmentation.md."""
    plain, temporal = [], []
    for seed in (45, 46, 48, 50, 52):
        log = TASKS["screw"](seed=seed)
        transition = np.isin(log.labels, TRANSITIONS)
        for kw, accs in (({}, plain), ({"temporal": "rate"}, temporal)):
            # full covariances, the K = 3 default before issue 14 (diagonal now: the test below)
            m = EMSegmenter(n_primitives=3, covariance_type="full", **kw).fit_log(log)
            res = score(m, log, label_map=M3)
            accs.append(res["accuracy"])
            if kw:
                third = {v: int(k) for k, v in res["mapping"].items()}["approach/release"]
                assert np.mean(m.labels_[transition] == third) >= 0.9
    assert max(plain) < 0.85
    assert min(temporal) >= 0.9 and np.mean(temporal) >= np.mean(plain) + 0.15


def test_screw_k3_diagonal_default_takes_the_transitions_where_full_covariances_do_not() -> None:
    """Issue 14: K >= 3 fits diagonal covariances by default (chosen on the ``tune`` settings family).
    On the subjects where the full-covariance third primitive takes weaker rotations it becomes the
    ramps (measured 0.94-0.95, from 0.69-0.81); subject 46 stays at 0.69 with either (docs)."""
    full, diag = [], []
    for seed in (45, 46, 48, 50, 52):
        log = TASKS["screw"](seed=seed)
        for cov, accs in (("full", full), ("auto", diag)):
            accs.append(
                score(EMSegmenter(n_primitives=3, covariance_type=cov).fit_log(log), log, label_map=M3)["accuracy"]
            )
    assert sorted(diag)[1] >= 0.93 and np.mean(diag) >= np.mean(full) + 0.12


def test_screw_raw_60dim_features_score_below_cfi() -> None:
    """Fig. 10 / eq. (9)-(11): the same EM on the raw pads splits regrasps on other faces."""
    cfi, raw = [], []
    for seed in range(5):
        log = TASKS["screw"](seed=seed)
        for feats, acc in (("cfi", cfi), ("raw", raw)):
            m = EMSegmenter(n_primitives=2, features=feats, **PAPER).fit_log(log)
            acc.append(score(m, log, label_map=ROT, ignore=TRANSITIONS)["accuracy"])
    assert min(cfi) >= 0.97
    assert np.mean(raw) <= np.mean(cfi) - 0.1
    assert all(r < c for r, c in zip(raw, cfi, strict=True))


def test_writing_k8_groups() -> None:
    accs = []
    for seed in range(2):
        log = TASKS["writing"](seed=seed)
        m = EMSegmenter(n_primitives=8).fit_log(log)
        res = score(m, log)
        accs.append(res["accuracy"])
    assert min(accs) >= 0.75


@pytest.mark.slow
def test_many_subjects_screw_and_writing() -> None:
    accs = screw_k2(range(5, 25))
    assert min(a for a, _ in accs) >= 0.97
    w = []
    for seed in range(2, 12):
        log = TASKS["writing"](seed=seed)
        w.append(score(EMSegmenter(n_primitives=8).fit_log(log), log)["accuracy"])
    assert np.mean(w) >= 0.8


@pytest.mark.slow
def test_auto_k_does_not_over_segment() -> None:
    for seed in range(4):
        log = TASKS["screw"](seed=seed)
        m = EMSegmenter(n_primitives="auto", k_selection="criterion").fit_log(log)
        bic_k = min(m.scores_, key=lambda s: s["bic"])["k"]
        assert 2 <= m.n_primitives_ <= 4
        assert m.n_primitives_ < bic_k  # plain BIC over-segments
        assert 2 <= EMSegmenter(n_primitives="auto").fit_log(log).n_primitives_ <= 3  # change points (default)


def test_other_subject_imported_from_csv_with_a_model_trained_on_another(tmp_path) -> None:
    """A recording of a new subject exported as CSV (shuffled columns, 0.01 N resolution, times in
    ms), imported with pbd.logs.csv_import, segmented by a model fitted on a different subject."""
    from pbd.logs.csv_import import import_csv

    src = TASKS["screw"](seed=31)
    rng = np.random.default_rng(0)
    cols = rng.permutation(src.n_sensors)
    lines = ["time [ms]," + ",".join(src.layout.names[j] for j in cols) + ",label"]
    for t, row, lab in zip(src.time, src.readings, src.labels, strict=True):
        lines.append(f"{t * 1e3:.1f}," + ",".join(f"{row[j]:.2f}" for j in cols) + f",{lab}")
    path = tmp_path / "subject31.csv"
    path.write_text("\n".join(lines) + "\n")
    log = import_csv(path, src.layout)
    trained = EMSegmenter(n_primitives=2).fit_log(TASKS["screw"](seed=0))
    pred = trained.predict_log(log)
    res = evaluate_labels(pred, log.labels, log.time, label_map=ROT, ignore=TRANSITIONS)
    assert res["accuracy"] >= 0.97 and res["mapping"] == {"0": "noncontact", "1": "rotation"}
    own = EMSegmenter(n_primitives=2).fit_log(log)
    assert score(own, log, label_map=ROT, ignore=TRANSITIONS)["accuracy"] >= 0.97
