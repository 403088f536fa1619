"""Per-frame labels of a log as state lanes: the ground truth and a primitive sequence.

``labels/ground_truth``: the log's own labels (e.g. the task phase the synthetic demonstrator
or an annotator gave each frame). ``labels/primitives``: with a primitive sequence
(``pbd segment`` / ``pbd run``'s ``primitives.json``), the primitive of each frame
(:meth:`pbd.primitives.PrimitiveSequence.frame_labels`), named by :func:`primitive_names`.
"""

from __future__ import annotations

from typing import Any

from pbd.logs import DemoLog
from pbd.primitives import PrimitiveSequence
from pbd.viz.states import log_state_changes

__all__ = ["log_labels", "primitive_names"]


def primitive_names(sequence: PrimitiveSequence | None) -> dict[int, str]:
    """Display name of each primitive id: ``"P<id> <kind>"`` plus ``" (<label>)"`` when it has a label."""
    if sequence is None:
        return {}
    out = {}
    for p in sequence.primitives:
        out[int(p.id)] = f"P{p.id} {p.kind}" + (f" ({p.label})" if p.label else "")
    return out


def log_labels(rec: Any, rr: Any, log: DemoLog, sequence: PrimitiveSequence | None) -> dict[str, int]:
    """Log the ground-truth labels and the primitive of each frame; return the number of changes of each."""
    done: dict[str, int] = {}
    if log.labels is not None:
        done["ground_truth"] = log_state_changes(rec, rr, "labels/ground_truth", log.time, log.labels, None)
    if sequence is not None:
        ids = sequence.frame_labels(log.time)
        done["primitives"] = log_state_changes(rec, rr, "labels/primitives", log.time, ids, primitive_names(sequence))
    return done
