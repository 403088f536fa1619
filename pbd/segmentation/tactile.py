"""Faria's Bayesian grasp-primitive classifier π_grasp (Ch. 5, Sec. 5.6), plus HMM smoothing.

Model (eq. 5.4-5.9): a grasp primitive G ∈ {Primitive_1..Primitive_K} and the activation levels
S = (S^1..S^R) of the R = 15 hand regions (eq. 5.6: NotActive/LowActive/HighActive of the
region means h', eq. 5.3) with ``P(G, S) = P(S | G) P(G)`` and the regions independent given G,
``P(S | G) = Π_i P(S^i | G)``. Each ``P(S^i | G)`` is a histogram over the 3 levels learned from
labelled training runs (Sec. 5.6.3) with Laplace smoothing α, so a level never seen in training
does not zero a class::

    P(S^i = s | G = k) = (n_kis + α) / (n_k + 3 α)

``P(G)`` is uniform. The decision is the MAP class (eq. 5.9), computed with log-probabilities.
Data are time-averaged in non-overlapping windows of 500 ms (Sec. 5.7.3) before discretisation;
training windows are cut within each run of equal labels (so each is pure), and windows shorter
than half the nominal length (run ends) are not used for training.

``smoothing="hmm"`` (beyond the paper) decodes at frame rate instead: each frame gets the levels
of its region means (after a centred 50 ms moving average against element noise), and a hidden
Markov model over the K primitives with sticky transitions (expected stay ``dwell`` seconds:
self-transition ``1 - 1/(dwell * rate)``, the rest spread evenly) is decoded with Viterbi
(hmmlearn). The histograms are the window histograms; successive frames are not independent
observations, so each frame's log-likelihood is divided by the number of frames in half a window
(:data:`_EVIDENCE_SPAN`): a window's worth of frames carries the evidence of two windows.
The Viterbi boundaries are then moved (at most :data:`_BOUNDARY_SEARCH`) to where the continuous
region means place them (:func:`pbd.segmentation.tactile_boundaries.refine_boundaries`: first or
last contact next to a noncontact class, midway between the hold profiles between two grasps), since
the levels see onsets late and added (removed) regions early (late). The choices were compared on
the ``tune`` family of synthetic mug tasks (``python bench/tactile.py --ablation --family tune``,
figures in docs/tactile.md, "Boundary placement"): counting a whole window's frames as one
observation lets the switch cost win over short (~1 s) P1 phases; without the boundary placement
every boundary keeps a systematic offset.

Primitive ids: class k of ``classes_`` (training labels in natural order, "P2" before "P10") has
id k, so Faria's "P1".."P7" are ids 0..6 (id = primitive number − 1) whatever the log; the label
is kept in ``Primitive.label``. A class is "noncontact" (``noncontact_``) if its most probable level
is NotActive in every region (Faria's Primitive_7).

Models are saved as JSON, schema ``pbd.tactile-classifier/1`` (no pickle).
"""

from __future__ import annotations

import os
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any, cast

import numpy as np
from hmmlearn.base import BaseHMM
from numpy.typing import ArrayLike, NDArray
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.utils import check_array
from sklearn.utils.multiclass import type_of_target

from pbd._io import atomic_write_json, read_json
from pbd.errors import LayoutError, ModelFormatError, SegmentationError, shorten, unknown_choice
from pbd.features.tactile import (
    LEVEL_NAMES,
    _check_thresholds,
    activation_levels,
    region_means,
    sliding_means,
    window_means,
)
from pbd.logs.demo_log import DemoLog
from pbd.primitives import Primitive, PrimitiveSequence, segments_from_labels
from pbd.segmentation.tactile_boundaries import refine_boundaries
from pbd.segmentation.validation import NotFittedSegmenterError, check_fitted
from pbd.sensing.layout import SensorLayout

__all__ = ["TACTILE_SCHEMA", "NotFittedClassifierError", "TactilePrimitiveClassifier"]

TACTILE_SCHEMA = "pbd.tactile-classifier/1"
_N_LEVELS = len(LEVEL_NAMES)
_SMOOTHING = ("none", "hmm")
_PARAM_NAMES = ("window", "thresholds", "alpha", "smoothing", "dwell")
_EVIDENCE_SPAN = 0.5
"""Fraction of a window whose frames count as one independent observation for smoothing="hmm"."""
_FRAME_SMOOTHING = 0.05
"""Centred moving average [s] of the region means before the frame-rate levels of smoothing="hmm"."""
_BOUNDARY_SEARCH = 0.25
"""Largest move [s] of a Viterbi boundary by :func:`refine_boundaries` (0: no refinement)."""
_CONTACT_FLOOR = 0.1
"""Smallest contact threshold on the total region intensity, as a fraction of the NotActive bound."""


NotFittedClassifierError = NotFittedSegmenterError
"""The classifier was asked to predict before it was fitted: the segmenters' error (also
scikit-learn's ``NotFittedError``), under the name this module has always exported."""


def _is_positive(value: object) -> bool:
    """True for a finite number > 0 (``bool`` excluded)."""
    return isinstance(value, int | float) and not isinstance(value, bool) and bool(np.isfinite(value)) and value > 0


def _check_duration(name: str, value: object) -> None:
    if not _is_positive(value):
        raise SegmentationError(f"{name} must be a positive duration [s], got {shorten(value)}")


def _natural_key(label: str) -> tuple[Any, ...]:
    return tuple(int(p) if p.isdigit() else p for p in re.split(r"(\d+)", label))


class _LogLikelihoodHMM(BaseHMM):
    """An hmmlearn HMM whose observations are the per-state emission log-likelihoods themselves."""

    def _compute_log_likelihood(self, X: NDArray[np.float64]) -> NDArray[np.float64]:
        return X

    def _get_n_fit_scalars_per_param(self) -> dict[str, int]:  # pragma: no cover - never fitted
        return {}


class TactilePrimitiveClassifier(ClassifierMixin, BaseEstimator):
    """Bayesian MAP classifier of grasp primitives from tactile activation levels (Faria eq. 5.8-5.9).

    Parameters
    ----------
    window : float
        Averaging window [s] (Faria: 0.5 s).
    thresholds : (float, float)
        Inclusive upper bounds of NotActive and LowActive (eq. 5.6: 10, 190 raw counts).
    alpha : float
        Laplace (additive) smoothing of the level histograms, > 0.
    smoothing : {"none", "hmm"}
        "none": Faria's window-by-window MAP; "hmm": Viterbi at frame rate with sticky transitions,
        boundaries placed on the region means.
    dwell : float
        Expected time [s] in one primitive for ``smoothing="hmm"`` (sets the self-transition).

    Attributes
    ----------
    classes_ : ndarray of str, (K,)
        Primitive labels; class k has primitive id k.
    regions_ : tuple of str, (R,)
        Region order of the features.
    level_counts_ : ndarray, (K, R, 3)
        Training windows of class k with region i at level s.
    class_count_ : ndarray, (K,)
        Training windows per class.
    feature_log_prob_ : ndarray, (K, R, 3)
        log P(S^i = s | G = k), Laplace-smoothed.
    noncontact_ : ndarray of bool, (K,)
        Classes whose most probable level is NotActive in every region.
    n_features_in_ : int
        R.
    """

    def __init__(
        self,
        window: float = 0.5,
        thresholds: tuple[float, float] = (10, 190),
        alpha: float = 1.0,
        smoothing: str = "hmm",
        dwell: float = 1.0,
    ) -> None:
        self.window = window
        self.thresholds = thresholds
        self.alpha = alpha
        self.smoothing = smoothing
        self.dwell = dwell

    # ------------------------------------------------------------------ validation
    def _check_params(self) -> None:
        _check_duration("window", self.window)
        _check_thresholds(self.thresholds)
        if not _is_positive(self.alpha):
            raise SegmentationError(
                "alpha (Laplace smoothing) must be > 0 so that unseen levels keep a probability, "
                f"got {shorten(self.alpha)}"
            )
        if not isinstance(self.smoothing, str) or self.smoothing not in _SMOOTHING:
            raise SegmentationError(unknown_choice("smoothing", self.smoothing, _SMOOTHING))
        _check_duration("dwell", self.dwell)

    def _check_fitted(self) -> None:
        check_fitted(self, ("feature_log_prob_", "classes_", "regions_"), "call fit() or load a model first")

    # ------------------------------------------------------------------ features
    def _region_means(self, readings: ArrayLike, layout: SensorLayout, regions: Sequence[str]) -> NDArray[np.float64]:
        have = set(layout.region_names)
        if not have.intersection(regions):
            raise SegmentationError(
                f"layout {layout.name!r} (regions {list(layout.region_names) or 'none'}) has none of the "
                f"{len(regions)} regions of the tactile model ({', '.join(list(regions)[:3])}, ...): the classifier "
                "is trained on and applied to logs of one device (e.g. the glove); segment this log with --method cfi"
            )
        try:
            return region_means(readings, layout, regions)
        except LayoutError as exc:
            raise SegmentationError(f"{exc}; the model needs regions {list(regions)}") from None

    def training_windows(
        self,
        logs: DemoLog | Sequence[DemoLog],
        regions: Sequence[str] | None = None,
        *,
        sources: Sequence[str] | None = None,
    ) -> tuple[NDArray[np.int8], NDArray[np.str_]]:
        """Activation levels (W, R) and labels (W,) of the pure training windows of labelled logs.

        Windows are cut within each run of equal labels; those shorter than half a window are
        dropped. ``sources`` names the logs (file paths) in error messages.
        """
        logs = [logs] if isinstance(logs, DemoLog) else list(logs)
        if not logs:
            raise SegmentationError("no training logs given")
        regions = tuple(logs[0].layout.region_names if regions is None else regions)
        levels, labels = [], []
        for n, log in enumerate(logs):
            where = sources[n] if sources is not None else f"training log {n} ({log.meta.get('task', '?')})"
            if log.labels is None:
                raise SegmentationError(
                    f"{where}: has no per-frame labels; training needs the primitive of each frame "
                    "(e.g. `pbd import csv ... --label P1`)"
                )
            try:
                h = self._region_means(log.readings, log.layout, regions)
            except SegmentationError as exc:
                raise SegmentationError(f"{where}: {exc}") from None
            lab = log.labels
            change = np.flatnonzero(lab[1:] != lab[:-1]) + 1
            starts = np.concatenate(([0], change))
            ends = np.concatenate((change, [lab.size]))
            nominal = self.window * log.rate if np.isfinite(log.rate) else 1.0
            for a, b in zip(starts, ends, strict=True):
                means, _, fw = window_means(h[a:b], log.time[a:b], self.window)
                counts = np.bincount(fw, minlength=means.shape[0])
                keep = counts >= 0.5 * nominal
                levels.append(activation_levels(means[keep], self.thresholds))
                labels.append(np.full(int(keep.sum()), lab[a]))
        return np.concatenate(levels).astype(np.int8), np.concatenate(labels).astype(str)

    # ------------------------------------------------------------------ fit
    def fit(
        self,
        X: DemoLog | Sequence[DemoLog] | ArrayLike,
        y: ArrayLike | None = None,
        *,
        regions: Sequence[str] | None = None,
        sources: Sequence[str] | None = None,
    ) -> TactilePrimitiveClassifier:
        """Learn the level histograms P(S^i | G) (Faria 5.6.3).

        Parameters
        ----------
        X : DemoLog, list of DemoLog, or array_like (n, R) of int levels in {0, 1, 2}
            Labelled training logs (windows cut per run, see :meth:`training_windows`), or
            activation levels directly.
        y : array_like of str, (n,)
            Class labels when ``X`` is an array; ignored for logs.
        regions : sequence of str, optional
            Region names (R,) for array input (default ``"region0"``.. ) or the region order to
            use for logs (default the first log's ``layout.region_names``).
        sources : sequence of str, optional
            Names (file paths) of the training logs, kept in ``training_`` and used in errors.
        """
        self._check_params()
        if isinstance(X, DemoLog) or (isinstance(X, list | tuple) and X and isinstance(X[0], DemoLog)):
            logs = [X] if isinstance(X, DemoLog) else list(X)
            levels, labels = self.training_windows(logs, regions, sources=sources)
            regs = tuple(regions) if regions is not None else tuple(logs[0].layout.region_names)
            sources = list(sources) if sources is not None else [str(lg.meta.get("source", "")) for lg in logs]
        else:
            levels, labels, regs = self._training_arrays(cast(ArrayLike, X), y, regions)  # logs handled above
            sources = []
        if levels.shape[0] == 0:
            raise SegmentationError("no training windows: the training logs are shorter than half a window")
        classes = np.array(sorted(set(labels.tolist()), key=_natural_key))
        if classes.size < 2:
            raise SegmentationError(f"training data has only the class(es) {classes.tolist()}; need at least two")
        k_of = {c: k for k, c in enumerate(classes.tolist())}
        yk = np.array([k_of[c] for c in labels.tolist()])
        counts = np.zeros((classes.size, levels.shape[1], _N_LEVELS))
        np.add.at(counts, (yk[:, None], np.arange(levels.shape[1])[None, :], levels), 1.0)
        self.classes_ = classes
        self.regions_ = regs
        self.n_features_in_ = levels.shape[1]
        self._set_counts(counts)
        self.training_ = {"sources": sources, "n_windows": int(levels.shape[0])}
        return self

    def _training_arrays(
        self, X: ArrayLike, y: ArrayLike | None, regions: Sequence[str] | None
    ) -> tuple[NDArray[np.int8], NDArray[np.str_], tuple[str, ...]]:
        """Levels (n, R), labels (n,) and region names (R,) of array input to :meth:`fit`."""
        if y is None:
            raise SegmentationError(
                "fit(X, y) requires y to be passed, but the target y is None: "
                "labels y are required when X is an array of levels"
            )
        kind = type_of_target(y)
        if kind not in ("binary", "multiclass"):
            raise SegmentationError(f"y must be one class label per row of X (e.g. 'P1'); Unknown label type: {kind!r}")
        levels = self._check_levels(X, None)
        labels = np.asarray(y).astype(str)
        if labels.shape != (levels.shape[0],):
            raise SegmentationError(f"y must have one label per row of X ({levels.shape[0]}), got shape {labels.shape}")
        regs = tuple(regions) if regions is not None else tuple(f"region{i}" for i in range(levels.shape[1]))
        if len(regs) != levels.shape[1]:
            raise SegmentationError(f"{len(regs)} region names for {levels.shape[1]} columns of X")
        return levels, labels, regs

    def _set_counts(self, counts: NDArray[np.float64]) -> None:
        self.level_counts_ = counts
        self.class_count_ = counts[:, 0, :].sum(axis=1)
        a = float(self.alpha)
        self.feature_log_prob_ = np.log(counts + a) - np.log(self.class_count_ + _N_LEVELS * a)[:, None, None]
        self.noncontact_ = np.all(np.argmax(self.feature_log_prob_, axis=2) == 0, axis=1)

    # ------------------------------------------------------------------ inference on levels
    def _check_levels(self, X: ArrayLike, n_features: int | None) -> NDArray[np.int8]:
        want = f"(n, {n_features})" if n_features is not None else "(n, R)"
        try:
            lv = check_array(X, dtype=None, ensure_min_samples=0, ensure_all_finite=True)
        except (TypeError, ValueError) as exc:
            got = f"shape {np.shape(X)}" if hasattr(X, "shape") else type(X).__name__
            reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise SegmentationError(f"activation levels must be a {want} array, got {got} ({reason})") from None
        if n_features is not None and lv.shape[1] != n_features:
            raise SegmentationError(f"activation levels must be {want}, got shape {lv.shape}")
        if lv.size and (not np.all(np.isin(lv, (0, 1, 2)))):
            raise SegmentationError("activation levels must be integers 0 (NotActive), 1 (LowActive), 2 (HighActive)")
        return lv.astype(np.int8)

    def joint_log_likelihood(self, X: ArrayLike) -> NDArray[np.float64]:
        """Log P(s | G = k) + log P(G = k) (n, K) of level rows X (n, R) (numerator of eq. 5.8).

        Distinct level patterns are scored once (a log has few of them).
        """
        self._check_fitted()
        lv = self._check_levels(X, self.n_features_in_)
        r = lv.shape[1]
        code = (lv.astype(np.int64) * (_N_LEVELS ** np.arange(r, dtype=np.int64))).sum(axis=1)
        uniq, inv = np.unique(code, return_inverse=True)
        pat = (uniq[:, None] // (_N_LEVELS ** np.arange(r, dtype=np.int64))) % _N_LEVELS  # (U, R)
        table = self.feature_log_prob_[:, np.arange(r)[None, :], pat].sum(axis=2)  # (K, U)
        return (table - np.log(self.classes_.size)).T[inv.reshape(-1)]

    def predict_log_proba(self, X: ArrayLike) -> NDArray[np.float64]:
        """Log P(G = k | s) (n, K), eq. 5.8 with a uniform prior."""
        jll = self.joint_log_likelihood(X)
        m = jll.max(axis=1, keepdims=True)
        return jll - (m + np.log(np.exp(jll - m).sum(axis=1, keepdims=True)))

    def predict_proba(self, X: ArrayLike) -> NDArray[np.float64]:
        """P(G = k | s) (n, K), eq. 5.8."""
        return np.exp(self.predict_log_proba(X))

    def predict(self, X: ArrayLike) -> NDArray[np.str_]:
        """MAP class labels (n,) of level rows X (n, R), eq. 5.9."""
        jll = self.joint_log_likelihood(X)
        return self.classes_[np.argmax(jll, axis=1)]

    # ------------------------------------------------------------------ inference on logs
    def window_levels(
        self, readings: ArrayLike, time: ArrayLike, layout: SensorLayout
    ) -> tuple[NDArray[np.int8], NDArray[np.float64], NDArray[np.int64], NDArray[np.float64]]:
        """Levels (W, R) of the 500 ms windows, window start times (W,) [s], frame -> window (T,), means (W, R)."""
        self._check_fitted()
        h = np.asarray(readings)
        self._region_means(h[:1], layout, self.regions_)  # checks shape and regions
        # windowing and region averaging commute (both linear): window the raw readings first
        raw, starts, fw = window_means(h, time, self.window)
        means = self._region_means(raw, layout, self.regions_)
        return activation_levels(means, self.thresholds), starts, fw, means

    def predict_readings(
        self, readings: ArrayLike, time: ArrayLike, layout: SensorLayout, *, rate: float | None = None
    ) -> NDArray[np.int64]:
        """Primitive id (T,) of every frame of raw readings (T, N) (any dtype; processed in chunks)."""
        self._check_fitted()
        self._check_params()
        t = np.asarray(time, dtype=np.float64)
        if self.smoothing == "none":
            lv, _, fw, _ = self.window_levels(readings, t, layout)
            return np.argmax(self.joint_log_likelihood(lv), axis=1)[fw]
        h, h_smooth, fs = self._frame_region_means(readings, t, layout, rate)
        ids = self._viterbi(self._tempered_log_likelihood(h_smooth, fs), t, rate)
        return refine_boundaries(
            ids,
            h,
            h_smooth,
            self.noncontact_,
            search=round(_BOUNDARY_SEARCH * fs),
            floor=_CONTACT_FLOOR * float(self.thresholds[0]),
        )

    def frame_log_likelihood(
        self, readings: ArrayLike, time: ArrayLike, layout: SensorLayout, *, rate: float | None = None
    ) -> NDArray[np.float64]:
        """Tempered per-frame log-likelihoods (T, K) for ``smoothing="hmm"``.

        Levels of the region means averaged over a centred 50 ms window (element noise), scored
        by the model, divided by the frames in half a window (:data:`_EVIDENCE_SPAN`).
        """
        self._check_fitted()
        _, h_smooth, fs = self._frame_region_means(readings, np.asarray(time, dtype=np.float64), layout, rate)
        return self._tempered_log_likelihood(h_smooth, fs)

    def _frame_region_means(
        self, readings: ArrayLike, t: NDArray[np.float64], layout: SensorLayout, rate: float | None
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
        """Region means (T, R), the same after the centred frame smoothing (T, R), and the frame rate [Hz]."""
        fs = self._rate(t, rate)
        width = max(1, round(_FRAME_SMOOTHING * fs))
        h = self._region_means(readings, layout, self.regions_)
        return h, sliding_means(h, width), fs

    def _tempered_log_likelihood(self, h_smooth: NDArray[np.float64], fs: float) -> NDArray[np.float64]:
        span = max(1.0, _EVIDENCE_SPAN * self.window * fs)
        return self.joint_log_likelihood(activation_levels(h_smooth, self.thresholds)) / span

    @staticmethod
    def _rate(t: NDArray[np.float64], rate: float | None) -> float:
        if rate is not None and np.isfinite(rate) and rate > 0:
            return float(rate)
        if t.size < 2:
            return 1.0
        return float(1.0 / np.median(np.diff(t)))

    def _viterbi(self, ll: NDArray[np.float64], t: NDArray[np.float64], rate: float | None) -> NDArray[np.int64]:
        k = self.classes_.size
        stay = 1.0 - 1.0 / max(self.dwell * self._rate(t, rate), 1.0 + 1e-9)
        trans = np.full((k, k), (1.0 - stay) / (k - 1))
        np.fill_diagonal(trans, stay)
        hmm = _LogLikelihoodHMM(n_components=k, implementation="log")
        hmm.startprob_ = np.full(k, 1.0 / k)
        hmm.transmat_ = trans
        _, states = hmm.decode(ll, algorithm="viterbi")
        return states.astype(np.int64)

    def predict_log(self, log: DemoLog) -> NDArray[np.int64]:
        """Primitive id (T,) of every frame of ``log`` (ids index ``classes_``)."""
        return self.predict_readings(log.readings, log.time, log.layout, rate=log.rate)

    def sequence(self, log: DemoLog, *, source: str | None = None) -> PrimitiveSequence:
        """The log's :class:`PrimitiveSequence` (method "tactile").

        One :class:`Primitive` per class that occurs, id = class index, ``label`` = class label,
        kind "noncontact" for :attr:`noncontact_` classes else "tactile"; ``region_means`` the mean
        region intensity over its frames [counts], ``region_levels`` the most frequent activation
        level of each region over its frames (each frame carries its 500 ms window's level).
        ``extra`` holds the class label, the model's level probabilities P(S^i | G) per region,
        and, if the log has labels, the majority ground-truth label of its frames.
        """
        ids = self.predict_log(log)
        h = self._region_means(log.readings, log.layout, self.regions_)
        win_levels, _, fw, _ = self.window_levels(log.readings, log.time, log.layout)
        frame_levels = win_levels[fw]
        prims = []
        probs = np.exp(self.feature_log_prob_)
        for k in np.unique(ids):
            sel = ids == k
            m = h[sel].mean(axis=0)
            lv = np.argmax(np.stack([(frame_levels[sel] == v).sum(axis=0) for v in range(_N_LEVELS)]), axis=0)
            extra: dict[str, Any] = {
                "class": str(self.classes_[k]),
                "level_probabilities": {r: probs[k, i].tolist() for i, r in enumerate(self.regions_)},
            }
            if log.labels is not None:
                vals, cnt = np.unique(log.labels[sel], return_counts=True)
                extra["ground_truth_label"] = str(vals[np.argmax(cnt)])
            prims.append(
                Primitive(
                    id=int(k),
                    kind="noncontact" if self.noncontact_[k] else "tactile",
                    n_frames=int(sel.sum()),
                    label=str(self.classes_[k]),
                    region_levels={r: LEVEL_NAMES[int(v)] for r, v in zip(self.regions_, lv, strict=True)},
                    region_means={r: float(v) for r, v in zip(self.regions_, m, strict=True)},
                    extra=extra,
                )
            )
        return PrimitiveSequence(
            primitives=prims,
            segments=segments_from_labels(log.time, ids),
            source=source if source is not None else str(log.meta.get("path") or log.meta.get("source", "")),
            method="tactile",
            params=self.get_params() | {"classes": self.classes_.tolist(), "schema": TACTILE_SCHEMA},
            rate=log.rate,
            layout=log.layout,
        )

    # ------------------------------------------------------------------ JSON
    def to_dict(self) -> dict[str, Any]:
        """The ``pbd.tactile-classifier/1`` JSON object."""
        self._check_fitted()
        return {
            "schema": TACTILE_SCHEMA,
            "params": {
                "window": float(self.window),
                "thresholds": [float(v) for v in self.thresholds],
                "alpha": float(self.alpha),
                "smoothing": self.smoothing,
                "dwell": float(self.dwell),
            },
            "classes": self.classes_.tolist(),
            "noncontact": self.noncontact_.tolist(),
            "regions": list(self.regions_),
            "levels": list(LEVEL_NAMES),
            "level_counts": self.level_counts_.tolist(),
            "training": self.training_,
        }

    @classmethod
    def from_dict(cls, d: Any, where: str = "tactile model") -> TactilePrimitiveClassifier:
        """A fitted model from a ``pbd.tactile-classifier/1`` JSON object (``where`` begins the errors).

        Raises
        ------
        ModelFormatError
            Another schema, unknown or missing keys, invalid parameters, or counts of the wrong
            shape or sign.
        """
        if not isinstance(d, dict):
            raise ModelFormatError(f"{where}: expected a JSON object with schema {TACTILE_SCHEMA!r}")
        if d.get("schema") != TACTILE_SCHEMA:
            raise ModelFormatError(f"{where}: schema {shorten(d.get('schema'))} is not {TACTILE_SCHEMA!r}")
        valid_keys = {"schema", "params", "classes", "regions", "levels", "level_counts", "training", "noncontact"}
        unknown_keys = sorted(set(d) - valid_keys)
        if unknown_keys:
            raise ModelFormatError(unknown_choice("key", unknown_keys, sorted(valid_keys), where=where))
        for key in ("params", "classes", "regions", "level_counts"):
            if key not in d:
                raise ModelFormatError(f"{where}: missing key {key!r}")
        params = d["params"]
        if not isinstance(params, dict):
            raise ModelFormatError(f"{where}: 'params' must be an object")
        unknown = set(params) - set(_PARAM_NAMES)
        if unknown:
            raise ModelFormatError(unknown_choice("params", sorted(unknown), _PARAM_NAMES, where=f"{where}: 'params'"))
        model = cls(**params)
        try:
            model._check_params()
        except SegmentationError as exc:
            raise ModelFormatError(f"{where}: {exc}") from None
        classes = d["classes"]
        regions = d["regions"]
        if not (isinstance(classes, list) and len(classes) >= 2 and all(isinstance(c, str) for c in classes)):
            raise ModelFormatError(f"{where}: 'classes' must be a list of at least two label strings")
        if not (isinstance(regions, list) and regions and all(isinstance(r, str) for r in regions)):
            raise ModelFormatError(f"{where}: 'regions' must be a non-empty list of region names")
        try:
            counts = np.asarray(d["level_counts"], dtype=np.float64)
        except (TypeError, ValueError):
            raise ModelFormatError(f"{where}: 'level_counts' must be numbers") from None
        want = (len(classes), len(regions), _N_LEVELS)
        if counts.shape != want:
            raise ModelFormatError(f"{where}: 'level_counts' must have shape {list(want)}, got {list(counts.shape)}")
        if not np.all(np.isfinite(counts)) or np.any(counts < 0):
            raise ModelFormatError(f"{where}: 'level_counts' must be non-negative finite counts")
        model.classes_ = np.array(classes)
        model.regions_ = tuple(regions)
        model.n_features_in_ = len(regions)
        model._set_counts(counts)
        model.training_ = dict(d.get("training") or {})
        return model

    def save(self, path: str | os.PathLike[str], *, overwrite: bool = False) -> Path:
        """Write the model as ``pbd.tactile-classifier/1`` JSON (atomic; refuses to overwrite unless asked)."""
        return atomic_write_json(path, self.to_dict(), overwrite=overwrite)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> TactilePrimitiveClassifier:
        """Read a model saved by :meth:`save`."""
        p = Path(path)
        d = read_json(p, f"a tactile classifier ({TACTILE_SCHEMA}) written by `pbd train-tactile`")
        return cls.from_dict(d, where=str(p))
