"""Benchmark (not a test): export a 1-hour glove log (1.8 M frames x 360 sensors at 500 Hz) as a LeRobot dataset.

The log is an embedded glove demo tiled to the length asked for (time re-based at the demo's
rate, labels tiled with it), or with ``--synth TASK`` sessions of a synthetic glove task with
seeds 0, 1, 2, ... back to back (no repeated frames: HDF5's chunked gzip can profit from a tiled
log's repetition), saved as a pbd HDF5 log first (not timed). Timed: what
``pbd export lerobot DIR LOG.h5`` does, loading the HDF5 log (``load_s``) and writing the
dataset (``write_s``); ``export_s`` is their sum. ``size_ratio`` = bytes of the dataset folder /
bytes of the HDF5 log; ``export_cpu_s`` the process CPU time of the export (all threads: on a
machine shared with other jobs, wall time is longer by the load, printed as ``loadavg``).
With ``--roundtrip`` the dataset is also read back (``import_s``) and
compared with the log (``roundtrip_exact``; needs twice the memory). Prints, last::

    frames=<..> sensors=<..> h5_mb=<..> dataset_mb=<..> load_s=<..> write_s=<..> export_s=<..> size_ratio=<..>

Usage: python bench/lerobot_export.py [--demo demos/glove-training.h5 | --synth mug-reorientation] [--minutes 60]
                                     [--roundtrip]
"""

from __future__ import annotations

import argparse
import os
import shutil
import tempfile
import time
from pathlib import Path


def _tiled(demo: Path, n_frames: int):  # type: ignore[no-untyped-def]
    import numpy as np

    from pbd.logs import DemoLog, load

    src = load(demo)
    reps = -(-n_frames // src.n_frames)
    meta = dict(src.meta)
    meta["source"] = f"bench/lerobot_export.py: {demo.name} tiled x{reps}"
    return DemoLog(
        time=np.arange(n_frames, dtype=np.float64) / src.rate,
        readings=np.tile(src.readings, (reps, 1))[:n_frames],
        layout=src.layout,
        labels=None if src.labels is None else np.tile(src.labels, reps)[:n_frames],
        meta=meta,
    )


def _synthesized(task: str, n_frames: int):  # type: ignore[no-untyped-def]
    """Sessions of the synthetic glove task with seeds 0, 1, 2, ... back to back: no repeated frames."""
    import numpy as np

    from pbd.logs import DemoLog
    from pbd.synth import TASKS

    parts, n, seed = [], 0, 0
    while n < n_frames:
        parts.append(TASKS[task](seed=seed))
        n += parts[-1].n_frames
        seed += 1
    first = parts[0]
    meta = dict(first.meta)
    meta["source"] = f"bench/lerobot_export.py: pbd synth {task}, seeds 0..{seed - 1} back to back"
    return DemoLog(
        time=np.arange(n_frames, dtype=np.float64) / first.rate,
        readings=np.concatenate([p.readings for p in parts])[:n_frames],
        layout=first.layout,
        labels=None if first.labels is None else np.concatenate([p.labels for p in parts])[:n_frames],
        meta=meta,
    )


def _du(path: Path) -> int:
    return sum(p.stat().st_size for p in path.rglob("*") if p.is_file())


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--demo", type=Path, default=Path(__file__).resolve().parents[1] / "demos" / "glove-training.h5")
    ap.add_argument("--synth", metavar="TASK", help="instead of tiling --demo, synthesize TASK with seeds 0, 1, ...")
    ap.add_argument("--minutes", type=float, default=60.0)
    ap.add_argument("--roundtrip", action="store_true", help="also import the dataset back and compare")
    ap.add_argument("--keep", type=Path, help="write the log and dataset here instead of a temporary folder")
    args = ap.parse_args()

    from pbd.lerobot.export import export_lerobot
    from pbd.logs import load, save

    work = args.keep or Path(tempfile.mkdtemp(prefix="pbd_bench_lerobot_"))
    work.mkdir(parents=True, exist_ok=True)
    try:
        rate = load(args.demo).rate
        n_frames = round(args.minutes * 60 * rate)
        h5 = work / "glove_1h.h5"
        out = work / "dataset"
        t0 = time.perf_counter()
        log = _synthesized(args.synth, n_frames) if args.synth else _tiled(args.demo, n_frames)
        save(log, h5, overwrite=True)
        del log
        print(f"made {h5} ({n_frames} frames) in {time.perf_counter() - t0:.1f} s (not timed)", flush=True)

        t0, c0 = time.perf_counter(), time.process_time()
        log = load(h5)
        t1 = time.perf_counter()
        export_lerobot([log], out, sources=[str(h5)], overwrite=True, validate=False)  # as the CLI: load validated
        t2, c2 = time.perf_counter(), time.process_time()
        h5_bytes, ds_bytes = os.path.getsize(h5), _du(out)
        print(f"load {t1 - t0:.2f} s, write {t2 - t1:.2f} s", flush=True)
        if args.roundtrip:
            import numpy as np

            from pbd.lerobot.reader import read_lerobot

            t3 = time.perf_counter()
            (ep,) = read_lerobot(out)
            t4 = time.perf_counter()
            exact = (
                np.array_equal(ep.log.readings, log.readings)
                and np.array_equal(ep.log.time, log.time)
                and np.array_equal(ep.log.labels, log.labels)
                and ep.log.layout.to_dict() == log.layout.to_dict()
            )
            print(f"import_s={t4 - t3:.2f} roundtrip_exact={int(exact)}")
        print(
            f"frames={log.n_frames} sensors={log.n_sensors} h5_mb={h5_bytes / 1e6:.1f} dataset_mb={ds_bytes / 1e6:.1f} "
            f"load_s={t1 - t0:.2f} write_s={t2 - t1:.2f} export_s={t2 - t0:.2f} export_cpu_s={c2 - c0:.2f} "
            f"loadavg={os.getloadavg()[0]:.1f} size_ratio={ds_bytes / h5_bytes:.3f}"
        )
    finally:
        if args.keep is None:
            shutil.rmtree(work, ignore_errors=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
