"""Benchmark (not a test): batch throughput, items per minute, local engine with 1 and 2 workers and Ray.

Each item is the real pipeline (segment -> targets -> execute -> evaluate) on a short synthetic
screw demonstration (its own subject seed). Prints one line per configuration and, last::

    local1_items_per_min=<..> local2_items_per_min=<..> ray2_items_per_min=<..> speedup_2_over_1=<..>

Usage: python bench/batch.py [--items 6] [--robot trifinger] [--duration-scale 0.25] [--no-ray]
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
import time
from pathlib import Path


def _make_inputs(folder: Path, n: int, duration_scale: float) -> None:
    from pbd.logs import save
    from pbd.synth import TASKS

    folder.mkdir(parents=True)
    for seed in range(n):
        save(TASKS["screw"](seed=seed, duration_scale=duration_scale), folder / f"screw_s{seed:02d}.h5")


def _run(spec: Path, out: Path, engine: str, workers: int) -> tuple[float, int, int]:
    from pbd.batch import run_batch

    t0 = time.perf_counter()
    res = run_batch(spec, out, engine=engine, workers=workers, progress=False)
    return time.perf_counter() - t0, res.ran, res.failed


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--items", type=int, default=6)
    ap.add_argument("--robot", default="trifinger")
    ap.add_argument("--duration-scale", type=float, default=0.25)
    ap.add_argument("--no-ray", action="store_true")
    args = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="pbd-bench-batch-"))
    try:
        _make_inputs(tmp / "logs", args.items, args.duration_scale)
        spec = tmp / "spec.toml"
        spec.write_text(f'inputs = "logs/*.h5"\n[sweep]\nrobot = ["{args.robot}"]\nk = [2]\n')
        configs = [("local", 1), ("local", 2)] + ([] if args.no_ray else [("ray", 2)])
        rates: dict[str, float] = {}
        for engine, workers in configs:
            wall, ran, failed = _run(spec, tmp / f"out-{engine}{workers}", engine, workers)
            rate = ran / wall * 60.0
            rates[f"{engine}{workers}"] = rate
            print(
                f"engine={engine} workers={workers} items={ran} failed={failed} wall_s={wall:.1f} "
                f"items_per_min={rate:.2f} s_per_item={wall / max(ran, 1):.2f}",
                flush=True,
            )
        last = (
            f"local1_items_per_min={rates['local1']:.2f} local2_items_per_min={rates['local2']:.2f} "
            f"ray2_items_per_min={rates.get('ray2', float('nan')):.2f} "
            f"speedup_2_over_1={rates['local2'] / rates['local1']:.2f}"
        )
        print(last)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
