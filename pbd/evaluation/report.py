"""The evaluation report: ``report.json`` (schema ``pbd.report/1``) and ``report.md`` with figures.

``report.json``::

    {"schema": "pbd.report/1",
     "inputs": {"execution": ..., "demo": ..., "primitives": ..., "robot": ..., "fixture": ..., "method": ...},
     "thresholds": {"force_rms_rel_steady": 0.02, "cfi_rel_error_max": 0.10, "roundtrip_agreement": 0.9,
                    "wall_time_s": 180.0},
     "summary": {"force_rms_rel_steady", "force_rms_abs_steady", "settling_time_max_s",
                 "cfi_rel_error_max", "cfi_rel_error_pads_max", "cfi_rel_error_human_max",
                 "roundtrip_agreement", "same_order", "fallbacks", "nonfinite_torques",
                 "torque_saturation_fraction", "object_drift_m", "object_rotation_rad", "slip_m",
                 "lost_contact_events", "wall_time_s", "execution_wall_time_s", "sim_time_s",
                 "realtime_factor", "interrupted"},
     "checks": {name: bool, ...}, "passed": bool,
     "tracking": {...}, "cfi": {...}, "grasp": {...}, "roundtrip": {...}, "figures": [...]}

Non-finite numbers are written as ``null``.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from pbd._io import atomic_write_bytes, atomic_write_json, check_output_path, read_json, to_jsonable
from pbd.errors import ModelFormatError
from pbd.evaluation.cfi_fidelity import cfi_fidelity
from pbd.evaluation.grasp_health import grasp_health
from pbd.evaluation.grasp_plan import plan_markdown, plan_summary
from pbd.evaluation.roundtrip import roundtrip
from pbd.evaluation.tracking import force_tracking

__all__ = ["REPORT_SCHEMA", "THRESHOLDS", "evaluate", "load_report", "render_markdown", "write_report"]

REPORT_SCHEMA = "pbd.report/1"

THRESHOLDS = {
    "force_rms_rel_steady": 0.02,
    "cfi_rel_error_max": 0.10,
    "roundtrip_agreement": 0.9,
    "wall_time_s": 180.0,
}
"""Done-means thresholds (issue 6): steady RMS force error ≤ 2 % of the commanded magnitude, robot
CFI within 10 % of the target, round-trip agreement ≥ 0.9 with the same order, no fallback, no
NaN, `pbd run` under 3 minutes."""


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


def evaluate(
    exec_log: Any,
    sequence: Any,
    *,
    model: Any = None,
    targets: Any = None,
    demo_log: Any = None,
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
    wall_time_s : float, optional
        Wall time of the whole pipeline [s]; default the execution's.
    """
    if targets is None:
        embedded = sequence.targets if sequence.targets is not None else exec_log.meta.get("targets")
        if embedded is not None:
            from pbd.targets import ForceTargets

            targets = ForceTargets.from_dict(embedded)
    meta = exec_log.meta
    tracking = force_tracking(exec_log, settle_window=settle_window, band=band)
    cfi = cfi_fidelity(exec_log, sequence, targets, settle_window=settle_window)
    grasp = grasp_health(exec_log, settle_window=settle_window)
    rt = roundtrip(exec_log, sequence, model) if model is not None else None
    exec_wall = _num(meta.get("wall_time_s"))
    summary = {
        "robot": meta.get("robot"),
        "fixture": meta.get("fixture"),
        "force_rms_rel_steady": tracking["force_rms_rel_steady"],
        "force_rms_abs_steady": tracking["force_rms_abs_steady"],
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
    checks = {
        "force_rms_rel_steady": summary["force_rms_rel_steady"] <= THRESHOLDS["force_rms_rel_steady"],
        "cfi_rel_error_max": summary["cfi_rel_error_max"] <= THRESHOLDS["cfi_rel_error_max"],
        "roundtrip_agreement": summary["roundtrip_agreement"] >= THRESHOLDS["roundtrip_agreement"],
        "same_order": summary["same_order"],
        "no_fallback": summary["fallbacks"] == 0,
        "no_nonfinite_torque": summary["nonfinite_torques"] == 0,
        "wall_time_s": summary["wall_time_s"] <= THRESHOLDS["wall_time_s"],
        "complete": not summary["interrupted"],
    }
    demo_strip = None
    if demo_log is not None:
        demo_strip = {"time": demo_log.time.tolist(), "labels": sequence.frame_labels(demo_log.time).tolist()}
    return {
        "schema": REPORT_SCHEMA,
        "inputs": dict(inputs or {}),
        "thresholds": dict(THRESHOLDS),
        "summary": summary,
        "checks": {k: bool(v) for k, v in checks.items()},
        "passed": bool(all(checks.values())),
        "tracking": tracking,
        "cfi": cfi,
        "grasp": grasp,
        "roundtrip": rt,
        "execution": {
            "time_scale": meta.get("time_scale"),
            "control_rate": meta.get("control_rate"),
            "schedule": meta.get("schedule"),
        },
        "plan": plan_summary(targets),
        "_demo_strip": demo_strip,
    }


def _fmt(x: Any, spec: str = ".3g", pct: bool = False) -> str:
    if x is None:
        return "—"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, int | float) and not math.isfinite(float(x)):
        return "—"
    if pct:
        return f"{100 * float(x):.2f} %"
    return format(x, spec) if isinstance(x, int | float) else str(x)


def render_markdown(report: dict[str, Any], figures: dict[str, str]) -> str:
    """The human-readable report (Markdown) of a report dict and its figure file names."""
    s = report["summary"]
    c = report["checks"]
    th = report["thresholds"]
    inp = report.get("inputs", {})
    ok = lambda key: "✅" if c.get(key) else "❌"  # noqa: E731
    lines = [
        f"# Execution report — {s.get('robot')} ({s.get('fixture')} object)",
        "",
        f"Demo: `{inp.get('demo', '?')}` · primitives: `{inp.get('primitives', '?')}` · execution: "
        f"`{inp.get('execution', '?')}` · method: {inp.get('method', '?')}",
        "",
        f"**Overall: {'PASS' if report['passed'] else 'FAIL'}**",
        "",
        "| figure | value | threshold | |",
        "|---|---|---|---|",
        f"| steady-state RMS force error (worst tip × primitive) | {_fmt(s['force_rms_rel_steady'], pct=True)} "
        f"(worst absolute {_fmt(s['force_rms_abs_steady'])} N) | ≤ {100 * th['force_rms_rel_steady']:.0f} % | "
        f"{ok('force_rms_rel_steady')} |",
        f"| robot CFI (fingertips) vs target, worst primitive | {_fmt(s['cfi_rel_error_max'], pct=True)} | "
        f"≤ {100 * th['cfi_rel_error_max']:.0f} % | {ok('cfi_rel_error_max')} |",
        f"| robot CFI (pads) vs target, worst primitive | {_fmt(s['cfi_rel_error_pads_max'], pct=True)} | | |",
        "| robot CFI (pads) vs the targets' normal components | "
        f"{_fmt(s.get('cfi_rel_error_pads_normal_max'), pct=True)} | | |",
        f"| robot CFI (fingertips) vs human, worst primitive | {_fmt(s['cfi_rel_error_human_max'], pct=True)} | | |",
        f"| round-trip frame agreement | {_fmt(s['roundtrip_agreement'], pct=True)} | "
        f"≥ {100 * th['roundtrip_agreement']:.0f} % | {ok('roundtrip_agreement')} |",
        f"| same primitive order | {_fmt(s['same_order'])} | yes | {ok('same_order')} |",
        f"| QP fallbacks | {s['fallbacks']} | 0 | {ok('no_fallback')} |",
        f"| non-finite torques | {s['nonfinite_torques']} | 0 | {ok('no_nonfinite_torque')} |",
        f"| wall time | {_fmt(s['wall_time_s'], '.1f')} s | ≤ {th['wall_time_s']:.0f} s | {ok('wall_time_s')} |",
        f"| real-time factor (execution) | {_fmt(s['realtime_factor'], '.2f')} | | |",
        f"| settling time after transitions (max) | {_fmt(s['settling_time_max_s'], '.3f')} s | | |",
        f"| torque saturation (share of steps) | {_fmt(s['torque_saturation_fraction'], pct=True)} | | |",
        f"| object drift / rotation during holds | {_fmt(s['object_drift_m'] and 1e3 * s['object_drift_m'], '.2f')} mm"
        f" / {_fmt(s['object_rotation_rad'] and np.degrees(s['object_rotation_rad']), '.2f')}° | | |",
        f"| contact slip during holds (max) | {_fmt(s['slip_m'] and 1e3 * s['slip_m'], '.2f')} mm | | |",
        f"| lost contacts during holds (events) | {s['lost_contact_events']} | | |",
        "",
    ]
    if s.get("interrupted"):
        lines += ["> The execution was interrupted (Ctrl-C): figures cover the recorded part only.", ""]
    if "force_tracking" in figures:
        lines += ["## Force tracking", "", f"![force tracking]({figures['force_tracking']})", ""]
    lines += [
        "### Steady state per primitive",
        "",
        "| primitive | fingertip | RMS [N] | max [N] | RMS rel | cmd RMS [N] |",
        "|---|---|---|---|---|---|",
    ]
    for pid, p in report["tracking"]["steady"].items():
        for tip, st in p["fingertips"].items():
            lines.append(
                f"| {pid} | {tip} | {_fmt(st.get('rms_abs'))} | {_fmt(st.get('max_abs'))} | "
                f"{_fmt(st.get('rms_rel'), pct=True)} | {_fmt(st.get('cmd_rms'))} |"
            )
    lines += [
        "",
        "### Transitions",
        "",
        "| into primitive | at [s] | worst RMS rel | settling time [s] |",
        "|---|---|---|---|",
    ]
    for tr in report["tracking"]["transitions"]:
        worst = max((v.get("rms_rel", float("nan")) for v in tr["fingertips"].values()), default=float("nan"))
        lines.append(
            f"| {tr['primitive']} | {tr['hold_start']:.2f} | {_fmt(worst, pct=True)} | "
            f"{_fmt(tr['settling_time_s'], '.3f')} |"
        )
    lines += ["", "## Contact force index", ""]
    if "cfi" in figures:
        lines += [f"![CFI human vs robot]({figures['cfi']})", ""]
    lines += [
        "| primitive | tips vs target | pads vs target | tips vs human | pads vs human |",
        "|---|---|---|---|---|",
    ]
    for pid, e in report["cfi"]["per_primitive"].items():
        lines.append(
            f"| {pid} | {_fmt(e.get('rel_error_fingertips_vs_target'), pct=True)} | "
            f"{_fmt(e.get('rel_error_pads_vs_target'), pct=True)} | "
            f"{_fmt(e.get('rel_error_fingertips_vs_human'), pct=True)} | "
            f"{_fmt(e.get('rel_error_pads_vs_human'), pct=True)} |"
        )
    lines += ["", "## Round trip (execution re-segmented with the demo's model)", ""]
    if "segmentation" in figures:
        lines += [f"![segmentation strips]({figures['segmentation']})", ""]
    rt = report.get("roundtrip")
    if rt:
        lines += [
            f"Demo order {rt['order_demo']}, execution order {rt['order_execution']}; "
            f"frame agreement {_fmt(rt['agreement'], pct=True)}.",
            "",
        ]
    else:
        lines += ["No segmentation model given: round trip skipped.", ""]
    lines += plan_markdown(report.get("plan"))
    if "video" in figures:
        lines += ["## Video", "", f"[{figures['video']}]({figures['video']})", ""]
    return "\n".join(lines) + "\n"


def write_report(
    report: dict[str, Any],
    out_dir: str | os.PathLike[str],
    *,
    exec_log: Any = None,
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
    if figures:
        if exec_log is not None:
            written["force_tracking"] = plots.plot_force_tracking(
                exec_log, out / "force_tracking.png", overwrite=overwrite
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
    """Read a report.json (checks the schema)."""
    p = Path(path)
    d = read_json(p, f"an evaluation report ({REPORT_SCHEMA}) written by `pbd evaluate`")
    if not isinstance(d, dict) or d.get("schema") != REPORT_SCHEMA:
        raise ModelFormatError(
            f"{p}: schema {d.get('schema') if isinstance(d, dict) else None!r} is not {REPORT_SCHEMA!r}"
        )
    return d
