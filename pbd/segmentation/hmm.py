r"""Temporal smoothing: Viterbi decoding of a sticky hidden Markov model over Gaussian-mixture emissions.

Matsuo et al. label every frame independently (EM / GMM clustering). Contact states persist for
hundreds of milliseconds, so we decode the most probable STATE PATH of an HMM whose states are the
mixture components (same means and covariances), with a "sticky" transition matrix

.. math::

    A_{kk} = p, \qquad A_{kj} = (1 - p)/(K - 1) \; (j \ne k), \qquad p = \exp(-1 / (f \, \tau)),

i.e. geometric state durations with mean ≈ τ seconds at frame rate f [Hz]. A switch costs
``log(p (K-1) / (1-p))`` nats, so single ambiguous frames no longer flicker while a clear change of
contact (emission log-likelihood ratios of tens of nats) passes immediately.

The HMM is hmmlearn's :class:`~hmmlearn.hmm.GaussianHMM`, initialised from the fitted
:class:`~sklearn.mixture.GaussianMixture` and used for decoding only (no Baum–Welch re-estimation:
the emissions stay exactly the paper's EM clusters, the HMM only adds the temporal prior).
"""

from __future__ import annotations

import numpy as np
from hmmlearn.hmm import GaussianHMM
from numpy.typing import NDArray
from sklearn.mixture import GaussianMixture

__all__ = ["gaussian_hmm_from_gmm", "gmm_viterbi", "self_transition", "sticky_transmat", "viterbi"]


def self_transition(rate: float, mean_dwell: float) -> float:
    """P = exp(-1/(rate · mean_dwell)): stay probability for a mean state duration ``mean_dwell`` [s]."""
    return float(np.exp(-1.0 / max(rate * mean_dwell, 1.0)))


def sticky_transmat(n_states: int, p_stay: float) -> NDArray[np.float64]:
    """(K, K) transition matrix with ``p_stay`` on the diagonal and the rest spread uniformly."""
    if n_states == 1:
        return np.ones((1, 1))
    A = np.full((n_states, n_states), (1.0 - p_stay) / (n_states - 1))
    np.fill_diagonal(A, p_stay)
    return A


def gaussian_hmm_from_gmm(
    means: NDArray[np.float64],
    covariances: NDArray[np.float64],
    covariance_type: str,
    transmat: NDArray[np.float64],
    startprob: NDArray[np.float64] | None = None,
) -> GaussianHMM:
    """A decoding-ready hmmlearn GaussianHMM with the mixture's components as states.

    Parameters
    ----------
    means : (K, d)
    covariances : GaussianMixture's ``covariances_`` for ``covariance_type`` ("full": (K, d, d),
        "diag": (K, d), "spherical": (K,), "tied": (d, d)).
    transmat : (K, K)
    startprob : (K,), default uniform.
    """
    K, d = means.shape
    hmm = GaussianHMM(n_components=K, covariance_type=covariance_type, init_params="", params="", min_covar=0.0)
    hmm.n_features = d
    hmm.startprob_ = np.full(K, 1.0 / K) if startprob is None else np.asarray(startprob, dtype=np.float64)
    hmm.transmat_ = np.asarray(transmat, dtype=np.float64)
    hmm.means_ = np.asarray(means, dtype=np.float64)
    hmm.covars_ = np.asarray(covariances, dtype=np.float64)
    return hmm


def viterbi(
    X: NDArray[np.float64],
    means: NDArray[np.float64],
    covariances: NDArray[np.float64],
    covariance_type: str,
    transmat: NDArray[np.float64],
    startprob: NDArray[np.float64] | None = None,
) -> tuple[float, NDArray[np.int64]]:
    """Most probable state path (T,) of X (T, d) and its log-probability log p(X, path) [nats]."""
    hmm = gaussian_hmm_from_gmm(means, covariances, covariance_type, transmat, startprob)
    logprob, path = hmm.decode(X, algorithm="viterbi")
    return float(logprob), path.astype(np.int64)


def gmm_viterbi(gmm: GaussianMixture, X: NDArray[np.float64], transmat: NDArray[np.float64]) -> tuple[float, NDArray]:
    """:func:`viterbi` with a fitted GaussianMixture's components."""
    return viterbi(X, gmm.means_, gmm.covariances_, gmm.covariance_type, transmat)
