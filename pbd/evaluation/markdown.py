"""``report.md``: the human-readable evaluation report, rendered from a report dict and its figures.

:func:`render_markdown` reads ``pbd.report/1`` and ``/2`` reports; each section of the page has
its own function (the table of figures, force tracking, transitions, creep, CFI, round trip), and
every one returns its lines.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

__all__ = ["render_markdown"]

Report = dict[str, Any]

_PAIR_TEXT = {
    "measured_vs_target": "measured vs target",
    "commanded_vs_target": "commanded vs target",
    "measured_vs_commanded": "measured vs commanded",
}

_PAIRS_EXPLAINED = (
    "Each force error compares a pair of contact forces over the steady windows (holds less their first "
    "{settle} s): the RMS of ‖a − b‖ relative to the RMS magnitude of the reference b. "
    "**measured vs target** (‖f_meas − f*‖ / ‖f*‖, the headline and the pass/fail figure): what the robot "
    "delivered against the plan; **commanded vs target** (‖f_cmd − f*‖ / ‖f*‖): what the plan's reachability "
    "and the torque limits cost (the QP could not ask for the target); **measured vs commanded** "
    "(‖f_meas − f_cmd‖ / ‖f_cmd‖): what the controller and the simulated contact cost."
)


def _fmt(x: Any, spec: str = ".3g", pct: bool = False) -> str:
    """A figure as the report shows it: ``—`` for missing or non-finite, yes/no, a percentage or ``spec``."""
    if x is None:
        return "—"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, int | float) and not math.isfinite(float(x)):
        return "—"
    if pct:
        return f"{100 * float(x):.2f} %"
    return format(x, spec) if isinstance(x, int | float) else str(x)


def _deg(x: Any) -> Any:
    """Radians to degrees (None for missing or non-finite)."""
    return None if x is None or not math.isfinite(float(x)) else float(np.degrees(x))


def _milli(x: Any) -> Any:
    """Metres to millimetres (None for missing or non-finite)."""
    return None if x is None or not math.isfinite(float(x)) else 1e3 * float(x)


def _pct_threshold(th: dict[str, Any], key: str, sign: str = "≤") -> str:
    """A relative threshold as ``"≤ 2 %"`` (empty when the report has none of that name)."""
    return f"{sign} {100 * th[key]:.0f} %" if key in th else ""


def _header(report: Report) -> list[str]:
    """Title, inputs, overall verdict and the head of the table of figures."""
    s = report["summary"]
    c = report["checks"]
    inp = report.get("inputs", {})
    return [
        f"# Execution report — {s.get('robot')} ({s.get('fixture')} object)",
        "",
        f"Demo: `{inp.get('demo', '?')}` · primitives: `{inp.get('primitives', '?')}` · execution: "
        f"`{inp.get('execution', '?')}` · method: {inp.get('method', '?')}",
        "",
        f"**Overall: {'PASS' if report['passed'] else 'FAIL'}**"
        + ("" if report["passed"] else f" — failed: {', '.join(k for k, v in c.items() if not v)}"),
        "",
        "| figure | value | threshold | |",
        "|---|---|---|---|",
    ]


def _force_rows(s: dict[str, Any], th: dict[str, Any], ok: Callable[[str], str]) -> list[str]:
    """Rows of the table: the three force-error pairs (the target pairs from ``pbd.report/2`` on)."""
    lines = []
    if "force_rms_rel_target" in s:
        worst = ""
        if s.get("force_worst_contact") is not None:
            worst = f" ({s['force_worst_contact']}, primitive {s.get('force_worst_primitive')})"
        lines += [
            f"| force error, measured vs target (worst contact × primitive) | "
            f"{_fmt(s['force_rms_rel_target'], pct=True)}{worst} "
            f"(worst absolute {_fmt(s.get('force_rms_abs_target'))} N)"
            f" | {_pct_threshold(th, 'force_rms_rel_target')} | {ok('force_rms_rel_target')} |",
            f"| force error, commanded vs target (plan + torque limits) | "
            f"{_fmt(s.get('force_rms_rel_cmd_target'), pct=True)} | | |",
        ]
    lines.append(
        f"| force error, measured vs commanded (controller) | {_fmt(s['force_rms_rel_steady'], pct=True)} "
        f"(worst absolute {_fmt(s['force_rms_abs_steady'])} N) | {_pct_threshold(th, 'force_rms_rel_steady')} | "
        f"{ok('force_rms_rel_steady')} |"
    )
    return lines


def _run_rows(s: dict[str, Any], th: dict[str, Any], ok: Callable[[str], str]) -> list[str]:
    """Rows of the table: CFI, round trip, QP health, timing and torque saturation."""
    return [
        f"| robot CFI (fingertips) vs target, worst primitive | {_fmt(s['cfi_rel_error_max'], pct=True)} | "
        f"{_pct_threshold(th, 'cfi_rel_error_max')} | {ok('cfi_rel_error_max')} |",
        f"| robot CFI (pads) vs target, worst primitive | {_fmt(s['cfi_rel_error_pads_max'], pct=True)} | | |",
        "| robot CFI (pads) vs the targets' normal components | "
        f"{_fmt(s.get('cfi_rel_error_pads_normal_max'), pct=True)} | | |",
        f"| robot CFI (fingertips) vs human, worst primitive | {_fmt(s['cfi_rel_error_human_max'], pct=True)} | | |",
        f"| round-trip frame agreement | {_fmt(s['roundtrip_agreement'], pct=True)} | "
        f"{_pct_threshold(th, 'roundtrip_agreement', '≥')} | {ok('roundtrip_agreement')} |",
        f"| same primitive order | {_fmt(s['same_order'])} | yes | {ok('same_order')} |",
        f"| QP fallbacks | {s['fallbacks']} | 0 | {ok('no_fallback')} |",
        f"| non-finite torques | {s['nonfinite_torques']} | 0 | {ok('no_nonfinite_torque')} |",
        f"| wall time | {_fmt(s['wall_time_s'], '.1f')} s | ≤ {th.get('wall_time_s', float('nan')):.0f} s | "
        f"{ok('wall_time_s')} |",
        f"| real-time factor (execution) | {_fmt(s['realtime_factor'], '.2f')} | | |",
        f"| settling time after transitions (max) | {_fmt(s['settling_time_max_s'], '.3f')} s | | |",
        f"| torque saturation (share of steps) | {_fmt(s['torque_saturation_fraction'], pct=True)} | | |",
    ]


def _object_rows(s: dict[str, Any]) -> list[str]:
    """Rows of the table: the object's creep, drift and rotation, contact slip and lost contacts."""
    lines = []
    if "object_creep_speed_m_s" in s:
        lines.append(
            f"| object creep during holds (worst hold) | {_fmt(_milli(s['object_creep_speed_m_s']), '.3f')} mm/s"
            f" / {_fmt(_deg(s.get('object_creep_rate_rad_s')), '.3f')} °/s | | |"
        )
    lines += [
        f"| object drift / rotation during holds | {_fmt(_milli(s['object_drift_m']), '.2f')} mm"
        f" / {_fmt(_deg(s['object_rotation_rad']), '.2f')}° | | |",
        f"| contact slip during holds (max) | {_fmt(_milli(s['slip_m']), '.2f')} mm | | |",
        f"| lost contacts during holds (events) | {s['lost_contact_events']} | | |",
        "",
    ]
    if s.get("interrupted"):
        lines += ["> The execution was interrupted (Ctrl-C): figures cover the recorded part only.", ""]
    return lines


def _figures_table(report: Report) -> list[str]:
    """The table of headline figures with their thresholds and checks (✅ / ❌)."""
    s = report["summary"]
    c = report["checks"]
    th = report["thresholds"]

    def ok(key: str) -> str:
        return ("✅" if c.get(key) else "❌") if key in c else ""

    return _force_rows(s, th, ok) + _run_rows(s, th, ok) + _object_rows(s)


def _pair_contacts(pairs: dict[str, Any], names: list[str], pid: str) -> list[str]:
    """Contacts of primitive ``pid`` in any of the pairs ``names``, in order of appearance."""
    contacts: list[str] = []
    for n in names:
        for name in pairs[n]["steady"].get(pid, {}).get("contacts", {}):
            if name not in contacts:
                contacts.append(name)
    return contacts


def _pairs_table(tracking: dict[str, Any]) -> list[str]:
    """Steady-state error of every pair per primitive and contact (``pbd.report/2``)."""
    pairs = tracking["pairs"]
    names = [n for n in _PAIR_TEXT if n in pairs]
    lines = [
        _PAIRS_EXPLAINED.format(settle=tracking.get("settle_window_s", 0.25)),
        "",
        "### Steady state per primitive and contact",
        "",
        "| primitive | contact | target RMS [N] | " + " | ".join(_PAIR_TEXT[n] for n in names) + " |",
        "|---|---|---|" + "---|" * len(names),
    ]
    ref = pairs.get("measured_vs_target") or pairs[names[0]]
    for pid in ref["steady"]:
        for name in _pair_contacts(pairs, names, pid):
            tgt = pairs.get("measured_vs_target", {}).get("steady", {}).get(pid, {}).get("contacts", {}).get(name)
            cells = []
            for n in names:
                st = pairs[n]["steady"].get(pid, {}).get("contacts", {}).get(name, {})
                cells.append(f"{_fmt(st.get('rms_rel'), pct=True)} ({_fmt(st.get('rms_abs'))} N)")
            lines.append(f"| {pid} | {name} | {_fmt((tgt or {}).get('ref_rms'))} | " + " | ".join(cells) + " |")
    return lines


def _steady_v1_table(tracking: dict[str, Any]) -> list[str]:
    """Steady-state error per primitive and fingertip of a ``pbd.report/1`` report (measured vs commanded)."""
    lines = [
        "### Steady state per primitive (measured vs commanded)",
        "",
        "| primitive | fingertip | RMS [N] | max [N] | RMS rel | cmd RMS [N] |",
        "|---|---|---|---|---|---|",
    ]
    for pid, p in tracking.get("steady", {}).items():
        for tip, st in p["fingertips"].items():
            lines.append(
                f"| {pid} | {tip} | {_fmt(st.get('rms_abs'))} | {_fmt(st.get('max_abs'))} | "
                f"{_fmt(st.get('rms_rel'), pct=True)} | {_fmt(st.get('cmd_rms'))} |"
            )
    return lines


def _tracking_section(report: Report, figures: dict[str, str]) -> list[str]:
    """``## Force tracking``: the figure and the steady-state table."""
    tracking = report.get("tracking", {})
    lines = ["## Force tracking", ""]
    if "force_tracking" in figures:
        lines += [f"![force tracking]({figures['force_tracking']})", ""]
    if tracking.get("pairs"):
        return lines + _pairs_table(tracking)
    return lines + _steady_v1_table(tracking)  # a pbd.report/1 report: measured vs commanded only


def _transitions_section(report: Report) -> list[str]:
    """``### Transitions``: worst error and settling time after each change of primitive."""
    lines = [
        "",
        "### Transitions (measured vs commanded)",
        "",
        "| into primitive | at [s] | worst RMS rel | settling time [s] |",
        "|---|---|---|---|",
    ]
    for tr in report.get("tracking", {}).get("transitions", []):
        stats = tr.get("contacts", tr.get("fingertips", {}))
        worst_tr = max((v.get("rms_rel", float("nan")) for v in stats.values()), default=float("nan"))
        lines.append(
            f"| {tr['primitive']} | {tr['hold_start']:.2f} | {_fmt(worst_tr, pct=True)} | "
            f"{_fmt(tr['settling_time_s'], '.3f')} |"
        )
    return lines


def _creep_section(report: Report) -> list[str]:
    """``### Object creep during holds`` (when the report has per-hold creep)."""
    creep = report.get("creep")
    if not (creep and creep.get("per_hold")):
        return []
    lines = [
        "",
        "### Object creep during holds",
        "",
        "Least-squares slope of the object's position and rotation over each steady window.",
        "",
        "| primitive | hold [s] | speed [mm/s] | rotation rate [°/s] |",
        "|---|---|---|---|",
    ]
    for h in creep["per_hold"]:
        lines.append(
            f"| {h['primitive']} | {h['start']:.2f}–{h['end']:.2f} | {_fmt(_milli(h['speed_m_s']), '.3f')} | "
            f"{_fmt(_deg(h['rate_rad_s']), '.3f')} |"
        )
    return lines


def _cfi_section(report: Report, figures: dict[str, str]) -> list[str]:
    """``## Contact force index``: the figure and the relative errors per primitive."""
    lines = ["", "## Contact force index", ""]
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
    return lines


def _roundtrip_section(report: Report, figures: dict[str, str]) -> list[str]:
    """``## Round trip``: the segmentation strips and the orders (or why it was skipped), then the video link."""
    lines = ["", "## Round trip (execution re-segmented with the demo's model)", ""]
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
    if "video" in figures:
        lines += ["## Video", "", f"[{figures['video']}]({figures['video']})", ""]
    return lines


def render_markdown(report: Report, figures: dict[str, str]) -> str:
    """The human-readable report (Markdown) of a report dict (``pbd.report/1`` or ``/2``) and its figure files.

    Parameters
    ----------
    report : dict
        As :func:`pbd.evaluation.evaluate` returns it or :func:`pbd.evaluation.load_report` reads it.
    figures : dict
        Figure name (``force_tracking``, ``cfi``, ``segmentation``, ``video``) -> path relative to the page.

    Returns
    -------
    str
        The page, ending with a line break.
    """
    lines = _header(report) + _figures_table(report)
    lines += _tracking_section(report, figures) + _transitions_section(report) + _creep_section(report)
    lines += _cfi_section(report, figures) + _roundtrip_section(report, figures)
    return "\n".join(lines) + "\n"
