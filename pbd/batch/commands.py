"""``pbd batch SPEC.toml --out DIR [--engine local|ray] [--address ADDR] [--workers N]``."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from pbd._command_io import OutDir, command_io
from pbd.batch.engines import ENGINES
from pbd.cli_args import integer


def item_failure(record: dict[str, Any]) -> str | None:
    """Why a batch item's status record is a failure, or ``None`` when it ran and passed.

    An item fails when its run raised (``status`` not ``"done"``: the recorded ``error``) or when its
    evaluation failed its thresholds (summary ``passed`` false, or ``status`` ``"fail"``).
    """
    if record.get("status") != "done":
        return str(record.get("error") or "failed")
    summary = record.get("summary") or {}
    if summary.get("passed") is False or str(summary.get("status", "")).lower() == "fail":
        checks = summary.get("checks") or {}
        failed = [k for k, v in checks.items() if not v] if isinstance(checks, dict) else []
        return "FAIL: " + (", ".join(failed) if failed else "the evaluation failed its thresholds")
    return None


def _cmd_batch(args: argparse.Namespace) -> int:
    from pbd.batch.run import run_batch
    from pbd.batch.store import item_dir, read_status

    res = run_batch(
        args.spec, args.out, engine=args.engine, workers=args.workers, address=args.address, progress=not args.quiet
    )
    print(f"{res.out_dir}: {res.ran} run now ({res.failed} failed), {res.skipped} done before")

    def pct(x: object) -> str:
        return f"{100 * x:.2f} %" if isinstance(x, float) and x == x else "—"

    for a in res.aggregate:
        print(
            f"  robot={a['robot'] or '-'} method={a['method'] or '-'}: {a['done']}/{a['items']} done, "
            f"{a.get('passed', 0)} PASS; force error measured vs target mean {pct(a.get('force_rms_rel_target_mean'))} "
            f"(worst {pct(a.get('force_rms_rel_target_max'))}), measured vs commanded mean "
            f"{pct(a.get('force_rms_rel_steady_mean'))}, CFI vs target mean {pct(a.get('cfi_rel_error_max_mean'))}, "
            f"round trip mean {pct(a.get('roundtrip_agreement_mean'))}"
        )
    print(f"summary: {res.out_dir / 'summary.csv'}  aggregate: {res.out_dir / 'aggregate.csv'}")
    failures = []
    for row in res.rows:
        reason = item_failure(read_status(res.out_dir, row["item"]) or {"status": row.get("status")})
        if reason is not None:
            failures.append((row["item"], reason))
    if failures:  # exit status 1: done, but items failed; the first reason on stderr, on one line
        item, reason = failures[0]
        reason = " ".join(reason.split())
        reason = reason if len(reason) <= 300 else reason[:299] + "…"
        status = item_dir(res.out_dir, item) / "status.json"
        print(
            f"pbd: batch: {len(failures)} of {len(res.rows)} item(s) failed; first {item}: {reason} (see {status})",
            file=sys.stderr,
        )
        return 1
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``pbd batch`` to ``sub``."""
    p = sub.add_parser(
        "batch",
        help="run the pipeline over many logs and settings (resumable)",
        description="Run segment -> targets -> execute -> evaluate for every item of SPEC.toml. Rerunning the "
        "same command resumes: done items are skipped, failed ones retried.",
    )
    p.add_argument("spec", help="batch spec (TOML): inputs glob and a [sweep] table or [[items]]")
    p.add_argument("--out", required=True, help="result folder (one sub-folder per item, summary.csv)")
    p.add_argument("--engine", choices=ENGINES, default="local", help="local process pool (default) or ray")
    p.add_argument("--address", default=None, help="Ray cluster address to join (e.g. 'auto'); default: local Ray")
    p.add_argument("--workers", type=integer(1), default=None, help="parallel items (default: number of CPUs)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(
        func=command_io(
            _cmd_batch,
            inputs=("spec",),
            out_dirs=(OutDir("out", ("summary.csv", "aggregate.csv", "items/*")),),
            positional=("spec",),
            rollback=False,
        )
    )
