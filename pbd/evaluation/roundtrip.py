"""Round trip: segment the robot's execution with the segmenter fitted on the demo, compare with the demo.

The execution log has the demo's layout and rate, so the demo's fitted model labels it directly
(``model.predict_log(exec_log)``). Its frames are mapped back to demo time with the schedule
(``t_demo = demo_start + t_exec / time_scale``) and compared with the demo's primitive sequence
at those times (:meth:`PrimitiveSequence.frame_labels`):

* **frame agreement**: fraction of execution frames whose predicted primitive equals the demo's;
* **same order**: the run-length-compressed primitive order of the prediction equals the demo's
  segment order exactly.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from pbd.errors import SegmentationError

if TYPE_CHECKING:
    from pbd.logs import DemoLog
    from pbd.primitives import PrimitiveSequence


__all__ = ["compress_runs", "roundtrip", "roundtrip_labels"]


def compress_runs(labels: NDArray[np.int64] | list[int]) -> list[int]:
    """Run-length compressed sequence: [0, 0, 1, 1, 0] -> [0, 1, 0]."""
    a = np.asarray(labels)
    if a.size == 0:
        return []
    keep = np.concatenate(([True], a[1:] != a[:-1]))
    return [int(v) for v in a[keep]]


def roundtrip_labels(exec_log: DemoLog, sequence: PrimitiveSequence) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Demo times (T,) [s] of the execution frames and the demo's primitive (T,) at them."""
    sched = exec_log.meta.get("schedule") or {}
    demo_start = float(sched.get("demo_start", sequence.segments[0].start if sequence.segments else 0.0))
    scale = float(sched.get("time_scale", exec_log.meta.get("time_scale", 1.0)) or 1.0)
    t_demo = demo_start + exec_log.time / scale
    return t_demo, sequence.frame_labels(t_demo)


def roundtrip(
    exec_log: DemoLog, sequence: PrimitiveSequence, model: Any, *, predicted: NDArray[np.int64] | None = None
) -> dict[str, Any]:
    """Round-trip figures.

    Parameters
    ----------
    exec_log : DemoLog
        Execution log (pad readings at the demo's rate, schedule in meta).
    sequence : PrimitiveSequence
        The demo's sequence.
    model : fitted segmenter with ``predict_log(log) -> (T,) int``
    predicted : ndarray (T,), optional
        Labels already predicted (skips ``model.predict_log``).

    Returns
    -------
    dict
        ``agreement`` (fraction), ``same_order`` (bool), ``order_demo``, ``order_execution``,
        ``n_frames``, per-primitive ``recall`` (fraction of the demo's frames of that primitive
        labelled so in the execution), ``predicted`` (list, for the report's strips).
    """
    if predicted is None:
        try:
            predicted = np.asarray(model.predict_log(exec_log), dtype=np.int64)
        except AttributeError as exc:
            raise SegmentationError(
                f"the segmentation model {type(model).__name__} has no predict_log(log); fit it on the demo first"
            ) from exc
    pred = np.asarray(predicted, dtype=np.int64)
    if pred.shape != exec_log.time.shape:
        raise SegmentationError(
            f"predicted labels have shape {pred.shape}, the execution log has {exec_log.time.shape[0]} frames"
        )
    t_demo, ref = roundtrip_labels(exec_log, sequence)
    agree = pred == ref
    recall = {}
    for pid in np.unique(ref):
        mk = ref == pid
        recall[str(int(pid))] = float(np.mean(agree[mk]))
    order_demo = compress_runs(sequence.order)
    order_exec = compress_runs(pred)
    return {
        "agreement": float(np.mean(agree)) if agree.size else float("nan"),
        "same_order": order_demo == order_exec,
        "order_demo": order_demo,
        "order_execution": order_exec,
        "n_frames": int(pred.size),
        "recall": recall,
        "predicted": pred.tolist(),
        "reference": ref.tolist(),
        "demo_time": t_demo.tolist(),
    }
