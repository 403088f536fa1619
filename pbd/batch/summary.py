"""Summary table across items (``summary.csv``) and aggregate figures per robot and method."""

from __future__ import annotations

import csv
import math
import os
from collections import defaultdict
from pathlib import Path
from typing import Any

from pbd._io import atomic_path
from pbd.batch.spec import BatchSpec
from pbd.batch.store import ItemResult, read_status, report_status

__all__ = ["HEADLINE", "TIMING_COLUMNS", "aggregate", "summary_rows", "write_summary"]

HEADLINE = (
    "force_rms_rel_target",
    "force_rms_rel_cmd_target",
    "force_rms_rel_steady",
    "cfi_rel_error_max",
    "roundtrip_agreement",
    "same_order",
    "fallbacks",
    "nonfinite_torques",
    "wall_time_s",
    "realtime_factor",
    "object_creep_speed_m_s",
    "object_creep_rate_rad_s",
)
"""Figures copied from each item's report summary."""
TIMING_COLUMNS = ("wall_time_s", "realtime_factor", "item_wall_time_s")
"""Columns that are measurements of this machine's speed: they differ between runs and engines."""


def summary_rows(spec: BatchSpec, out_dir: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """One row per item that has a recorded result, in spec order."""
    rows = []
    params = spec.param_columns
    for it in spec.items:
        rec: ItemResult | None = read_status(out_dir, it.item)
        if rec is None:
            continue
        summ = rec.get("summary") or {}
        row: dict[str, Any] = {"item": it.item, "status": rec.get("status", "failed"), "error": rec.get("error", "")}
        row["input"] = os.path.relpath(it.input, spec.path.parent) if spec.path else it.input
        flat = it.flat_params()
        for p in params:
            row[p] = flat.get(p, "")
        for h in HEADLINE:
            row[h] = summ.get(h, "")
        row["report_status"] = (rec.get("report_status") or report_status(summ)) if rec.get("status") == "done" else ""
        row["item_wall_time_s"] = rec.get("wall_time_s", "")
        rows.append(row)
    return rows


def _num(v: Any) -> float | None:
    if isinstance(v, bool):
        return float(v)
    if isinstance(v, int | float) and math.isfinite(v):
        return float(v)
    return None


def aggregate(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per (robot, method): counts, mean and worst force error, mean round-trip agreement, share same order."""
    groups: dict[tuple[str, str], list[dict[str, Any]]] = defaultdict(list)
    for r in rows:
        groups[(str(r.get("robot", "")), str(r.get("method", "")))].append(r)
    out = []
    for (robot, method), rs in sorted(groups.items()):
        done = [r for r in rs if r["status"] == "done"]

        def vals(key: str, rows_: list[dict[str, Any]] = done) -> list[float]:
            return [v for v in (_num(r.get(key)) for r in rows_) if v is not None]

        fr, ag, cf, so = (
            vals("force_rms_rel_steady"),
            vals("roundtrip_agreement"),
            vals("cfi_rel_error_max"),
            vals("same_order"),
        )
        ft = vals("force_rms_rel_target")
        passed = [r for r in done if r.get("report_status") == "PASS"]
        out.append(
            {
                "robot": robot,
                "method": method,
                "items": len(rs),
                "done": len(done),
                "failed": len(rs) - len(done),
                "passed": len(passed),
                "force_rms_rel_target_mean": sum(ft) / len(ft) if ft else "",
                "force_rms_rel_target_max": max(ft) if ft else "",
                "force_rms_rel_steady_mean": sum(fr) / len(fr) if fr else "",
                "force_rms_rel_steady_max": max(fr) if fr else "",
                "cfi_rel_error_max_mean": sum(cf) / len(cf) if cf else "",
                "roundtrip_agreement_mean": sum(ag) / len(ag) if ag else "",
                "same_order_share": sum(so) / len(so) if so else "",
            }
        )
    return out


def _write_csv(path: Path, rows: list[dict[str, Any]], columns: list[str]) -> None:
    with atomic_path(path, overwrite=True) as tmp, tmp.open("w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=columns, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if r.get(k) is None else r.get(k)) for k in columns})


def write_summary(
    spec: BatchSpec, out_dir: str | os.PathLike[str]
) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """Write ``summary.csv`` and ``aggregate.csv`` into ``out_dir``; return both tables."""
    rows = summary_rows(spec, out_dir)
    cols = ["item", "status", "error", "input", *spec.param_columns, *HEADLINE, "report_status", "item_wall_time_s"]
    _write_csv(Path(out_dir) / "summary.csv", rows, cols)
    agg = aggregate(rows)
    agg_cols = list(agg[0]) if agg else ["robot", "method", "items", "done", "failed"]
    _write_csv(Path(out_dir) / "aggregate.csv", agg, agg_cols)
    return rows, agg
