"""K = "auto" by change points and segment kinds (pbd.segmentation.changepoints)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pbd.logs import import_tekscan
from pbd.segmentation import EMSegmenter
from pbd.segmentation.changepoints import MAX_BLOCKS, changepoint_k, held_segments
from pbd.synth import TASKS

FSCAN = Path(__file__).parent / "data" / "tekscan" / "fscan_insole_60x21.asf"


def _piecewise(levels: list[np.ndarray], seconds: float, rate: float, noise: float, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    n = round(seconds * rate)
    Z = np.concatenate([np.tile(lv, (n, 1)) for lv in levels])
    return Z + rng.normal(0.0, noise, Z.shape)


@pytest.mark.parametrize("rate", [20.0, 33.0, 120.0, 500.0])
def test_kinds_of_a_piecewise_constant_signal_at_any_rate(rate: float) -> None:
    a, b, c = np.array([0.0, 0.0]), np.array([3.0, 0.0]), np.array([0.0, 3.0])
    Z = _piecewise([a, b, a, c, b, a, c], 2.0, rate, 0.3)
    k, info = changepoint_k(Z, rate)
    assert k == 3
    assert info["n_segments"] == 7
    np.testing.assert_allclose(info["breaks_s"], [2.0, 4.0, 6.0, 8.0, 10.0, 12.0], atol=0.21)
    # the largest separations are the three kinds' distances (10 sd), then noise-level merges
    seps = info["merge_separations"]
    assert seps[1] > 5.0 and (len(seps) < 3 or seps[2] < 1.0)


def test_close_levels_are_one_kind_far_levels_two() -> None:
    rate = 50.0
    near = _piecewise([np.array([0.0]), np.array([0.5]), np.array([0.0]), np.array([0.5])], 3.0, rate, 1.0, seed=1)
    far = _piecewise([np.array([0.0]), np.array([8.0]), np.array([0.0]), np.array([8.0])], 3.0, rate, 1.0, seed=1)
    assert changepoint_k(near, rate)[0] == 1
    assert changepoint_k(far, rate)[0] == 2
    assert changepoint_k(far, rate, k_max=1)[0] == 1


def test_long_logs_are_searched_in_at_most_max_blocks() -> None:
    rate = 100.0
    Z = _piecewise([np.array([0.0]), np.array([5.0])] * 20, 30.0, rate, 0.5)  # 20 min
    seg = held_segments(Z, rate)
    assert Z.shape[0] // seg.block_frames <= MAX_BLOCKS
    assert seg.bounds[0] == 0 and seg.bounds[-1] == Z.shape[0] and seg.means.shape[0] == 40


def test_auto_on_the_real_insole_walk_separates_stance_and_swing() -> None:
    log = import_tekscan(FSCAN)
    m = EMSegmenter("auto").fit_log(log)
    assert m.n_primitives_ >= 2
    s = m.scores_[0]
    assert s["k_selection"] == "changepoint" and s["n_segments"] >= 11
    # stance/swing alternate: the decoded path switches at least 10 times in 6.5 s
    assert np.count_nonzero(np.diff(m.labels_)) >= 10
    # the path criterion is still available
    c = EMSegmenter("auto", k_selection="criterion").fit_log(log)
    assert [d["k"] for d in c.scores_] == list(range(1, 9))


@pytest.mark.parametrize(("task", "seed", "lo", "hi"), [("writing", 110, 7, 9), ("screw", 110, 2, 3)])
def test_auto_finds_the_task_groups_on_a_tune_family_log(task: str, seed: int, lo: int, hi: int) -> None:
    log = TASKS[task](seed=seed, family="tune")
    assert lo <= EMSegmenter("auto").fit_log(log).n_primitives_ <= hi


@pytest.mark.slow
def test_reduced_heldout_reproduction() -> None:
    """Two subjects of the held-out settings family (docs/segmentation.md, validation protocol)."""
    from pbd.segmentation import evaluate_labels

    rot = {"clockwise": "rotation", "counterclockwise": "rotation"}
    k3 = {**rot, "approach": "approach/release", "release": "approach/release"}
    for seed in (400, 401):
        log = TASKS["screw"](seed=seed, family="heldout")
        m2 = EMSegmenter(2).fit_log(log)
        r2 = evaluate_labels(m2.labels_, log.labels, log.time, label_map=rot, ignore=("approach", "release"))
        assert r2["accuracy"] >= 0.97
        m3 = EMSegmenter(3, temporal="rate").fit_log(log)
        assert evaluate_labels(m3.labels_, log.labels, log.time, label_map=k3)["accuracy"] >= 0.85
        assert 2 <= EMSegmenter("auto").fit_log(log).n_primitives_ <= 3
        raw = EMSegmenter(2, features="raw", scaling="none", smoothing="none", covariance_type="full").fit_log(log)
        r_raw = evaluate_labels(raw.labels_, log.labels, log.time, label_map=rot, ignore=("approach", "release"))
        assert r_raw["accuracy"] < r2["accuracy"] - 0.05
