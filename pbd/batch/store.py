"""The batch's result folder: one sub-folder per item, written atomically.

Layout of ``DIR``::

    DIR/items/<item>/            everything the pipeline wrote for the item, plus
    DIR/items/<item>/status.json {"schema": "pbd.batch-item/1", "item", "status": "done"|"failed",
                                  "error", "input", "params", "summary", "report_status": "PASS"|"FAIL",
                                  "wall_time_s", ...}

Every path in ``status.json`` and in the item's ``report.json`` / ``report.md`` names the final
folder ``DIR/items/<item>/...``, not the temporary one the run wrote into.
    DIR/items/.<item>.tmp-*      a run in progress (never counted; removed on the next run)
    DIR/summary.csv              one row per item (written at the end, and on Ctrl-C)
    DIR/aggregate.csv            headline figures per robot and method

An item folder appears only by renaming a complete temporary folder, so a crash, a Ctrl-C or
a killed worker never leaves a half-written result that counts.
"""

from __future__ import annotations

import importlib
import json
import os
import shutil
import time
import traceback
import uuid
from collections.abc import Callable
from pathlib import Path
from typing import Any

from pbd._io import to_jsonable
from pbd.batch.spec import BatchItem
from pbd.errors import ConfigError, PbdError

__all__ = [
    "ITEM_SCHEMA",
    "ItemResult",
    "clean_partial",
    "item_dir",
    "read_status",
    "report_status",
    "resolve_runner",
    "retarget_paths",
    "run_item",
]

ITEM_SCHEMA = "pbd.batch-item/1"
ItemResult = dict[str, Any]


def item_dir(out_dir: str | os.PathLike[str], item: str) -> Path:
    """The result folder of ``item``: ``OUT/items/<item>``."""
    return Path(out_dir) / "items" / item


def read_status(out_dir: str | os.PathLike[str], item: str) -> ItemResult | None:
    """The recorded result of ``item``, or None if it has none (never run, or only half-written)."""
    path = item_dir(out_dir, item) / "status.json"
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError):
        return None


def clean_partial(out_dir: str | os.PathLike[str]) -> int:
    """Remove temporary folders of runs that never finished; returns how many."""
    root = Path(out_dir) / "items"
    n = 0
    if root.is_dir():
        for p in root.glob(".*.tmp-*"):
            shutil.rmtree(p, ignore_errors=True)
            n += 1
    return n


def resolve_runner(spec: str) -> Callable[..., dict[str, Any]]:
    """'module:function' -> the callable."""
    mod_name, _, fn_name = spec.partition(":")
    try:
        fn = getattr(importlib.import_module(mod_name), fn_name)
    except (ImportError, AttributeError) as exc:
        raise ConfigError(f"runner {spec!r} cannot be imported ({exc})") from None
    if not callable(fn):
        raise ConfigError(f"runner {spec!r} is not callable")
    return fn


def retarget_paths(obj: Any, old: str, new: str) -> Any:
    """Copy of a JSON-able ``obj`` with every string that is ``old`` or starts with ``old/`` moved to ``new``."""
    if isinstance(obj, dict):
        return {k: retarget_paths(v, old, new) for k, v in obj.items()}
    if isinstance(obj, list):
        return [retarget_paths(v, old, new) for v in obj]
    if isinstance(obj, str) and (obj == old or obj.startswith(old + os.sep)):
        return new + obj[len(old) :]
    return obj


def _point_reports_at(folder: Path, old: str, new: str) -> None:
    """Make the reports a run wrote in ``folder`` (still the temporary one) name ``new`` instead of ``old``."""
    for path in folder.rglob("report.json"):
        try:
            d = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, json.JSONDecodeError):
            continue
        path.write_text(json.dumps(retarget_paths(d, old, new), indent=2, allow_nan=False), encoding="utf-8")
    for path in folder.rglob("report.md"):
        try:
            text = path.read_text(encoding="utf-8")
        except OSError:
            continue
        path.write_text(text.replace(old + os.sep, new + os.sep), encoding="utf-8")


def report_status(summary: dict[str, Any]) -> str:
    """``"PASS"`` / ``"FAIL"`` of a pipeline summary (its ``passed``), ``""`` if it has none."""
    passed = summary.get("passed") if isinstance(summary, dict) else None
    if isinstance(passed, bool):
        return "PASS" if passed else "FAIL"
    status = str(summary.get("status", "")).upper() if isinstance(summary, dict) else ""
    return status if status in ("PASS", "FAIL") else ""


def _pipeline_kwargs(item: BatchItem) -> dict[str, Any]:
    kw = {k: v for k, v in item.params.items() if k != "controller"}
    if item.params.get("controller"):
        kw["controller_params"] = dict(item.params["controller"])
    return kw


def run_item(item: BatchItem, out_dir: str, runner: str = "pbd.pipeline:run_pipeline") -> ItemResult:
    """Run one item into a temporary folder, then rename it onto ``DIR/items/<item>``.

    Never raises for a failing pipeline: the error is recorded (``status = "failed"``) and returned.
    """
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")
    final = item_dir(out_dir, item.item)
    tmp = final.parent / f".{item.item}.tmp-{os.getpid()}-{uuid.uuid4().hex[:8]}"
    tmp.mkdir(parents=True)
    t0 = time.perf_counter()
    record: ItemResult = {
        "schema": ITEM_SCHEMA,
        "item": item.item,
        "input": item.input,
        "params": item.flat_params(),
        "seed": item.seed,
        "pid": os.getpid(),
    }
    try:
        fn = resolve_runner(runner)
        summary = fn(item.input, out_dir=tmp / "run", seed=item.seed, progress=False, **_pipeline_kwargs(item))
        # the run wrote into the temporary folder: its record and reports name the final one
        summary = retarget_paths(to_jsonable(summary or {}), str(tmp), str(final))
        _point_reports_at(tmp, str(tmp), str(final))
        record.update(status="done", error="", summary=summary, report_status=report_status(summary))
    except Exception as exc:  # recorded, the batch goes on
        msg = str(exc) if isinstance(exc, PbdError) else f"{type(exc).__name__}: {exc}"
        record.update(status="failed", error=msg.splitlines()[0] if msg else type(exc).__name__, summary={})
        if not isinstance(exc, PbdError):
            (tmp / "traceback.txt").write_text(traceback.format_exc(), encoding="utf-8")
    record["wall_time_s"] = time.perf_counter() - t0
    (tmp / "status.json").write_text(json.dumps(to_jsonable(record), indent=2, allow_nan=True), encoding="utf-8")
    if final.exists():  # a failed record from an earlier run being retried
        trash = final.parent / f".{item.item}.tmp-old-{uuid.uuid4().hex[:8]}"
        os.replace(final, trash)
        shutil.rmtree(trash, ignore_errors=True)
    os.replace(tmp, final)
    return record
