"""``run_batch``: run every item of a spec that is not done yet, on an engine, and summarise."""

from __future__ import annotations

import os
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from pbd.batch.engines import ENGINES, run_local, run_ray
from pbd.batch.spec import BatchSpec, load_spec
from pbd.batch.store import ItemResult, clean_partial, read_status
from pbd.batch.summary import write_summary
from pbd.errors import ConfigError, unknown_choice
from pbd.progress import Progress

__all__ = ["BatchResult", "run_batch"]


@dataclass
class BatchResult:
    """What a batch run did: items skipped (done before), run now, failed; the summary tables."""

    out_dir: Path
    skipped: int
    ran: int
    failed: int
    interrupted: bool
    rows: list[dict[str, Any]]
    aggregate: list[dict[str, Any]]


def run_batch(
    spec: BatchSpec | str | os.PathLike[str],
    out_dir: str | os.PathLike[str],
    *,
    engine: str = "local",
    workers: int | None = None,
    address: str | None = None,
    progress: bool = True,
) -> BatchResult:
    """Run the spec's pending items (never done, or failed before) and write the summary.

    Rerunning the same call resumes: done items are skipped, failed ones retried, half-written
    results (a crash, Ctrl-C, a killed worker) are discarded. Ctrl-C stops the running items,
    writes the summary of what finished and re-raises ``KeyboardInterrupt``.
    """
    if engine not in ENGINES:
        raise ConfigError(unknown_choice("engine", engine, ENGINES))
    if workers is not None and workers < 1:
        raise ConfigError(f"workers must be >= 1, got {workers}")
    if not isinstance(spec, BatchSpec):
        spec = load_spec(spec)
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise ConfigError(f"{out}: exists and is not a folder; --out names the result folder")
    # a recursive inputs glob (``**/*.h5``) must not pick up this batch's own results (exec.h5, ...)
    results = (out / "items").resolve()
    own = [it for it in spec.items if results in Path(it.input).resolve().parents]
    if own:
        kept = [it for it in spec.items if it not in own]
        if not kept:
            raise ConfigError(f"{out}: every input of the spec is a result of this batch ({results}); check 'inputs'")
        spec = replace(spec, items=kept)
    (out / "items").mkdir(parents=True, exist_ok=True)
    clean_partial(out)
    workers = workers or min(len(spec.items), os.cpu_count() or 1) or 1
    pending, skipped = [], 0
    for it in spec.items:
        rec = read_status(out, it.item)
        if rec is not None and rec.get("status") == "done":
            skipped += 1
        else:
            pending.append(it)
    bar = Progress(len(pending), "batch", unit="item", decimals=0, enabled=progress and bool(pending))
    counts = {"ran": 0, "failed": 0}

    def on_result(rec: ItemResult) -> None:
        ok = rec.get("status") == "done"
        counts["ran"] += 1
        counts["failed"] += 0 if ok else 1
        bar.update(counts["ran"], note=f"{counts['ran'] - counts['failed']} done, {counts['failed']} failed")

    interrupted = False
    try:
        if pending:
            if engine == "local":
                run_local(pending, str(out), spec.runner, workers=workers, on_result=on_result)
            else:
                run_ray(pending, str(out), spec.runner, workers=workers, on_result=on_result, address=address)
    except KeyboardInterrupt:
        interrupted = True
        raise
    finally:
        bar.close(note="interrupted" if interrupted else "")
        clean_partial(out)
        rows, agg = write_summary(spec, out)
    return BatchResult(out, skipped, counts["ran"], counts["failed"], interrupted, rows, agg)
