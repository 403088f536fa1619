r"""Choosing the number of primitives K without over-segmenting.

Plain BIC of a Gaussian mixture keeps adding components when a primitive's CFI cloud is not
Gaussian (a rotation sweeps σ_t over a curved path), and the extra components then alternate
frame by frame ("flicker"). We score each K by a classification criterion of the decoded
segmentation — ICL (Biernacki et al. 2000) of the sticky HMM path, plus a BIC-like price of
``switch_penalty · log n`` for every segment boundary (each boundary is one more change-point
parameter):

.. math::

    C(K) = -2 \frac{n}{T} \log p(X, \hat z \mid \theta_K) + (\nu_K + \kappa S_K) \log n

with \hat z the Viterbi path (or the MAP labels without smoothing), \nu_K the mixture's free
parameters, S_K the number of label switches along the path and κ the switch penalty. The
smallest C wins. Frames at 33 Hz are far from independent (a grip changes over hundreds of
milliseconds), so the T frames carry the evidence of only n = T / (f · w) independent
observations, w the ``evidence_window`` (default 0.5 s, the decision window of Faria's tactile
classifier): the log-likelihood is scaled by n/T and the penalties use log n. Without that
correction (w = 1 frame) every criterion — BIC, ICL, ours — keeps splitting the non-Gaussian
CFI cloud of a rotation (measurements: docs/segmentation.md, "K = 'auto' by the path
criterion"). ``scores`` also list plain BIC and the mixture's ICL (BIC + 2 × entropy of the posteriors) for comparison.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["gmm_n_parameters", "segmentation_criterion", "select_n_primitives"]


def gmm_n_parameters(k: int, d: int, covariance_type: str) -> int:
    """Free parameters of a K-component mixture in d dimensions."""
    cov = {"full": k * d * (d + 1) // 2, "diag": k * d, "spherical": k, "tied": d * (d + 1) // 2}[covariance_type]
    return int(cov + k * d + k - 1)


def segmentation_criterion(
    path_logprob: float, n_params: int, n_switches: int, n_frames: int, switch_penalty: float, n_eff: float
) -> float:
    """C(K) of the module docstring (smaller is better)."""
    n_eff = float(min(max(n_eff, 2.0), n_frames))
    return float(-2.0 * (n_eff / n_frames) * path_logprob + (n_params + switch_penalty * n_switches) * np.log(n_eff))


def select_n_primitives(
    k_values: Sequence[int],
    fit_and_decode: Callable[[int], tuple[Any, NDArray[np.int64], float, float, float]],
    *,
    n_frames: int,
    n_features: int,
    covariance_type: str | Callable[[int], str],
    switch_penalty: float,
    n_eff: float | None = None,
) -> tuple[int, list[dict[str, float]], dict[int, Any]]:
    """Score every K in ``k_values`` and return (best K, scores, fitted models by K).

    ``fit_and_decode(k)`` returns (model, labels (T,), path log-probability, BIC, ICL).
    ``n_eff`` is the effective number of independent observations (default ``n_frames``);
    ``covariance_type`` may be a function of K (the fits' covariance type for that K).
    """
    n_eff = float(n_frames) if n_eff is None else float(n_eff)
    scores: list[dict[str, float]] = []
    models: dict[int, Any] = {}
    for k in k_values:
        model, labels, logprob, bic, icl = fit_and_decode(k)
        switches = int(np.count_nonzero(labels[1:] != labels[:-1]))
        cov = covariance_type(k) if callable(covariance_type) else covariance_type
        nu = gmm_n_parameters(k, n_features, cov)
        crit = segmentation_criterion(logprob, nu, switches, n_frames, switch_penalty, n_eff)
        used = int(np.unique(labels).size)
        scores.append(
            {
                "k": int(k),
                "criterion": crit,
                "bic": float(bic),
                "icl": float(icl),
                "n_switches": switches,
                "path_logprob": float(logprob),
                "states_used": used,
            }
        )
        models[k] = model
    best = min(scores, key=lambda s: (s["criterion"], s["k"]))
    return int(best["k"]), scores, models
