"""``pbd batch SPEC.toml --out DIR [--engine local|ray] [--address ADDR] [--workers N]``."""

from __future__ import annotations

import argparse

from pbd._command_io import OutDir, command_io
from pbd.batch.engines import ENGINES
from pbd.batch.run import run_batch


def _cmd_batch(args: argparse.Namespace) -> int:
    res = run_batch(args.spec, args.out, engine=args.engine, workers=args.workers, address=args.address,
                    progress=not args.quiet)
    print(f"{res.out_dir}: {res.ran} run now ({res.failed} failed), {res.skipped} done before")
    for a in res.aggregate:
        fr = a.get("force_rms_rel_steady_mean", "")
        ag = a.get("roundtrip_agreement_mean", "")
        fr_s = f"{fr:.4f}" if isinstance(fr, float) else "-"
        ag_s = f"{ag:.3f}" if isinstance(ag, float) else "-"
        print(f"  robot={a['robot'] or '-'} method={a['method'] or '-'}: {a['done']}/{a['items']} done, "
              f"force_rms_rel_steady mean {fr_s}, roundtrip_agreement mean {ag_s}")
    print(f"summary: {res.out_dir / 'summary.csv'}  aggregate: {res.out_dir / 'aggregate.csv'}")
    return 1 if res.failed else 0


def register(sub: argparse._SubParsersAction) -> None:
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
    p.add_argument("--workers", type=int, default=None, help="parallel items (default: number of CPUs)")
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
