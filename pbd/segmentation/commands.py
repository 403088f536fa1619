"""``pbd segment`` and ``pbd evaluate-segmentation`` (and ``pbd train-tactile`` from tactile_commands)."""

from __future__ import annotations

import argparse
import json
import math
import os
import time
from typing import Any

from pbd._command_io import command_io
from pbd.cli_args import integer, number, seed
from pbd.errors import ConfigError, SegmentationError, unknown_choice

__all__ = ["parse_merge", "register", "run_evaluate", "run_segment"]


_K = integer(1, words=("auto",))
"""``--k``: the number of primitives (a whole number >= 1) or 'auto' (as ``pbd run --k``)."""


def register(subparsers: Any) -> None:
    """Add ``segment`` and ``evaluate-segmentation`` (and ``train-tactile``)."""
    p = subparsers.add_parser(
        "segment",
        help="segment a demo log into primitives (EM on the CFI, raw pads, or the tactile classifier)",
        description="Segment LOG.h5 into primitives and write a primitive sequence (pbd.primitives/1). "
        "cfi: EM over a Gaussian mixture of the contact force index (Matsuo 2009) with sticky-HMM decoding; "
        "raw: the same on the raw pad forces (the paper's Fig. 10 baseline); tactile: a classifier trained "
        "with `pbd train-tactile` (needs --model).",
    )
    p.add_argument("log", metavar="LOG.h5", help="demo or execution log (pbd.demo/1)")
    p.add_argument("-o", "--output", required=True, metavar="primitives.json", help="primitive sequence to write")
    p.add_argument("--method", choices=("cfi", "raw", "tactile"), default="cfi", help="default cfi")
    p.add_argument("--k", type=_K, default=2, metavar="K|auto", help="number of primitives, or auto (default 2)")
    p.add_argument(
        "--smoothing",
        choices=("hmm", "none"),
        default=None,
        help="hmm: sticky-HMM / frame-rate decoding; none: per-frame MAP (EM) or 500 ms window MAP (tactile). "
        "Default: hmm for a new fit, the model's stored setting with --model (given, it overrides the model's)",
    )
    p.add_argument("--features", choices=("cfi", "raw"), default=None, help="EM features (overrides --method cfi|raw)")
    p.add_argument(
        "--temporal",
        choices=("none", "rate"),
        default="none",
        help="rate: also cluster on the speed of change of the grip (separates approach/release ramps from "
        "weak steady grasps, e.g. screw --k 3; lowers writing --k 8; default none)",
    )
    p.add_argument(
        "--temporal-window",
        type=number(0, low_open=True, unit="s"),
        default=0.2,
        metavar="S",
        help="window of --temporal rate [s] (default 0.2)",
    )
    p.add_argument("--model", metavar="M.json", help="apply this fitted model instead of fitting one")
    p.add_argument("--save-model", metavar="M.json", help="also write the fitted model (JSON)")
    p.add_argument("--plot", metavar="seg.png", help="write a figure of the segmentation (Fig. 8/13 style)")
    p.add_argument("--seed", type=seed, default=0, help="random_state of the EM fit (default 0)")
    p.add_argument(
        "--noncontact-threshold",
        type=number(0, low_open=True, unit="N"),
        default=None,
        metavar="N",
        help="[N] the weakest primitive is 'noncontact' if its mean ||W_f||_F is below this (default 2); raise it "
        "for pads with a resting load or offsets",
    )
    p.add_argument("--force", action="store_true", help="overwrite existing output files")
    p.set_defaults(
        func=command_io(
            run_segment,
            inputs=("log", "model"),
            outputs=("output", "save_model", "plot"),
            positional=("log",),
        )
    )

    e = subparsers.add_parser(
        "evaluate-segmentation",
        help="score a primitive sequence against the log's ground-truth labels",
        description="Frame accuracy after Hungarian matching, purity, ARI, NMI, boundary F1 within a tolerance "
        "and the segmental edit score (0-100) of primitives.json against the labels of LOG.h5.",
    )
    e.add_argument("primitives", metavar="primitives.json")
    e.add_argument("log", metavar="LOG.h5")
    e.add_argument(
        "--tolerance", type=number(0, unit="s"), default=0.5, metavar="S", help="boundary tolerance [s] (default 0.5)"
    )
    e.add_argument(
        "--merge",
        action="append",
        default=[],
        metavar="A,B=GROUP",
        help="merge ground-truth labels into a group before scoring, e.g. clockwise,counterclockwise=rotation",
    )
    e.add_argument("--ignore", action="append", default=[], metavar="LABEL", help="leave frames of LABEL out")
    e.add_argument("--json", action="store_true", help="print the metrics as JSON")
    e.set_defaults(func=run_evaluate)

    from pbd.segmentation import tactile_commands

    tactile_commands.register(subparsers)


def parse_merge(items: list[str]) -> dict[str, str]:
    """["a,b=g", ...] -> {"a": "g", "b": "g"}."""
    out: dict[str, str] = {}
    for item in items:
        if "=" not in item:
            raise ConfigError(f"--merge {item!r}: expected LABEL1,LABEL2=GROUP")
        left, group = item.split("=", 1)
        labels = [s.strip() for s in left.split(",") if s.strip()]
        if not labels or not group.strip():
            raise ConfigError(f"--merge {item!r}: expected LABEL1,LABEL2=GROUP")
        for lab in labels:
            out[lab] = group.strip()
    return out


def run_segment(args: argparse.Namespace) -> int:
    """``pbd segment``: fit or apply a segmentation model, write the primitive sequence (and model, figure)."""
    from pbd.logs import load
    from pbd.segmentation.api import segment

    _check_outputs(args)
    method = _method(args)
    em_params = _em_params(args, method)
    t0 = time.perf_counter()
    log = load(args.log)
    seq, model = segment(
        log,
        method=method,
        k=args.k,
        smoothing=args.smoothing,
        model=args.model,
        random_state=args.seed,
        source=str(args.log),
        **em_params,
    )
    elapsed = time.perf_counter() - t0
    seq.save(args.output, overwrite=args.force)
    _print_k_selection(model)
    _print_summary(args, log, seq, elapsed)
    print(f"wrote {args.output}")
    if args.save_model:
        model.save(args.save_model, overwrite=args.force)
        print(f"wrote {args.save_model}")
    if args.plot:
        from pbd.segmentation.plot import plot_segmentation

        plot_segmentation(seq, log, args.plot, overwrite=args.force)
        print(f"wrote {args.plot}")
    return 0


def _check_outputs(args: argparse.Namespace) -> None:
    """-o, --save-model and --plot: writable (or --force), not an input, all different files."""
    from pbd._io import check_output_path

    inputs = [args.log] + ([args.model] if args.model else [])
    check_output_path(args.output, overwrite=args.force, inputs=inputs)
    if args.save_model:
        check_output_path(args.save_model, overwrite=args.force, inputs=inputs)
    if args.plot:
        from pbd.segmentation.plot import check_plot_path

        check_output_path(args.plot, overwrite=args.force, inputs=inputs)
        check_plot_path(args.plot)
    outputs = [args.output] + [o for o in (args.save_model, args.plot) if o]
    if len({os.path.realpath(o) for o in outputs}) < len(outputs):
        raise ConfigError(f"-o, --save-model and --plot must be different files, got {', '.join(outputs)}")


def _method(args: argparse.Namespace) -> str:
    """The segmentation method of --method and --features (tactile needs --model)."""
    method = str(args.method)
    if args.features is not None:
        if method == "tactile":
            raise ConfigError("--features applies to the EM methods (cfi, raw), not to --method tactile")
        method = str(args.features)
    if method == "tactile" and not args.model:
        raise ConfigError("--method tactile needs --model M.json (train one with `pbd train-tactile`)")
    return method


def _em_params(args: argparse.Namespace, method: str) -> dict[str, Any]:
    """EMSegmenter keywords of the options that apply to a new EM fit only (refused otherwise)."""
    em_params: dict[str, Any] = {}
    if args.temporal != "none" or args.temporal_window != 0.2:
        if method == "tactile" or args.model:
            raise ConfigError("--temporal applies to a new EM fit (--method cfi|raw without --model)")
        em_params = {"temporal": args.temporal, "temporal_window": args.temporal_window}
    if args.noncontact_threshold is not None:
        thr = args.noncontact_threshold
        if not (math.isfinite(thr) and thr > 0):
            raise ConfigError(f"--noncontact-threshold must be a positive force [N], got {thr}")
        if method == "tactile" or args.model:
            raise ConfigError("--noncontact-threshold applies to a new EM fit (--method cfi|raw without --model)")
        em_params["noncontact_threshold"] = thr
    return em_params


def _print_k_selection(model: Any) -> None:
    """The account of K = "auto": change points and separations, or the criterion per K."""
    scores = getattr(model, "scores_", None)
    if scores and scores[0].get("k_selection") == "changepoint":
        s = scores[0]
        seps = ", ".join(f"{h:.1f}" for h in s["merge_separations"][: max(model.n_primitives_ + 2, 4)])
        print(
            f"K selection by change points: {s['n_segments']} segments; separations of the segment kinds merged "
            f"at K -> K-1 (largest first, in within-segment sd): {seps or 'none'}; cut at {s['separation']:g} sd "
            f"-> K = {model.n_primitives_}"
        )
    elif scores:
        print("K selection (smaller criterion is better; plain BIC and ICL for comparison):")
        print(f"  {'K':>2} {'criterion':>11} {'BIC':>11} {'ICL':>11} {'switches':>8}")
        for s in scores:
            mark = "  <- chosen" if s["k"] == model.n_primitives_ else ""
            print(
                f"  {s['k']:>2} {s['criterion']:>11.1f} {s['bic']:>11.1f} {s['icl']:>11.1f} {s['n_switches']:>8d}{mark}"
            )


def _print_summary(args: argparse.Namespace, log: Any, seq: Any, elapsed: float) -> None:
    """Frames, primitives and segments, and one line per primitive."""
    print(
        f"{log.n_frames} frames, {log.duration:.1f} s -> {seq.n_primitives} primitives, {len(seq.segments)} segments "
        f"({seq.method}, {elapsed:.2f} s)"
    )
    if not args.model and isinstance(args.k, int) and seq.n_primitives < args.k:
        print(
            f"  note: --k {args.k} asked, but only {seq.n_primitives} primitive(s) occur in the decoded frames "
            "(the others were assigned no frame)"
        )
    for p in seq.primitives:
        cfi = "" if p.cfi_mean is None else " cfi_mean=[" + " ".join(f"{v:.2f}" for v in p.cfi_mean) + "] N"
        lab = f" label={p.label}" if p.label is not None else ""
        print(f"  id {p.id} {p.kind:<10} {p.n_frames:6d} frames{lab}{cfi}")


def run_evaluate(args: argparse.Namespace) -> int:
    """``pbd evaluate-segmentation``: score a primitive sequence against the log's ground-truth labels."""
    from pbd.logs import load
    from pbd.primitives import PrimitiveSequence
    from pbd.segmentation.metrics import evaluate_segmentation

    seq = PrimitiveSequence.load(args.primitives)
    log = load(args.log)
    merge = parse_merge(args.merge)
    if log.labels is None:
        raise SegmentationError(f"{args.log}: the log has no ground-truth labels to evaluate against")
    present = sorted(set(log.labels.tolist()))
    groups = set(present) | set(merge.values())  # --ignore may name a label or a --merge group
    unknown = sorted({lab for lab in merge if lab not in present} | {lab for lab in args.ignore if lab not in groups})
    if unknown:
        raise ConfigError(unknown_choice("label", unknown, present, where=f"{args.log}: --merge/--ignore"))
    try:
        res = evaluate_segmentation(seq, log, tolerance=args.tolerance, label_map=merge, ignore=args.ignore)
    except SegmentationError as exc:
        raise SegmentationError(f"{args.primitives} vs {args.log}: {exc}") from None
    if args.json:
        print(json.dumps(res, indent=2))
        return 0
    print(
        f"{args.primitives} vs labels of {args.log} ({res['n_frames']} frames, {res['n_primitives']} primitives, "
        f"{res['n_groups']} groups)"
    )
    print(f"  accuracy (Hungarian)  {res['accuracy']:.4f}")
    print(f"  purity                {res['purity']:.4f}")
    print(f"  ARI                   {res['ari']:.4f}")
    print(f"  NMI                   {res['nmi']:.4f}")
    print(
        f"  boundary F1 (±{res['boundary_tolerance_s']:g} s)  {res['boundary_f1']:.4f}  "
        f"(P {res['boundary_precision']:.3f}, R {res['boundary_recall']:.3f})"
    )
    print(f"  edit score (0-100)    {res['edit']:.1f}  ({res['n_segments_pred']} vs {res['n_segments_true']} segments)")
    print("  matching: " + ", ".join(f"{k}->{v}" for k, v in res["mapping"].items()))
    return 0
