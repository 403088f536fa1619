"""One call from a log to a primitive sequence, and loading any saved segmentation model.

``segment(log, method=..., k=..., smoothing=..., model=...)`` fits an :class:`EMSegmenter`
(method "cfi" or "raw") or applies a saved/fitted model (any method; "tactile" needs one: a
:class:`pbd.segmentation.tactile.TactilePrimitiveClassifier` trained with ``pbd train-tactile``).
"""

from __future__ import annotations

import copy
import numbers
import os
from pathlib import Path
from typing import Any

import numpy as np

from pbd._io import read_json
from pbd.errors import LayoutError, ModelFormatError, SegmentationError, unknown_choice
from pbd.primitives import PrimitiveSequence
from pbd.segmentation.em import EM_SCHEMA, EMSegmenter

__all__ = ["METHODS", "MODEL_SCHEMAS", "load_model", "segment"]

METHODS = ("cfi", "raw", "tactile")
SMOOTHINGS = ("hmm", "none")
TACTILE_SCHEMA = "pbd.tactile-classifier/1"
MODEL_SCHEMAS = (EM_SCHEMA, TACTILE_SCHEMA)


def load_model(path: str | os.PathLike[str]) -> Any:
    """Load a fitted segmentation model from JSON, dispatching on its ``schema`` string.

    ``pbd.em-segmenter/1`` -> :class:`EMSegmenter`; ``pbd.tactile-classifier/1`` ->
    :class:`pbd.segmentation.tactile.TactilePrimitiveClassifier`.
    """
    p = Path(path)
    d = read_json(
        p,
        f"a segmentation model (schema one of {list(MODEL_SCHEMAS)}), written by `pbd segment --save-model` or "
        "`pbd train-tactile`",
    )
    schema = d.get("schema") if isinstance(d, dict) else None
    if schema == EM_SCHEMA:
        return EMSegmenter.from_dict(d, where=str(p))
    if schema == TACTILE_SCHEMA:
        from pbd.segmentation.tactile import TactilePrimitiveClassifier

        return TactilePrimitiveClassifier.load(p)
    raise ModelFormatError(
        f"{unknown_choice('schema', schema, MODEL_SCHEMAS, where=str(p))} (not a segmentation model)"
    )


def _model_method(model: Any) -> str:
    from pbd.segmentation.tactile import TactilePrimitiveClassifier

    if isinstance(model, EMSegmenter):
        return model.features
    if isinstance(model, TactilePrimitiveClassifier):
        return "tactile"
    raise SegmentationError(
        f"model must be a model file path or a fitted EMSegmenter / TactilePrimitiveClassifier, "
        f"got {type(model).__name__}"
    )


def segment(
    log: Any,
    *,
    method: str = "cfi",
    k: int | str = 2,
    smoothing: str | None = None,
    model: Any = None,
    random_state: int | None = 0,
    source: str | None = None,
    **em_params: Any,
) -> tuple[PrimitiveSequence, Any]:
    """Segment ``log`` into primitives.

    Parameters
    ----------
    log : DemoLog
    method : {"cfi", "raw", "tactile"}
        EM on the contact force index, EM on raw pad forces (paper's Fig. 10 baseline), or the
        tactile classifier (needs ``model``).
    k : int or "auto"
        Number of primitives for a new EM fit.
    smoothing : {"hmm", "none"} or None
        Sticky-HMM decoding or per-frame / per-window labels. None: "hmm" for a new EM fit, the
        model's own setting for a given model. Given with a model (EM or tactile), it overrides
        the model's stored setting (the model is copied, the caller's object is not changed).
    model : str, path, EMSegmenter or TactilePrimitiveClassifier, optional
        Apply this fitted model instead of fitting (``--model``).
    random_state : int
        Seed of the EM fit.
    em_params
        Further :class:`EMSegmenter` keywords (``scaling``, ``mean_dwell``, ...).

    Returns
    -------
    (PrimitiveSequence, model)
    """
    if method not in METHODS:
        raise SegmentationError(unknown_choice("method", method, METHODS))
    if smoothing is not None and smoothing not in SMOOTHINGS:
        raise SegmentationError(unknown_choice("smoothing", smoothing, SMOOTHINGS))
    if random_state is not None and not (
        isinstance(random_state, numbers.Integral) and not isinstance(random_state, bool) and 0 <= random_state < 2**32
    ):
        raise SegmentationError(f"random_state (--seed) must be an integer in [0, 2**32 - 1], got {random_state!r}")
    try:
        return _segment(log, method, k, smoothing, model, random_state, source, em_params)
    except (SegmentationError, LayoutError) as exc:
        # name the log (the CLI passes its path as ``source``) unless the message already does
        if source is None or str(exc).startswith(str(source)):
            raise
        raise type(exc)(f"{source}: {exc}") from None


_MAX_READING = 1e100
"""Largest |reading| segmentation accepts: the CFI's second moments square sums of readings,
which overflow float64 (~1.8e308) long before any physical force is reached."""


def _check_magnitudes(log: Any) -> None:
    R = np.asarray(log.readings)
    if R.size == 0:
        return
    hi = float(np.max(np.abs(R)))
    if hi >= _MAX_READING:
        t, j = np.unravel_index(int(np.argmax(np.abs(R))), R.shape)
        raise SegmentationError(
            f"frame {t}, sensor {log.layout.names[j]!r}: reading {R[t, j]:g} {log.layout.reading_units} is too large "
            f"to compute forces with (|reading| must be < {_MAX_READING:g}); check the units of the recording"
        )


def _segment(
    log: Any,
    method: str,
    k: int | str,
    smoothing: str | None,
    model: Any,
    random_state: int | None,
    source: str | None,
    em_params: dict[str, Any],
) -> tuple[PrimitiveSequence, Any]:
    if isinstance(model, str | os.PathLike):
        model = load_model(model)
    _check_magnitudes(log)
    if model is None:
        if method == "tactile":
            raise SegmentationError(
                "method 'tactile' needs a trained classifier: pbd train-tactile TRAIN.h5 -o model.json, "
                "then --model model.json"
            )
        model = EMSegmenter(
            n_primitives=k,
            features=method,
            smoothing="hmm" if smoothing is None else smoothing,
            random_state=random_state,
            **em_params,
        )
        X = model.log_features(log)
        model.fit_log(log, X=X)
        seq = model.sequence(log, model.labels_, source=source, cfi=X if method == "cfi" else None)
    else:
        got = _model_method(model)
        if (method == "tactile" and got != "tactile") or (method != "tactile" and got == "tactile"):
            raise SegmentationError(f"--method {method} does not match the model given (a {got!r} model)")
        if smoothing is not None and smoothing != model.smoothing:
            model = copy.copy(model)  # shallow: fitted arrays shared, the caller's model unchanged
            model.smoothing = smoothing
        seq = model.sequence(log, source=source)
    if source is not None:
        seq.source = source
    return seq, model
