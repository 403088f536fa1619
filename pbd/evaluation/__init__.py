"""Evaluation of an execution: force tracking, CFI fidelity, grasp health, round-trip re-segmentation, report.

* :func:`force_tracking` — measured vs target, commanded vs target, measured vs commanded force per contact.
* :func:`object_creep` — how fast the object moves during holds [m/s, rad/s].
* :func:`cfi_fidelity` — the robot's CFI (fingertips and replica pads) vs the target and the human's.
* :func:`grasp_health` — object drift/slip, lost contacts, QP fallbacks, torque saturation.
* :func:`roundtrip` — the execution segmented by the demo's model vs the demo's sequence.
* :func:`evaluate` / :func:`write_report` — ``report.json`` (``pbd.report/2``) + ``report.md`` + figures.
"""

from pbd.evaluation.cfi_fidelity import cfi_fidelity, cfi_relative_error, fingertip_cfi
from pbd.evaluation.creep import object_creep
from pbd.evaluation.grasp_health import grasp_health
from pbd.evaluation.report import REPORT_SCHEMA, THRESHOLDS, evaluate, load_report, render_markdown, write_report
from pbd.evaluation.roundtrip import compress_runs, roundtrip
from pbd.evaluation.tracking import PAIRS, contact_names, force_tracking, window_stats
from pbd.evaluation.windows import Window, hold_windows, transition_windows

__all__ = [
    "PAIRS",
    "REPORT_SCHEMA",
    "THRESHOLDS",
    "Window",
    "cfi_fidelity",
    "cfi_relative_error",
    "compress_runs",
    "contact_names",
    "evaluate",
    "fingertip_cfi",
    "force_tracking",
    "grasp_health",
    "hold_windows",
    "load_report",
    "object_creep",
    "render_markdown",
    "roundtrip",
    "transition_windows",
    "window_stats",
    "write_report",
]
