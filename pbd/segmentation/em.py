"""EM segmentation of a demonstration into primitives (Matsuo et al. 2009, Sec. II-C), plus a sticky HMM.

Method
------
1. Features per frame: the CFI (6 values [N], eq. 8) or, as the paper's Fig. 10 baseline, the
   raw 60 pad forces [N].
2. Scaling: log(1 + x / 1 N) (``scaling="log"``, default) then standardisation. The CFI is a
   force magnitude whose spread grows with its size (a firmer grip varies more in newtons) and
   primitives differ by force ratios; the no-contact cluster sits at the noise floor.
   ``"sqrt"`` = signed square root, ``"none"`` = the paper's features as they are.
   ``temporal="rate"`` (beyond the paper, off by default) appends one column: the compressed
   speed of change of the contact magnitude, log(1 + |d/dt log(1 + ||W_f||_F / 1 N)| · 1 s), a
   least-squares slope over a centred window of ``temporal_window`` [s]
   (:mod:`pbd.features.temporal`). Approach/release are ramps, steady grasps plateaus.
3. EM over a Gaussian mixture with K components (sklearn ``GaussianMixture``; full covariances
   for K <= 2 on the CFI, diagonal for K >= 3 and for raw pads (``covariance_type="auto"``),
   ``n_init`` restarts, fixed ``random_state``). Long logs are fitted on an evenly strided
   subsample of ``max_fit_frames`` frames (then every frame is labelled).
4. Labelling: ``smoothing="none"`` = the paper (each frame to its most probable component);
   ``smoothing="hmm"`` = Viterbi path of a sticky HMM over the same components
   (:mod:`pbd.segmentation.hmm`, mean state duration ``mean_dwell`` [s]).
5. ``n_primitives="auto"``: K in 1..``k_max``, by default the number of kinds of held segment
   (change points, then clustering of the segments: :mod:`pbd.segmentation.changepoints`,
   ``k_selection="changepoint"``), or by the path criterion of
   :mod:`pbd.segmentation.model_selection` (``k_selection="criterion"``); the account in ``scores_``.
6. Ids: primitives are numbered in order of first appearance in the training log; the primitive
   with the smallest mean contact magnitude ||W_f||_F = sqrt(Σ F_i²) [N] is ``noncontact_id_`` if
   that mean is below ``noncontact_threshold`` [N].
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.special import logsumexp
from sklearn.base import BaseEstimator, ClusterMixin
from sklearn.mixture import GaussianMixture

from pbd._io import atomic_write_json, read_json
from pbd.errors import SegmentationError, unknown_choice
from pbd.features._threads import single_blas_thread
from pbd.features.cfi import log_cfi
from pbd.features.temporal import log_magnitude_rate
from pbd.primitives import PrimitiveSequence
from pbd.segmentation.changepoints import changepoint_k, held_segments
from pbd.segmentation.em_file import EM_SCHEMA, em_from_dict, em_to_dict
from pbd.segmentation.hmm import self_transition, sticky_transmat, viterbi
from pbd.segmentation.model_selection import select_n_primitives
from pbd.segmentation.validation import check_features, check_fitted, check_n_features

__all__ = ["EM_SCHEMA", "EMSegmenter", "log_features"]

_FEATURES = ("cfi", "raw")
_SMOOTHING = ("hmm", "none")
_SCALING = ("sqrt", "log", "none")
_TEMPORAL = ("none", "rate")
_K_SELECTION = ("changepoint", "criterion")
_DEFAULT_RATE = 33.0
_FITTED = ("means_", "covariances_", "weights_", "scaler_center_", "scaler_scale_", "rate_")


def log_features(log: Any, kind: str, *, radius: float | None = None) -> NDArray[np.float64]:
    """Per-frame features (T, d) of a DemoLog: "cfi" -> (T, 6) [N]; "raw" -> pad forces (T, N) [N]."""
    if kind == "cfi":
        return log_cfi(log, radius=radius)
    if kind == "raw":
        return np.asarray(log.layout.to_newtons(log.readings), dtype=np.float64)
    raise SegmentationError(unknown_choice("features", kind, _FEATURES))


def contact_magnitude(X: NDArray[np.float64], kind: str) -> NDArray[np.float64]:
    """||W_f||_F = sqrt(Σ F_i²) [N] per frame, from CFI (σ_f1..3) or raw pad forces."""
    cols = X[:, :3] if kind == "cfi" else X
    return np.sqrt(np.einsum("ij,ij->i", cols, cols))


def _log_gaussian(Z: NDArray, means: NDArray, covs: NDArray, cov_type: str) -> NDArray:
    """Log N(z_t | μ_k, Σ_k), (T, K)."""
    T, d = Z.shape
    K = means.shape[0]
    out = np.empty((T, K))
    for k in range(K):
        diff = Z - means[k]
        if cov_type == "full":
            L = np.linalg.cholesky(covs[k])
            sol = np.linalg.solve(L, diff.T)  # (d, T)
            maha = np.einsum("ij,ij->j", sol, sol)
            logdet = 2.0 * np.sum(np.log(np.diag(L)))
        elif cov_type == "diag":
            maha = np.einsum("ij,ij->i", diff / covs[k], diff)
            logdet = float(np.sum(np.log(covs[k])))
        else:  # pragma: no cover - validated in fit
            raise SegmentationError(f"covariance_type {cov_type!r} not supported")
        out[:, k] = -0.5 * (d * np.log(2 * np.pi) + logdet + maha)
    return out


class EMSegmenter(ClusterMixin, BaseEstimator):
    """Gaussian-mixture (EM) segmenter on CFI or raw pad features, with optional sticky-HMM decoding.

    Parameters
    ----------
    n_primitives : int or "auto"
        K, or "auto" to choose K in 1..``k_max`` (see ``scores_``).
    features : {"cfi", "raw"}
        Used by :meth:`fit_log` / :meth:`predict_log`: CFI (6) or raw pad forces (N, Fig. 10 baseline).
    smoothing : {"hmm", "none"}
        Sticky-HMM Viterbi decoding, or independent per-frame MAP (the paper).
    random_state : int
        Seed of the EM initialisations (same input + seed -> same labels).
    scaling : {"sqrt", "log", "none"}
        Compression before standardisation (module docstring).
    covariance_type : {"auto", "full", "diag"}
        "auto": full covariances for K <= 2 primitives on up to 13 model features (the CFI),
        diagonal otherwise: raw pads (a full 60x60 covariance per primitive has 1830 parameters
        and overfits the no-contact noise), and K >= 3, where a full covariance lets one component
        stretch along the ramps and the weak holds alike (chosen on the ``tune`` settings family;
        measurements: docs/segmentation.md, "Validation protocol"; K = 2 keeps full covariances,
        which count more of the ramp frames as the grasp). The
        path criterion of ``k_selection="criterion"`` compares fits over K and keeps full
        covariances for every K on the CFI (its price on parameters was set for them).
    n_init, max_iter, tol, reg_covar
        Passed to ``GaussianMixture`` (reg_covar in standardised units).
    mean_dwell : float
        Mean state duration of the sticky HMM [s].
    k_max : int
        Largest K tried by "auto".
    switch_penalty : float
        κ of the K selection criterion (price of one segment boundary in units of log n). Default
        0: chosen on the ``tune`` settings family; 1 (the earlier default) under-segments the real
        F-Scan insole walk (measurements: docs/segmentation.md).
    evidence_window : float
        [s] of one independent observation in the K selection criterion (n = T / (rate · w)).
    max_fit_frames : int
        EM runs on at most this many (evenly strided) frames.
    noncontact_threshold : float
        [N]: the lowest-magnitude primitive is "noncontact" if its mean ||W_f||_F is below this.
    temporal : {"none", "rate"}
        "rate" appends the speed of change of the contact magnitude (module docstring, step 2) to
        the compressed features: separates approach/release ramps from weak steady grasps
        (screw K = 3), but costs accuracy on the writing task's K = 8 groups
        (docs/segmentation.md), hence off by default.
    temporal_window : float
        [s] centred window of the local slope of ``temporal="rate"``.
    k_selection : {"changepoint", "criterion"}
        How ``n_primitives="auto"`` chooses K: the number of kinds of held segment
        (:mod:`pbd.segmentation.changepoints`) or the path criterion over fits K = 1..``k_max``
        (:mod:`pbd.segmentation.model_selection`, with ``switch_penalty`` and ``evidence_window``).
    """

    def __init__(
        self,
        n_primitives: int | str = 2,
        features: str = "cfi",
        smoothing: str = "hmm",
        random_state: int | None = 0,
        *,
        scaling: str = "log",
        covariance_type: str = "auto",
        n_init: int = 5,
        max_iter: int = 300,
        tol: float = 1e-4,
        reg_covar: float = 1e-3,
        mean_dwell: float = 1.0,
        k_max: int = 8,
        switch_penalty: float = 0.0,
        evidence_window: float = 0.5,
        max_fit_frames: int = 10000,
        noncontact_threshold: float = 2.0,
        temporal: str = "none",
        temporal_window: float = 0.2,
        k_selection: str = "changepoint",
    ) -> None:
        self.n_primitives = n_primitives
        self.features = features
        self.smoothing = smoothing
        self.random_state = random_state
        self.scaling = scaling
        self.covariance_type = covariance_type
        self.n_init = n_init
        self.max_iter = max_iter
        self.tol = tol
        self.reg_covar = reg_covar
        self.mean_dwell = mean_dwell
        self.k_max = k_max
        self.switch_penalty = switch_penalty
        self.evidence_window = evidence_window
        self.max_fit_frames = max_fit_frames
        self.noncontact_threshold = noncontact_threshold
        self.temporal = temporal
        self.temporal_window = temporal_window
        self.k_selection = k_selection

    # ------------------------------------------------------------------ validation / scaling
    def _check_params(self) -> None:
        k = self.n_primitives
        if not (k == "auto" or (isinstance(k, int | np.integer) and not isinstance(k, bool) and k >= 1)):
            raise SegmentationError(f"n_primitives must be a positive integer or 'auto', got {k!r}")
        for name, val, valid in (
            ("features", self.features, _FEATURES),
            ("smoothing", self.smoothing, _SMOOTHING),
            ("scaling", self.scaling, _SCALING),
            ("covariance_type", self.covariance_type, ("auto", "full", "diag")),
            ("temporal", self.temporal, _TEMPORAL),
            ("k_selection", self.k_selection, _K_SELECTION),
        ):
            if val not in valid:
                raise SegmentationError(unknown_choice(name, val, valid, where="EMSegmenter"))
        if not (self.mean_dwell > 0):
            raise SegmentationError(f"mean_dwell must be > 0 s, got {self.mean_dwell!r}")
        if not (isinstance(self.temporal_window, int | float) and self.temporal_window > 0):
            raise SegmentationError(f"temporal_window must be > 0 s, got {self.temporal_window!r}")
        if not (isinstance(self.k_max, int) and self.k_max >= 1):
            raise SegmentationError(f"k_max must be a positive integer, got {self.k_max!r}")

    def _compress(self, X: NDArray[np.float64]) -> NDArray[np.float64]:
        if self.scaling == "sqrt":
            return np.sign(X) * np.sqrt(np.abs(X))
        if self.scaling == "log":
            return np.log1p(np.maximum(X, 0.0))
        return X.copy()

    def _feature_kind(self, d: int) -> str:
        return self.features if d == 6 or self.features == "raw" else "raw"

    def _model_features(self, X: NDArray[np.float64], rate: float) -> NDArray[np.float64]:
        """Compressed features (T, d + d_t): the compressed X, then the temporal columns."""
        C = self._compress(X)
        if self.temporal == "none":
            return C
        # "rate": compressed speed of change of the contact magnitude ||W_f||_F
        mag = contact_magnitude(X, self._feature_kind(X.shape[1]))
        extra = log_magnitude_rate(mag, rate, self.temporal_window)
        return np.hstack([C, extra[:, None]])

    def _n_temporal(self, d: int) -> int:
        """Temporal columns appended to d features (0 or 1)."""
        return 0 if self.temporal == "none" else 1

    def _transform(self, X: NDArray[np.float64], rate: float) -> NDArray[np.float64]:
        Z = self._model_features(X, rate)
        Z -= self.scaler_center_
        Z /= self.scaler_scale_
        return Z

    # ------------------------------------------------------------------ fitting
    def _covariance_for(self, k: int, n_model_features: int) -> str:
        """The covariance type of a K = ``k`` mixture in ``n_model_features`` dimensions."""
        if self.covariance_type != "auto":
            return str(self.covariance_type)
        if n_model_features > 13:
            return "diag"
        # the path criterion prices parameters across K = 1..k_max: its fits keep one covariance type
        by_criterion = self.n_primitives == "auto" and self.k_selection == "criterion"
        return "full" if k <= 2 or by_criterion else "diag"

    def _fit_gmm(self, Zfit: NDArray[np.float64], k: int) -> GaussianMixture:
        gmm = GaussianMixture(
            n_components=k,
            covariance_type=self._covariance_for(k, Zfit.shape[1]),
            n_init=self.n_init,
            max_iter=self.max_iter,
            tol=self.tol,
            reg_covar=self.reg_covar,
            random_state=self.random_state,
            init_params="k-means++",
        )
        gmm.fit(Zfit)
        return gmm

    def _decode(
        self,
        Z: NDArray[np.float64],
        weights: NDArray,
        means: NDArray,
        covs: NDArray,
        rate: float,
        covariance_type: str,
    ) -> tuple[NDArray[np.int64], float]:
        K = means.shape[0]
        if self.smoothing == "hmm" and K > 1:
            A = sticky_transmat(K, self_transition(rate, self.mean_dwell))
            logprob, path = viterbi(Z, means, covs, covariance_type, A)
            return path, logprob
        ll = _log_gaussian(Z, means, covs, covariance_type) + np.log(weights)
        lab = np.argmax(ll, axis=1).astype(np.int64)
        return lab, float(np.sum(ll[np.arange(Z.shape[0]), lab]))

    def fit(self, X: ArrayLike, y: Any = None, *, rate: float | None = None) -> EMSegmenter:
        """Fit on features X (T, d) in [N] (CFI or raw), frames in time order at ``rate`` [Hz].

        Parameters
        ----------
        X : array-like (T, d)
            Per-frame features [N], in time order.
        y : ignored
            Present for the scikit-learn API.
        rate : float, optional
            Frame rate [Hz] (default 33 Hz, the prism's).

        Returns
        -------
        EMSegmenter
            ``self``, fitted (``labels_`` are the decoded ids of X).
        """
        with single_blas_thread():
            return self._fit(X, rate)

    def _fit(self, X: ArrayLike, rate: float | None) -> EMSegmenter:
        self._check_params()
        A = check_features(X)
        rate = _DEFAULT_RATE if rate is None else float(rate)
        if not (np.isfinite(rate) and rate > 0):
            raise SegmentationError(f"rate must be a positive frame rate [Hz], got {rate!r}")
        Z = self._standardise(A, rate)
        stride = max(1, int(np.ceil(A.shape[0] / self.max_fit_frames)))
        gmm, lab, self.scores_ = self._choose_and_fit(Z, Z[::stride], rate)
        self._store_fit(gmm, lab, A, rate)
        return self

    def _standardise(self, X: NDArray[np.float64], rate: float) -> NDArray[np.float64]:
        """Fit the scaler on the model features of X (T, d) and return them standardised (T, d_m)."""
        C = self._model_features(X, rate)
        self.scaler_center_ = C.mean(axis=0)
        sd = C.std(axis=0)
        self.scaler_scale_ = np.where(sd > 1e-12, sd, 1.0)
        return (C - self.scaler_center_) / self.scaler_scale_

    def _fit_one(
        self, Z: NDArray[np.float64], Zfit: NDArray[np.float64], k: int, rate: float
    ) -> tuple[GaussianMixture, NDArray[np.int64], float]:
        """EM with k components on Zfit, then the decoded ids (T,) of Z and the path log-probability."""
        if Zfit.shape[0] < k:
            raise SegmentationError(
                f"{Z.shape[0]} frames cannot be split into {k} primitives (n_samples = {Z.shape[0]}); "
                f"give k <= {Zfit.shape[0]} or 'auto'"
            )
        gmm = self._fit_gmm(Zfit, k)
        lab, logprob = self._decode(Z, gmm.weights_, gmm.means_, gmm.covariances_, rate, gmm.covariance_type)
        return gmm, lab, logprob

    def _choose_and_fit(
        self, Z: NDArray[np.float64], Zfit: NDArray[np.float64], rate: float
    ) -> tuple[GaussianMixture, NDArray[np.int64], list[dict[str, Any]]]:
        """The mixture for K = ``n_primitives`` (or the K chosen by ``k_selection``), ids (T,), scores."""
        if self.n_primitives != "auto":
            gmm, lab, _ = self._fit_one(Z, Zfit, int(self.n_primitives), rate)
            return gmm, lab, []
        k_max = min(self.k_max, Zfit.shape[0])
        if self.k_selection == "changepoint":
            best, info = changepoint_k(Z, rate, k_max=k_max, segments=held_segments(Z, rate))
            gmm, lab, _ = self._fit_one(Z, Zfit, best, rate)
            return gmm, lab, [{"k": int(best), "k_selection": "changepoint", **info}]

        def fit_and_decode(k: int) -> tuple[Any, NDArray[np.int64], float, float, float]:
            gmm, lab, logprob = self._fit_one(Z, Zfit, k, rate)
            bic = float(gmm.bic(Z))
            resp = gmm.predict_proba(Z)
            ent = -float(np.sum(resp * np.log(np.clip(resp, 1e-300, None))))
            return (gmm, lab), lab, logprob, bic, bic + 2.0 * ent

        best, scores, models = select_n_primitives(
            list(range(1, k_max + 1)),
            fit_and_decode,
            n_frames=Z.shape[0],
            n_features=Z.shape[1],
            covariance_type=lambda k: self._covariance_for(k, Z.shape[1]),
            switch_penalty=self.switch_penalty,
            n_eff=Z.shape[0] / max(rate * self.evidence_window, 1.0),
        )
        gmm, lab = models[best]
        return gmm, lab, scores

    def _store_fit(self, gmm: GaussianMixture, lab: NDArray[np.int64], X: NDArray[np.float64], rate: float) -> None:
        """Set the fitted attributes from the mixture and the ids (T,) of X (T, d).

        Ids are renumbered in order of first appearance (unused components after, by weight); the
        weakest primitive is the noncontact one if its mean magnitude is below the threshold.
        """
        weights, means, covs = gmm.weights_, gmm.means_, gmm.covariances_
        self.covariance_type_ = str(gmm.covariance_type)
        used, first_at = np.unique(lab, return_index=True)
        first = [int(c) for c in used[np.argsort(first_at)]]
        rest = sorted((c for c in range(len(weights)) if c not in first), key=lambda c: -weights[c])
        order = np.array(first + rest)
        self.weights_ = weights[order]
        self.means_ = means[order]
        self.covariances_ = covs[order]
        inv = np.empty_like(order)
        inv[order] = np.arange(order.size)
        self.labels_ = inv[lab]
        self.n_primitives_ = int(order.size)
        self.n_features_in_ = X.shape[1]
        self.rate_ = rate
        self.transmat_ = sticky_transmat(self.n_primitives_, self_transition(rate, self.mean_dwell))
        self.converged_ = bool(gmm.converged_)
        self.n_iter_ = int(gmm.n_iter_)
        mag = contact_magnitude(X, self._feature_kind(X.shape[1]))
        counts = np.bincount(self.labels_, minlength=order.size)
        sums = np.bincount(self.labels_, weights=mag, minlength=order.size)
        self.contact_magnitude_ = np.where(counts > 0, sums / np.maximum(counts, 1), np.inf)
        low = int(np.argmin(self.contact_magnitude_))
        self.noncontact_id_ = low if self.contact_magnitude_[low] < self.noncontact_threshold else None

    def fit_predict(self, X: ArrayLike, y: Any = None, *, rate: float | None = None) -> NDArray[np.int64]:
        """Fit on X (T, d) [N] at ``rate`` [Hz] and return the decoded primitive ids (T,)."""
        return self.fit(X, rate=rate).labels_

    def predict(self, X: ArrayLike, *, rate: float | None = None) -> NDArray[np.int64]:
        """Primitive ids (T,) of features X (T, d) [N] with the fitted model."""
        self._check_fitted()
        X = check_features(X)
        check_n_features(X, self.n_features_in_, type(self).__name__)
        rate = self.rate_ if rate is None else float(rate)
        with single_blas_thread():
            Z = self._transform(X, rate)
            lab, _ = self._decode(Z, self.weights_, self.means_, self.covariances_, rate, self.covariance_type_)
        return lab

    def predict_proba(self, X: ArrayLike, *, rate: float | None = None) -> NDArray[np.float64]:
        """Per-frame mixture posteriors (T, K) (no temporal smoothing)."""
        self._check_fitted()
        rate = self.rate_ if rate is None else float(rate)
        X = check_features(X)
        check_n_features(X, self.n_features_in_, type(self).__name__)
        Z = self._transform(X, rate)
        ll = _log_gaussian(Z, self.means_, self.covariances_, self.covariance_type_) + np.log(self.weights_)
        return np.exp(ll - logsumexp(ll, axis=1, keepdims=True))

    def _check_fitted(self) -> None:
        check_fitted(self, _FITTED, "call fit(X) or fit_log(log) first")

    # ------------------------------------------------------------------ logs
    def log_features(self, log: Any) -> NDArray[np.float64]:
        """Features (T, d) of ``log`` for this segmenter (CFI with the log's own λ = 1/r, or raw)."""
        if self.features == "raw" and hasattr(self, "sensor_names_") and self.sensor_names_ is not None:
            names = tuple(log.layout.names)
            if names != tuple(self.sensor_names_):
                raise SegmentationError(
                    f"raw-feature model was fitted on layout {self.layout_name_!r} with {len(self.sensor_names_)} "
                    f"sensors; log layout {log.layout.name!r} has {len(names)} ({names[:3]}...): use features='cfi'"
                )
        return log_features(log, self.features)

    def fit_log(self, log: Any, *, X: ArrayLike | None = None) -> EMSegmenter:
        """Fit on a DemoLog (features per ``self.features``, frame rate from the log).

        ``X`` may pass the log's features (T, d) if already computed (:meth:`log_features`).
        """
        self._check_params()
        if log.n_frames < 2:
            raise SegmentationError(
                f"the log has {log.n_frames} frame(s); segmentation needs a recording of at least 2 frames"
            )
        X = self.log_features(log) if X is None else X
        self.fit(X, rate=log.rate)
        self.layout_name_ = log.layout.name
        self.radius_ = float(log.layout.radius)
        self.sensor_names_ = list(log.layout.names) if self.features == "raw" else None
        self.source_ = str(log.meta.get("source", "")) if isinstance(log.meta, dict) else ""
        return self

    def predict_log(self, log: Any) -> NDArray[np.int64]:
        """Primitive ids (T,) of every frame of ``log``."""
        self._check_fitted()
        rate = log.rate if np.isfinite(log.rate) else self.rate_
        return self.predict(self.log_features(log), rate=rate)

    def sequence(
        self,
        log: Any,
        labels: NDArray[np.int64] | None = None,
        *,
        source: str | None = None,
        cfi: NDArray[np.float64] | None = None,
    ) -> PrimitiveSequence:
        """The :class:`PrimitiveSequence` of ``log`` (labels default to :meth:`predict_log`).

        ``cfi`` (T, 6) may pass the log's CFI if already computed.
        """
        from pbd.segmentation.describe import describe

        self._check_fitted()
        if labels is None:
            X = self.log_features(log)
            if self.features == "cfi" and cfi is None:
                cfi = X
            rate = log.rate if np.isfinite(log.rate) else self.rate_
            labels = self.predict(X, rate=rate)
        params = {k: v for k, v in self.get_params().items()}
        params["k"] = self.n_primitives  # as requested (int or "auto"), for a refit
        params["n_primitives_"] = self.n_primitives_
        if self.scores_:
            params["scores"] = self.scores_
        return describe(
            log,
            labels,
            method=self.features,
            params=params,
            noncontact_id=self.noncontact_id_,
            source=source if source is not None else str(log.meta.get("source", "")),
            cfi=cfi,
        )

    # ------------------------------------------------------------------ JSON
    def to_dict(self) -> dict[str, Any]:
        """The fitted model as a JSON-able dict (schema ``pbd.em-segmenter/1``, :mod:`~pbd.segmentation.em_file`)."""
        self._check_fitted()
        return em_to_dict(self)

    def save(self, path: str | os.PathLike[str], overwrite: bool = False) -> Path:
        """Write the fitted model as JSON (schema ``pbd.em-segmenter/1``), atomically."""
        return atomic_write_json(path, self.to_dict(), overwrite=overwrite)

    @classmethod
    def from_dict(cls, d: Any, where: str = "model") -> EMSegmenter:
        """A fitted model from :meth:`to_dict`'s dict; ``where`` (e.g. the file) begins every error message.

        Raises
        ------
        ModelFormatError
            The dict is not a valid ``pbd.em-segmenter/1`` model (the message names the field).
        """
        return em_from_dict(cls, d, where)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> EMSegmenter:
        """Read a model written by :meth:`save` (``pbd segment --save-model``), every field checked."""
        p = Path(path)
        d = read_json(p, f"an EM segmenter model ({EM_SCHEMA}) written by `pbd segment --save-model`")
        return cls.from_dict(d, where=str(p))
