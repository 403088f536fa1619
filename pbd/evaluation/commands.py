"""``pbd evaluate``: thin CLI over :func:`pbd.evaluation.evaluate` / :func:`write_report`."""

from __future__ import annotations

import argparse
import math
import sys
from typing import Any

from pbd._command_io import OutDir, command_io
from pbd.cli_args import seed

__all__ = ["AlignedModel", "register"]

REPORT_FILES = ("report.json", "report.md", "*.png")
"""What ``pbd evaluate`` writes into its report folder."""


def register(subparsers: Any) -> None:
    """Add ``pbd evaluate`` to ``subparsers``."""
    p = subparsers.add_parser(
        "evaluate",
        help="evaluate an execution log against its demo: force tracking, CFI, grasp health, round trip",
        description="Write report.json (pbd.report/2), report.md and figures for an execution log. The round trip "
        "segments the execution with the demo's model (--model, else one refitted on the demo with the "
        "sequence's method and number of primitives).",
    )
    p.add_argument("execution", help="execution log (.h5) from `pbd execute`")
    p.add_argument("--demo", required=True, help="the demo log (.h5) the primitives came from")
    p.add_argument("--primitives", required=True, help="primitive sequence (pbd.primitives/1 JSON)")
    p.add_argument("--model", help="segmentation model fitted on the demo (JSON)")
    p.add_argument(
        "--targets", help="force targets JSON (default: embedded in the primitives, else those the execution recorded)"
    )
    p.add_argument("-o", "--output", required=True, help="report folder")
    p.add_argument("--seed", type=seed, default=0, help="random state of a refitted segmenter")
    p.add_argument("--force", action="store_true", help="overwrite an existing report")
    p.set_defaults(
        func=command_io(
            _evaluate,
            inputs=("execution", "demo", "primitives", "model", "targets"),
            out_dirs=(OutDir("output", REPORT_FILES),),
            positional=("execution",),
        )
    )


class AlignedModel:
    """A segmenter refitted on the demo, with its ids mapped onto the given sequence's ids.

    The mapping is the majority vote, on the demo's frames, of the sequence's primitive for each
    of the refitted model's labels.
    """

    def __init__(self, model: Any, mapping: dict[int, int]) -> None:
        self.model = model
        self.mapping = mapping

    def predict_log(self, log: Any) -> Any:
        """Frame labels ``(T,)`` int64 of ``log``, in the sequence's ids."""
        import numpy as np

        raw = np.asarray(self.model.predict_log(log), dtype=np.int64)
        return np.array([self.mapping.get(int(v), int(v)) for v in raw], dtype=np.int64)


def refit_model(demo: Any, sequence: Any, *, seed: int = 0) -> AlignedModel:
    """Refit the demo's segmenter (sequence's method and K) and align its ids with ``sequence``."""
    import numpy as np

    from pbd.segmentation import segment

    params = sequence.params if isinstance(sequence.params, dict) else {}
    k = params.get("k", sequence.n_primitives)
    method = sequence.method or "cfi"
    _, model = segment(demo, method=method, k=k, random_state=seed)
    raw = np.asarray(model.predict_log(demo), dtype=np.int64)
    ref = sequence.frame_labels(demo.time)
    mapping = {}
    for v in np.unique(raw):
        vals, counts = np.unique(ref[raw == v], return_counts=True)
        mapping[int(v)] = int(vals[np.argmax(counts)])
    return AlignedModel(model, mapping)


def _evaluate(args: argparse.Namespace) -> int:
    from pbd import logs
    from pbd.evaluation import evaluate, write_report
    from pbd.primitives import PrimitiveSequence

    exec_log = logs.load(args.execution)
    demo = logs.load(args.demo)
    sequence = PrimitiveSequence.load(args.primitives)
    targets = None
    if args.targets:
        from pbd.targets import ForceTargets

        targets = ForceTargets.load(args.targets)
    from pbd.evaluation.report import check_same_device

    names = {"execution": args.execution, "demo": args.demo, "primitives": args.primitives}
    check_same_device(exec_log, sequence, demo, names)
    if args.model:
        from pbd.segmentation import load_model

        model: Any = load_model(args.model)
    else:
        model = refit_model(demo, sequence, seed=args.seed)
    report = evaluate(
        exec_log,
        sequence,
        model=model,
        targets=targets,
        demo_log=demo,
        inputs={
            "execution": args.execution,
            "demo": args.demo,
            "primitives": args.primitives,
            "robot": exec_log.meta.get("robot"),
            "fixture": exec_log.meta.get("fixture"),
            "method": sequence.method,
            "model": args.model,
        },
    )
    written = write_report(report, args.output, exec_log=exec_log, overwrite=args.force)
    _print_summary(report)
    print(f"report: {written['report_json']}  {written['report_md']}")
    if not report["passed"]:  # exit status 1: done, but the evaluation failed its thresholds
        failed = ", ".join(k for k, v in report["checks"].items() if not v)
        print(f"pbd: evaluate: FAIL: {failed} (see {written['report_md']})", file=sys.stderr)
        return 1
    return 0


def _print_summary(report: dict[str, Any]) -> None:
    s = report["summary"]

    def pct(x: Any) -> str:
        return "—" if x is None or not math.isfinite(x) else f"{100 * x:.2f} %"

    print(
        f"force RMS error (steady, worst) measured vs target: {pct(s.get('force_rms_rel_target'))} "
        f"({s.get('force_worst_contact')}), commanded vs target: {pct(s.get('force_rms_rel_cmd_target'))}, "
        f"measured vs commanded: {pct(s['force_rms_rel_steady'])}   CFI vs target (worst): "
        f"{pct(s['cfi_rel_error_max'])}   round trip: {pct(s['roundtrip_agreement'])} "
        f"({'same' if s['same_order'] else 'different'} order)   fallbacks: {s['fallbacks']}   "
        f"non-finite torques: {s['nonfinite_torques']}   {'PASS' if report['passed'] else 'FAIL'}"
    )
