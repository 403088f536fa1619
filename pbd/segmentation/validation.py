"""Input and state checks of the segmentation estimators, scikit-learn's way, with pbd's errors.

The estimators validate their features with scikit-learn's :func:`~sklearn.utils.check_array`
and their fitted state with :func:`~sklearn.utils.validation.check_is_fitted`, so they behave as
scikit-learn estimators do (``parametrize_with_checks`` in ``tests/test_segmentation_sklearn.py``),
and turn scikit-learn's exceptions into :class:`~pbd.errors.SegmentationError` (also a
``ValueError``) whose one-line message says where the problem is.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from sklearn.exceptions import NotFittedError
from sklearn.utils import check_array
from sklearn.utils.validation import check_is_fitted

from pbd.errors import SegmentationError

__all__ = ["FeatureTypeError", "NotFittedSegmenterError", "check_features", "check_fitted", "check_n_features"]


class FeatureTypeError(SegmentationError, TypeError):
    """Features that are not numbers (also a ``TypeError``, as scikit-learn raises for them)."""


class NotFittedSegmenterError(SegmentationError, NotFittedError):
    """A segmenter was asked to predict before it was fitted (also scikit-learn's ``NotFittedError``)."""


def check_features(X: ArrayLike, where: str = "features") -> NDArray[np.float64]:
    """Features (T, d) as a float64 array with T, d >= 1 and every value finite.

    Parameters
    ----------
    X : array-like (T, d)
        Per-frame features, frames in time order.
    where : str
        What X is, to begin the message with.

    Returns
    -------
    ndarray (T, d), float64

    Raises
    ------
    SegmentationError
        Not a non-empty 2-D numeric array (the message gives the shape or scikit-learn's reason),
        or a value is NaN or infinite (the message names the first such frame and feature).
    """
    try:
        A = check_array(X, dtype=np.float64, ensure_all_finite=False, ensure_min_samples=1, ensure_min_features=1)
    except (TypeError, ValueError) as exc:
        shape = getattr(X, "shape", None)
        got = f"got shape {shape}" if shape is not None else f"got {type(X).__name__}"
        lines = str(exc).splitlines()
        reason = (
            " ".join(ln for ln in lines[:1] + [ln for ln in lines if ln.startswith("Reshape")]) or type(exc).__name__
        )
        error = FeatureTypeError if isinstance(exc, TypeError) else SegmentationError
        raise error(f"{where} must be a non-empty (T, d) array of numbers, {got} ({reason})") from None
    bad = np.argwhere(~np.isfinite(A))
    if bad.size:
        t, j = (int(v) for v in bad[0])
        value = "NaN" if np.isnan(A[t, j]) else ("inf" if A[t, j] > 0 else "-inf")
        raise SegmentationError(f"{where}: frame {t}, feature {j} is {value}")
    return A


def check_n_features(X: NDArray[np.float64], n_features: int, name: str) -> None:
    """Refuse features whose number of columns is not the ``n_features`` the model was fitted on."""
    if X.shape[1] != n_features:
        raise SegmentationError(
            f"X has {X.shape[1]} features, but {name} is expecting {n_features} features as input "
            f"(the number of columns it was fitted on)"
        )


def check_fitted(estimator: Any, attributes: Sequence[str], hint: str) -> None:
    """Raise :class:`NotFittedSegmenterError` unless ``estimator`` has every fitted attribute.

    ``hint`` ends the message: how to fit it (e.g. ``"call fit(X) or fit_log(log) first"``).
    """
    try:
        check_is_fitted(estimator, list(attributes))
    except NotFittedError:
        raise NotFittedSegmenterError(f"{type(estimator).__name__} is not fitted; {hint}") from None
