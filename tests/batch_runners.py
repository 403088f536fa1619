"""Item runners for the batch-engine tests (same signature as pbd.pipeline.run_pipeline).

Importable by worker processes because the tests put this folder on PYTHONPATH.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path


def echo(input_path, *, out_dir, seed=0, progress=False, robot="r", method="m", k=2, controller_params=None, **kw):
    """Record the call, optionally sleep, fail for k == 99; return a deterministic fake report summary."""
    marker_dir = os.environ.get("PBD_TEST_MARKERS")
    if marker_dir:
        with open(Path(marker_dir) / "calls.log", "a", encoding="utf-8") as fh:
            fh.write(f"{Path(input_path).stem} {robot} {k} {os.getpid()}\n")
    sleep = float((controller_params or {}).get("sleep", 0.0))
    if sleep:
        time.sleep(sleep)
    if k == 99:
        raise ValueError("k=99 is not a valid number of primitives")
    out = Path(out_dir)
    out.mkdir(parents=True)
    size = Path(input_path).stat().st_size
    summary = {
        "force_rms_rel_steady": round(0.001 * size + 0.01 * k, 6),
        "cfi_rel_error_max": 0.05,
        "roundtrip_agreement": 1.0 - 0.01 * k,
        "same_order": True,
        "fallbacks": 0,
        "nonfinite_torques": 0,
        "wall_time_s": time.perf_counter() % 1.0,
        "realtime_factor": 10.0 + time.perf_counter() % 1.0,
        "status": "pass",
        "seed": seed,
        "robot": robot,
    }
    (out / "report.json").write_text(json.dumps({"summary": summary}))
    return summary


def report_writer(input_path, *, out_dir, seed=0, progress=False, k=2, **kw):
    """Like run_pipeline: writes report/report.json + report.md naming files in out_dir; fails its
    thresholds for k == 3 (``passed`` False) and passes otherwise."""
    out = Path(out_dir)
    (out / "report").mkdir(parents=True)
    (out / "exec.h5").write_bytes(b"h5")
    report = {
        "schema": "pbd.report/2",
        "inputs": {"demo": str(input_path), "execution": str(out / "exec.h5")},
        "summary": {"force_rms_rel_target": 0.01 * k},
    }
    (out / "report" / "report.json").write_text(json.dumps(report))
    (out / "report" / "report.md").write_text(f"execution: `{out / 'exec.h5'}`\n")
    return {
        "force_rms_rel_target": 0.01 * k,
        "passed": k != 3,
        "paths": {"execution": str(out / "exec.h5"), "report_json": str(out / "report" / "report.json")},
    }
