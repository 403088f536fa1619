"""Benchmark (not a test): converting logs to rerun recordings (`pbd view`), seconds and sizes.

Logs (made fresh, not the embedded demos): a 1-minute synthetic screw demo (prism, 33 Hz x 60),
a glove-training demo (500 Hz x 360, 52 s), the same repeated to 10 minutes, and the 1-minute
screw demo's execution on Allegro (`run_pipeline`, ~1 kHz robot channels; made once, not timed).
Each conversion is timed ``--repeats`` times (:func:`pbd.viz.write_recording`, the log already
loaded) and the median printed::

    demo_screw_60s_s=<..> glove_52s_s=<..> exec_screw_60s_s=<..> (+ frames, MB of .h5 and .rrd)

Usage: python bench/viz_rerun.py [--repeats 3] [--seed 7] [--keep DIR]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np


def _time(log, path: Path, repeats: int, primitives=None) -> float:
    from pbd.viz import write_recording

    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        write_recording(log, path, primitives=primitives, overwrite=True)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--seed", type=int, default=7, help="subject seed of the synthetic demos (not 0: the embedded)")
    ap.add_argument("--keep", help="folder to keep the logs and recordings in (default: a temporary one)")
    args = ap.parse_args()

    from pbd import logs
    from pbd.pipeline import run_pipeline
    from pbd.primitives import PrimitiveSequence
    from pbd.synth import TASKS

    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(args.keep) if args.keep else Path(tmp_name)
        tmp.mkdir(parents=True, exist_ok=True)
        figures: dict[str, str] = {}

        screw = TASKS["screw"](seed=args.seed, duration_scale=60.0 / 48.6)
        logs.save(screw, tmp / "screw60.h5", overwrite=True)
        glove = TASKS["glove-training"](seed=args.seed)
        logs.save(glove, tmp / "glove.h5", overwrite=True)
        # 10 minutes of glove at 500 Hz: the training runs repeated end to end (scaling to long logs)
        from pbd.logs import DemoLog

        reps = int(np.ceil(600.0 / (glove.duration + 1.0 / 500.0)))
        T = glove.n_frames
        long_glove = DemoLog(
            np.arange(T * reps) / 500.0,
            np.tile(glove.readings, (reps, 1)),
            glove.layout,
            np.tile(glove.labels, reps) if glove.labels is not None else None,
            {**glove.meta, "rate": 500.0},
        )
        logs.save(long_glove, tmp / "glove10min.h5", overwrite=True)
        for name, log, h5 in (
            ("demo_screw_60s", screw, "screw60.h5"),
            ("glove_52s", glove, "glove.h5"),
            ("glove_10min", long_glove, "glove10min.h5"),
        ):
            rrd = tmp / f"{name}.rrd"
            sec = _time(log, rrd, args.repeats)
            figures[f"{name}_s"] = f"{sec:.3f}"
            figures[f"{name}_frames"] = f"{log.n_frames}x{log.n_sensors}"
            figures[f"{name}_duration_s"] = f"{log.duration:.1f}"
            figures[f"{name}_h5_MB"] = f"{(tmp / h5).stat().st_size / 1e6:.2f}"
            figures[f"{name}_rrd_MB"] = f"{rrd.stat().st_size / 1e6:.2f}"

        run_pipeline(tmp / "screw60.h5", out_dir=tmp / "run", progress=False, overwrite=True)
        ex = logs.load(tmp / "run" / "exec.h5")
        seq = PrimitiveSequence.load(tmp / "run" / "primitives.json")
        rrd = tmp / "exec_screw_60s.rrd"
        t0 = time.perf_counter()
        logs.load(tmp / "run" / "exec.h5")
        figures["exec_load_s"] = f"{time.perf_counter() - t0:.3f}"
        sec = _time(ex, rrd, args.repeats, primitives=seq)
        figures["exec_screw_60s_s"] = f"{sec:.3f}"
        figures["exec_control_steps"] = str(ex.channels["tau"].shape[0])
        figures["exec_h5_MB"] = f"{(tmp / 'run' / 'exec.h5').stat().st_size / 1e6:.2f}"
        figures["exec_rrd_MB"] = f"{rrd.stat().st_size / 1e6:.2f}"
        print(" ".join(f"{k}={v}" for k, v in figures.items()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
