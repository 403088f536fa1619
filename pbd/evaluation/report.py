"""The evaluation report: ``report.json`` (schema ``pbd.report/2``) and ``report.md`` with figures.

``report.json``::

    {"schema": "pbd.report/2",
     "inputs": {"execution": ..., "demo": ..., "primitives": ..., "robot": ..., "fixture": ..., "method": ...},
     "thresholds": {"force_rms_rel_target": 0.02, "force_rms_rel_steady": 0.02, "cfi_rel_error_max": 0.10,
                    "roundtrip_agreement": 0.9, "wall_time_s": 180.0},
     "summary": {"force_rms_rel_target", "force_rms_abs_target", "force_worst_contact", "force_worst_primitive",
                 "force_rms_rel_cmd_target", "force_rms_rel_steady", "force_rms_abs_steady",
                 "object_creep_speed_m_s", "object_creep_rate_rad_s", "settling_time_max_s",
                 "cfi_rel_error_max", "cfi_rel_error_pads_max", "cfi_rel_error_human_max",
                 "roundtrip_agreement", "same_order", "fallbacks", "nonfinite_torques",
                 "torque_saturation_fraction", "object_drift_m", "object_rotation_rad", "slip_m",
                 "lost_contact_events", "wall_time_s", "execution_wall_time_s", "sim_time_s",
                 "realtime_factor", "interrupted"},
     "checks": {name: bool, ...}, "passed": bool,
     "tracking": {...}, "cfi": {...}, "grasp": {...}, "creep": {...}, "roundtrip": {...}, "figures": [...]}

Non-finite numbers are written as ``null``. ``pbd.report/2`` (this version) added the target
pairs and creep; :func:`load_report` still reads ``pbd.report/1`` (``force_rms_rel_steady`` kept
its meaning: measured vs commanded).
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from pbd._io import atomic_write_bytes, atomic_write_json, check_output_path, read_json, to_jsonable
from pbd.errors import ModelFormatError
from pbd.evaluation.cfi_fidelity import cfi_fidelity
from pbd.evaluation.creep import object_creep
from pbd.evaluation.grasp_health import grasp_health
from pbd.evaluation.markdown import render_markdown
from pbd.evaluation.roundtrip import roundtrip
from pbd.evaluation.tracking import force_tracking

if TYPE_CHECKING:
    from pbd.logs import DemoLog
    from pbd.primitives import PrimitiveSequence
    from pbd.targets import ForceTargets


__all__ = [
    "READABLE_SCHEMAS",
    "REPORT_SCHEMA",
    "THRESHOLDS",
    "evaluate",
    "load_report",
    "render_markdown",
    "write_report",
]

REPORT_SCHEMA = "pbd.report/2"
READABLE_SCHEMAS = ("pbd.report/1", REPORT_SCHEMA)
"""Report versions :func:`load_report` reads."""

THRESHOLDS = {
    "force_rms_rel_target": 0.02,
    "force_rms_rel_steady": 0.02,
    "cfi_rel_error_max": 0.10,
    "roundtrip_agreement": 0.9,
    "wall_time_s": 180.0,
}
"""Done-means thresholds: steady RMS force error measured vs target ≤ 2 % of the target magnitude
(the headline, issue 11) and measured vs commanded ≤ 2 % of the commanded (issue 6), worst over
contacts and primitives; robot CFI within 10 % of the target, round-trip agreement ≥ 0.9 with
the same order, no fallback, no NaN, `pbd run` under 3 minutes."""


def _clean(obj: Any) -> Any:
    """JSON-able copy with non-finite floats as None."""
    obj = to_jsonable(obj)
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_clean(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def _num(x: Any) -> float:
    return float("nan") if x is None else float(x)


def check_same_device(
    exec_log: DemoLog,
    sequence: PrimitiveSequence,
    demo_log: DemoLog | None = None,
    inputs: dict[str, Any] | None = None,
) -> None:
    """Refuse comparing logs of different devices: the execution carries the demo's layout (same sensors).

    Raises
    ------
    LayoutError
        Naming both files (from ``inputs``) and both layouts.
    """
    from pbd.errors import LayoutError, shorten

    names = {k: str((inputs or {}).get(k) or k) for k in ("execution", "demo", "primitives")}
    ref = exec_log.layout
    others = [("demo", demo_log.layout if demo_log is not None else None)]
    others.append(("primitives", getattr(sequence, "layout", None)))
    for key, lay in others:
        if lay is not None and tuple(lay.names) != tuple(ref.names):
            raise LayoutError(
                f"{names[key]}: layout {shorten(lay.name)} ({lay.n_sensors} sensors) is not the layout of the "
                f"execution {names['execution']} ({shorten(ref.name)}, {ref.n_sensors} sensors); evaluate an "
                "execution against the demo and primitives it was made from"
            )


def _targets_of(exec_log: DemoLog, sequence: PrimitiveSequence, targets: ForceTargets | None) -> ForceTargets | None:
    """``targets``, else the ones embedded in ``sequence``, else those the execution recorded (or None)."""
    if targets is not None:
        return targets
    embedded = sequence.targets if sequence.targets is not None else exec_log.meta.get("targets")
    if embedded is None:
        return None
    from pbd.targets import ForceTargets

    return ForceTargets.from_dict(embedded)


def _summary(
    meta: dict[str, Any],
    figures: dict[str, Any],
    rt: dict[str, Any] | None,
    wall_time_s: float | None,
) -> dict[str, Any]:
    """The report's ``summary``: the headline figure of every part (``figures``: tracking, cfi, grasp, creep)."""
    tracking, cfi, grasp, creep = (figures[k] for k in ("tracking", "cfi", "grasp", "creep"))
    exec_wall = _num(meta.get("wall_time_s"))
    worst = (tracking["pairs"].get("measured_vs_target") or {}).get("worst_at") or {}
    return {
        "robot": meta.get("robot"),
        "fixture": meta.get("fixture"),
        "force_rms_rel_target": tracking["force_rms_rel_target"],
        "force_rms_abs_target": tracking["force_rms_abs_target"],
        "force_worst_contact": worst.get("contact"),
        "force_worst_primitive": worst.get("primitive"),
        "force_rms_rel_cmd_target": tracking["force_rms_rel_cmd_target"],
        "force_rms_rel_steady": tracking["force_rms_rel_steady"],
        "force_rms_abs_steady": tracking["force_rms_abs_steady"],
        "object_creep_speed_m_s": creep["speed_m_s"],
        "object_creep_rate_rad_s": creep["rate_rad_s"],
        "settling_time_max_s": tracking["settling_time_max_s"],
        "cfi_rel_error_max": cfi["cfi_rel_error_max"],
        "cfi_rel_error_pads_max": cfi["cfi_rel_error_pads_max"],
        "cfi_rel_error_human_max": cfi["cfi_rel_error_human_max"],
        "cfi_rel_error_pads_normal_max": cfi.get("cfi_rel_error_pads_normal_max", float("nan")),
        "roundtrip_agreement": rt["agreement"] if rt else float("nan"),
        "same_order": bool(rt["same_order"]) if rt else False,
        "fallbacks": grasp["fallbacks"],
        "nonfinite_torques": grasp["nonfinite_torques"],
        "torque_saturation_fraction": grasp["torque_saturation_fraction"],
        "object_drift_m": grasp["object_drift_m"],
        "object_rotation_rad": grasp["object_rotation_rad"],
        "slip_m": grasp["slip_m"],
        "lost_contact_events": grasp["lost_contact_events"],
        "wall_time_s": float(wall_time_s) if wall_time_s is not None else exec_wall,
        "execution_wall_time_s": exec_wall,
        "sim_time_s": _num(meta.get("sim_time_s")),
        "realtime_factor": _num(meta.get("realtime_factor")),
        "interrupted": bool(meta.get("interrupted", False)),
    }


def _checks(summary: dict[str, Any]) -> dict[str, bool]:
    """Pass/fail of every done-means check (:data:`THRESHOLDS`) on a report's ``summary``."""
    checks = {
        "force_rms_rel_target": summary["force_rms_rel_target"] <= THRESHOLDS["force_rms_rel_target"],
        "force_rms_rel_steady": summary["force_rms_rel_steady"] <= THRESHOLDS["force_rms_rel_steady"],
        "cfi_rel_error_max": summary["cfi_rel_error_max"] <= THRESHOLDS["cfi_rel_error_max"],
        "roundtrip_agreement": summary["roundtrip_agreement"] >= THRESHOLDS["roundtrip_agreement"],
        "same_order": summary["same_order"],
        "no_fallback": summary["fallbacks"] == 0,
        "no_nonfinite_torque": summary["nonfinite_torques"] == 0,
        "wall_time_s": summary["wall_time_s"] <= THRESHOLDS["wall_time_s"],
        "complete": not summary["interrupted"],
    }
    return {k: bool(v) for k, v in checks.items()}


def _figure_inputs(
    sequence: PrimitiveSequence, demo_log: DemoLog | None
) -> tuple[dict[str, Any] | None, dict[Any, str]]:
    """What the figures need besides the report: the demo's label strip and the primitives' names."""
    demo_strip = None
    if demo_log is not None:
        demo_strip = {"time": demo_log.time.tolist(), "labels": sequence.frame_labels(demo_log.time).tolist()}
    names: dict[Any, str] = {}
    try:
        from pbd.segmentation.plot import primitive_names

        names = primitive_names(sequence)
    except Exception:  # a sequence without primitives' kinds: the strips say "primitive <id>"
        names = {}
    return demo_strip, names


def evaluate(
    exec_log: DemoLog,
    sequence: PrimitiveSequence,
    *,
    model: Any = None,
    targets: ForceTargets | None = None,
    demo_log: DemoLog | None = None,
    settle_window: float = 0.25,
    band: float = 0.05,
    inputs: dict[str, Any] | None = None,
    wall_time_s: float | None = None,
) -> dict[str, Any]:
    """All evaluation figures of one execution, as the report dict (figures not drawn yet).

    Parameters
    ----------
    exec_log : DemoLog
        Execution log from :func:`pbd.execution.execute`.
    sequence : PrimitiveSequence
        The demo's primitives and segments.
    model : fitted segmenter, optional
        The demo's segmenter (``predict_log``); without it the round trip is skipped.
    targets : ForceTargets, optional
        Default: ``sequence.targets`` if embedded, else the targets the execution recorded
        (``exec_log.meta["targets"]``).
    demo_log : DemoLog, optional
        The demo (its frame times draw the demo strip of the segmentation figure).
    settle_window : float
        Start of each hold left out of the steady windows [s].
    band : float
        Relative band of the settling time (:func:`pbd.evaluation.force_tracking`).
    inputs : dict, optional
        The files and settings the report names (``execution``, ``demo``, ``primitives``, ...).
    wall_time_s : float, optional
        Wall time of the whole pipeline [s]; default the execution's.

    Returns
    -------
    dict
        The report (schema :data:`REPORT_SCHEMA`), with the private keys :func:`write_report` draws from.
    """
    check_same_device(exec_log, sequence, demo_log, inputs)
    targets = _targets_of(exec_log, sequence, targets)
    meta = exec_log.meta
    parts = {
        "tracking": force_tracking(exec_log, settle_window=settle_window, band=band),
        "cfi": cfi_fidelity(exec_log, sequence, targets, settle_window=settle_window),
        "grasp": grasp_health(exec_log, settle_window=settle_window),
        "creep": object_creep(exec_log, settle_window=settle_window),
    }
    rt = roundtrip(exec_log, sequence, model) if model is not None else None
    summary = _summary(meta, parts, rt, wall_time_s)
    checks = _checks(summary)
    demo_strip, names = _figure_inputs(sequence, demo_log)
    return {
        "schema": REPORT_SCHEMA,
        "inputs": dict(inputs or {}),
        "thresholds": dict(THRESHOLDS),
        "summary": summary,
        "checks": checks,
        "passed": bool(all(checks.values())),
        **parts,
        "roundtrip": rt,
        "execution": {
            "time_scale": meta.get("time_scale"),
            "control_rate": meta.get("control_rate"),
            "schedule": meta.get("schedule"),
        },
        "_demo_strip": demo_strip,
        "_primitive_names": names,
    }


def write_report(
    report: dict[str, Any],
    out_dir: str | os.PathLike[str],
    *,
    exec_log: DemoLog | None = None,
    overwrite: bool = False,
    figures: bool = True,
    extra_figures: dict[str, str] | None = None,
    wall_clock_start: float | None = None,
) -> dict[str, Path]:
    """Write ``report.json``, ``report.md`` and the PNG figures into ``out_dir``.

    ``wall_clock_start`` (a ``time.perf_counter()`` value): when given, ``summary.wall_time_s`` is
    set to the time elapsed since then once the figures are drawn (the whole run, figures
    included) and its check re-evaluated.

    Returns the paths written (``report_json``, ``report_md``, figure names).
    """
    import time

    from pbd.evaluation import plots

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    json_path = check_output_path(out / "report.json", overwrite=overwrite)
    md_path = check_output_path(out / "report.md", overwrite=overwrite)
    written: dict[str, Path] = {}
    names: dict[str, str] = dict(extra_figures or {})
    demo_strip = report.pop("_demo_strip", None)
    primitive_names = report.pop("_primitive_names", None) or {}
    if figures:
        if exec_log is not None:
            written["force_tracking"] = plots.plot_force_tracking(
                exec_log, out / "force_tracking.png", overwrite=overwrite, tracking=report.get("tracking")
            )
            names["force_tracking"] = "force_tracking.png"
        if report["cfi"]["per_primitive"]:
            written["cfi"] = plots.plot_cfi_comparison(report["cfi"], out / "cfi.png", overwrite=overwrite)
            names["cfi"] = "cfi.png"
        rt = report.get("roundtrip")
        if rt:
            d_t = np.asarray(demo_strip["time"] if demo_strip else rt["demo_time"])
            d_l = np.asarray(demo_strip["labels"] if demo_strip else rt["reference"])
            written["segmentation"] = plots.plot_segmentation_strips(
                d_t,
                d_l,
                np.asarray(rt["demo_time"]),
                np.asarray(rt["predicted"]),
                out / "segmentation.png",
                overwrite=overwrite,
                agreement=rt["agreement"],
                names=primitive_names,
            )
            names["segmentation"] = "segmentation.png"
    report["figures"] = sorted(names.values())
    if wall_clock_start is not None:
        report["summary"]["wall_time_s"] = time.perf_counter() - wall_clock_start
        report["checks"]["wall_time_s"] = report["summary"]["wall_time_s"] <= report["thresholds"]["wall_time_s"]
        report["passed"] = bool(all(report["checks"].values()))
    atomic_write_json(json_path, _clean(report), overwrite=overwrite)
    atomic_write_bytes(md_path, render_markdown(report, names).encode("utf-8"), overwrite=overwrite)
    written["report_json"] = json_path
    written["report_md"] = md_path
    return written


def load_report(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Read a report.json (``pbd.report/1`` or ``/2``; checks the schema)."""
    p = Path(path)
    d = read_json(p, f"an evaluation report ({REPORT_SCHEMA}) written by `pbd evaluate`")
    if not isinstance(d, dict) or d.get("schema") not in READABLE_SCHEMAS:
        raise ModelFormatError(
            f"{p}: field 'schema' is {d.get('schema') if isinstance(d, dict) else None!r}; "
            f"readable report versions are {list(READABLE_SCHEMAS)}"
        )
    return d
