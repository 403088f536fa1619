"""The saved EM segmenter (``pbd.em-segmenter/1``, JSON, no pickle): writing it, and reading it back checked.

:func:`em_to_dict` turns a fitted :class:`~pbd.segmentation.em.EMSegmenter` into a JSON-able dict;
:func:`em_from_dict` rebuilds one from such a dict and refuses anything that would not make a
valid mixture and chain, with a :class:`~pbd.errors.ModelFormatError` whose message names the
field (``where`` first, e.g. the file). The layout of the file is in docs/segmentation.md.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from pbd import _fields
from pbd.errors import ModelFormatError, shorten, unknown_choice

__all__ = ["EM_SCHEMA", "MODEL_KEYS", "em_from_dict", "em_to_dict"]

EM_SCHEMA = "pbd.em-segmenter/1"

MODEL_KEYS = (
    "schema",
    "params",
    "features",
    "n_primitives",
    "n_features",
    "rate",
    "scaler",
    "gmm",
    "transmat",
    "noncontact_id",
    "contact_magnitude",
    "layout",
    "scores",
    "converged",
)
"""The top-level keys of a saved model."""


def em_to_dict(m: Any) -> dict[str, Any]:
    """The fitted segmenter ``m`` as a dict of JSON types (schema :data:`EM_SCHEMA`)."""
    return {
        "schema": EM_SCHEMA,
        "params": m.get_params(),
        "features": m.features,
        "n_primitives": m.n_primitives_,
        "n_features": m.n_features_in_,
        "rate": m.rate_,
        "scaler": {"kind": m.scaling, "center": m.scaler_center_.tolist(), "scale": m.scaler_scale_.tolist()},
        "gmm": {
            "covariance_type": m.covariance_type_,
            "weights": m.weights_.tolist(),
            "means": m.means_.tolist(),
            "covariances": m.covariances_.tolist(),
        },
        "transmat": m.transmat_.tolist(),
        "noncontact_id": m.noncontact_id_,
        "contact_magnitude": [None if not np.isfinite(v) else float(v) for v in m.contact_magnitude_],
        "layout": {
            "name": getattr(m, "layout_name_", None),
            "radius": getattr(m, "radius_", None),
            "sensor_names": getattr(m, "sensor_names_", None),
        },
        "scores": m.scores_,
        "converged": m.converged_,
    }


def em_from_dict(cls: Any, d: Any, where: str) -> Any:
    """A fitted ``cls`` (EMSegmenter) from the dict ``d`` of :func:`em_to_dict`, every field checked.

    Raises
    ------
    ModelFormatError
        ``d`` is not a valid :data:`EM_SCHEMA` model (the message begins with ``where``).
    """
    lay = _check_fields(d, where)
    try:
        m = cls(**_params(cls, d, where))
        m._check_params()
        _fill(m, d, lay, where)
    except (KeyError, TypeError, ValueError) as exc:
        if isinstance(exc, ModelFormatError):
            raise
        raise ModelFormatError(
            f"{where}: malformed {EM_SCHEMA} model ({type(exc).__name__}: {shorten(str(exc), 160)})"
        ) from None
    _check_shapes(m, where)
    _check_mixture(m, where)
    return m


def _check_fields(d: Any, where: str) -> dict[str, Any]:
    """Schema, keys and the types of the scalar fields; returns the ``layout`` mapping."""
    if not isinstance(d, dict) or d.get("schema") != EM_SCHEMA:
        got = d.get("schema") if isinstance(d, dict) else type(d).__name__
        raise ModelFormatError(f"{where}: schema {shorten(got)} is not {EM_SCHEMA!r}")
    unknown_keys = sorted(set(d) - set(MODEL_KEYS))
    if unknown_keys:
        raise ModelFormatError(unknown_choice("key(s)", unknown_keys, sorted(MODEL_KEYS), where=where))
    _fields.mapping(d.get("params"), where, "params")
    _fields.mapping(d.get("gmm"), where, "gmm")
    _fields.mapping(d.get("scaler"), where, "scaler")
    _fields.integer(d.get("n_primitives"), where, "n_primitives", minimum=1, maximum=1000)
    _fields.integer(d.get("n_features"), where, "n_features", minimum=1, maximum=10**6)
    _fields.number(d.get("rate"), where, "rate", positive=True)
    _fields.integer(d.get("noncontact_id"), where, "noncontact_id", optional=True)
    lay: dict[str, Any] = _fields.mapping(d.get("layout"), where, "layout", optional=True)
    _fields.text(lay.get("name"), where, "layout.name", optional=True)
    _fields.number(lay.get("radius"), where, "layout.radius", optional=True, positive=True)
    names = lay.get("sensor_names")
    if names is not None and not (isinstance(names, list) and all(isinstance(n, str) for n in names)):
        raise ModelFormatError(f"{where}: layout.sensor_names: expected a list of names or null, got {shorten(names)}")
    if not isinstance(d.get("contact_magnitude"), list):
        raise ModelFormatError(
            f"{where}: contact_magnitude: expected a list, got {shorten(d.get('contact_magnitude'))}"
        )
    return lay


def _params(cls: Any, d: dict[str, Any], where: str) -> dict[str, Any]:
    """The estimator's keywords of a saved model (older files: the defaults they were saved under)."""
    params = dict(d["params"])
    if "features" in d and d["features"] != params.get("features", d["features"]):
        raise ModelFormatError(
            f"{where}: features {shorten(d['features'])} differs from params.features {shorten(params.get('features'))}"
        )
    params.setdefault("temporal", "none")  # models saved before the temporal option had none
    params.setdefault("k_selection", "criterion")  # ... and before change-point K selection
    valid = sorted(cls().get_params())
    unknown = sorted(set(params) - set(valid))
    if unknown:
        raise ModelFormatError(unknown_choice("params", unknown, valid, where=where))
    return params


def _fill(m: Any, d: dict[str, Any], lay: dict[str, Any], where: str) -> None:
    """Set the fitted attributes of ``m`` from the saved arrays and numbers."""
    g = d["gmm"]
    m.covariance_type_ = str(g["covariance_type"])
    if m.covariance_type_ not in ("full", "diag"):
        raise ModelFormatError(f"{where}: gmm.covariance_type must be 'full' or 'diag'")
    m.weights_ = np.asarray(g["weights"], dtype=np.float64)
    m.means_ = np.asarray(g["means"], dtype=np.float64)
    m.covariances_ = np.asarray(g["covariances"], dtype=np.float64)
    m.scaler_center_ = np.asarray(d["scaler"]["center"], dtype=np.float64)
    m.scaler_scale_ = np.asarray(d["scaler"]["scale"], dtype=np.float64)
    m.transmat_ = np.asarray(d["transmat"], dtype=np.float64)
    m.rate_ = float(d["rate"])
    m.n_primitives_, m.n_features_in_ = int(d["n_primitives"]), int(d["n_features"])
    m.noncontact_id_ = None if d.get("noncontact_id") is None else int(d["noncontact_id"])
    m.contact_magnitude_ = np.array([np.inf if v is None else float(v) for v in d["contact_magnitude"]])
    m.layout_name_ = lay.get("name")
    m.radius_ = None if lay.get("radius") is None else float(lay["radius"])
    m.sensor_names_ = lay.get("sensor_names")
    m.scores_ = list(d.get("scores") or [])
    m.converged_ = bool(d.get("converged", True))


def _check_shapes(m: Any, where: str) -> None:
    """Every array has the shape of K primitives in the model's dimensions, and finite values."""
    K, dim = m.n_primitives_, m.n_features_in_
    dm = dim + m._n_temporal(dim)  # model dimensions: the features, then the temporal columns
    cov_shape = (K, dm, dm) if m.covariance_type_ == "full" else (K, dm)
    arrays: tuple[tuple[str, NDArray[np.float64], tuple[int, ...]], ...] = (
        ("gmm.weights", m.weights_, (K,)),
        ("gmm.means", m.means_, (K, dm)),
        ("gmm.covariances", m.covariances_, cov_shape),
        ("scaler.center", m.scaler_center_, (dm,)),
        ("scaler.scale", m.scaler_scale_, (dm,)),
        ("transmat", m.transmat_, (K, K)),
    )
    for name, arr, shape in arrays:
        if arr.shape != shape or not np.all(np.isfinite(arr)):
            raise ModelFormatError(f"{where}: {name} must be finite with shape {shape}, got {arr.shape}")


def _check_mixture(m: Any, where: str) -> None:
    """The numbers of a loaded model make a valid mixture and chain (the message names the field)."""
    K = m.n_primitives_
    w = m.weights_
    if K < 1 or np.any(w < 0) or abs(float(w.sum()) - 1.0) > 1e-6:
        raise ModelFormatError(
            f"{where}: gmm.weights must be {K} non-negative numbers summing to 1, got {shorten(w.tolist())}"
        )
    if np.any(m.scaler_scale_ <= 0):
        raise ModelFormatError(f"{where}: scaler.scale must be positive, got {shorten(m.scaler_scale_.tolist())}")
    A = m.transmat_
    if np.any(A < 0) or np.any(np.abs(A.sum(axis=1) - 1.0) > 1e-6):
        raise ModelFormatError(
            f"{where}: transmat must be a {K} x {K} stochastic matrix (rows of non-negative numbers summing to 1)"
        )
    if not np.isfinite(m.rate_) or m.rate_ <= 0:
        raise ModelFormatError(f"{where}: rate must be a positive number of Hz, got {m.rate_}")
    if m.noncontact_id_ is not None and not 0 <= m.noncontact_id_ < K:
        raise ModelFormatError(f"{where}: noncontact_id {m.noncontact_id_} is not a primitive id (0..{K - 1})")
    for k in range(K):
        if not _is_covariance(m.covariances_[k], m.covariance_type_):
            raise ModelFormatError(
                f"{where}: gmm.covariances[{k}] is not a symmetric positive-definite "
                f"{'diagonal' if m.covariance_type_ == 'diag' else 'matrix'}; a Gaussian needs one"
            )


def _is_covariance(cov: NDArray[np.float64], covariance_type: str) -> bool:
    """A positive diagonal ("diag") or a symmetric positive-definite matrix ("full")."""
    if covariance_type == "diag":
        return bool(np.all(cov > 0))
    if not np.allclose(cov, cov.T, rtol=1e-6, atol=1e-12):
        return False
    try:
        np.linalg.cholesky(cov)
    except np.linalg.LinAlgError:
        return False
    return True
