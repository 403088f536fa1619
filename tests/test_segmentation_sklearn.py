"""scikit-learn's estimator checks on the EM segmenter (issue 16).

``EMSegmenter`` is a scikit-learn clusterer (``fit``, ``predict``, ``fit_predict``, ``labels_``)
whose input rows are frames *in time order*: with the default sticky-HMM decoding a frame's label
depends on its neighbours, so a check that shuffles the rows and expects the same labels per row
need not hold (on some random data it happens to). Those checks are listed below as expected
failures (not strict), with the reason; every other check of ``parametrize_with_checks`` must
pass. With ``smoothing="none"`` (the paper's per-frame
labels) no check is expected to fail; ``temporal="rate"`` features are computed over neighbouring
frames, so the subset and sample-order checks cannot hold for it either.
"""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.exceptions import NotFittedError
from sklearn.utils.estimator_checks import parametrize_with_checks

from pbd.errors import SegmentationError
from pbd.segmentation import EMSegmenter
from pbd.segmentation.validation import FeatureTypeError, NotFittedSegmenterError

TIME_ORDER = (
    "the rows are frames in time order: the sticky-HMM decoding labels a frame from its neighbours, "
    "so the labels of shuffled rows are not the shuffled labels"
)


RATE = (
    'temporal="rate" appends the speed of change of the grip, a slope over neighbouring frames: the '
    "features of a frame depend on the frames around it, so a subset or a shuffle of the rows has others"
)


def expected_failed_checks(estimator: EMSegmenter) -> dict[str, str]:
    """The checks that cannot hold for a time-series segmenter, with the reason."""
    failing: dict[str, str] = {}
    if estimator.smoothing == "hmm":
        failing["check_methods_sample_order_invariance"] = TIME_ORDER
    if estimator.temporal != "none":
        failing["check_methods_sample_order_invariance"] = RATE
        failing["check_methods_subset_invariance"] = RATE
    return failing


@parametrize_with_checks(
    [EMSegmenter(), EMSegmenter(smoothing="none"), EMSegmenter(3, temporal="rate")],
    expected_failed_checks=expected_failed_checks,
    xfail_strict=False,  # on some random data a shuffle happens not to change a label: then it passes
)
def test_sklearn_estimator_checks(estimator, check) -> None:
    check(estimator)


def test_refusals_are_pbd_errors_and_what_sklearn_expects() -> None:
    """The estimator's refusals are SegmentationErrors (one line, pbd's contract) that are also the
    exception types scikit-learn's API promises."""
    with pytest.raises(NotFittedSegmenterError, match="EMSegmenter is not fitted") as info:
        EMSegmenter().predict(np.ones((3, 6)))
    assert isinstance(info.value, NotFittedError) and isinstance(info.value, SegmentationError)
    with pytest.raises(FeatureTypeError, match="array of numbers") as bad:
        EMSegmenter().fit(np.array([[1.0, {"a": 1}]], dtype=object))
    assert isinstance(bad.value, TypeError) and isinstance(bad.value, SegmentationError)
    with pytest.raises(SegmentationError, match=r"Reshape your data"):
        EMSegmenter().fit(np.ones(5))
    m = EMSegmenter().fit(np.random.default_rng(0).uniform(size=(40, 6)))
    with pytest.raises(SegmentationError, match="X has 5 features, but EMSegmenter is expecting 6"):
        m.predict(np.ones((4, 5)))
    for method in ("smoothing", "features"):
        with pytest.raises(SegmentationError, match=rf"EMSegmenter: unknown {method} 'x'; valid: "):
            EMSegmenter(**{method: "x"}).fit(np.ones((10, 6)))
