"""One log (demo or execution) -> one rerun recording (.rrd): the library call behind ``pbd view``.

What is logged where is listed in ``docs/viz.md``; in short, for every log: ``sensors`` (the
layout's points coloured and sized by reading), ``sensors/forces`` (their force vectors as
arrows), ``features/cfi`` and ``features/regions`` (time
series), ``labels/ground_truth`` and, with a primitive sequence, ``labels/primitives``; for an
execution log in addition the posed MuJoCo scene (``world/bodies``), the pads on the replica
(``world/pads``), force arrows (``world/forces``), robot series (``robot/...``) and the active
primitive and phase (``labels/primitive``, ``labels/phase``). Everything is on the timeline
``time`` (the log's own time [s]); per-frame data is sent in columnar batches (``send_columns``).
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pbd._io import atomic_path
from pbd.logs import DemoLog
from pbd.primitives import PrimitiveSequence
from pbd.viz._rerun import import_rerun
from pbd.viz.blueprint import make_blueprint
from pbd.viz.execution import is_execution_log, log_execution
from pbd.viz.features import log_features
from pbd.viz.force_arrows import ARROW_SCALE, log_force_arrows
from pbd.viz.force_style import full_scale
from pbd.viz.labels import log_labels, primitive_names
from pbd.viz.sensors import log_sensor_points
from pbd.viz.timeline import DEFAULT_MAX_RATE, decimated_frames

__all__ = ["APPLICATION_ID", "RecordingSummary", "write_recording"]

APPLICATION_ID = "pbd"
"""Rerun application id of every pbd recording."""


@dataclass
class RecordingSummary:
    """What :func:`write_recording` wrote.

    Attributes
    ----------
    path : Path
    kind : {"demo", "execution"}
    logged : dict
        Per part, what was logged (frame counts, series shapes, numbers of label changes, ...).
    seconds : float
        Wall time of the conversion [s].
    """

    path: Path
    kind: str
    logged: dict[str, Any] = field(default_factory=dict)
    seconds: float = 0.0


def _meta_text(log: DemoLog, kind: str, source: str | None) -> str:
    m = log.meta
    lines = [
        f"# {kind} log" + (f": `{source}`" if source else ""),
        "",
        f"- device: {m.get('device', '-')} (layout `{log.layout.name}`, {log.n_sensors} sensors, "
        f"readings in {log.layout.reading_units})",
        f"- task: {m.get('task') or '-'}, subject: {m.get('subject') or '-'}",
        f"- {log.n_frames} frames, {log.duration:.3f} s, {log.rate:g} Hz",
    ]
    if kind == "execution":
        lines.append(f"- robot: {m.get('robot')}, fixture: {m.get('fixture', '-')}")
    lines.append(f"- force arrows: {ARROW_SCALE * 1000:g} mm per N, head at the contact point")
    return "\n".join(lines) + "\n"


def write_recording(
    log: DemoLog,
    path: str | os.PathLike[str],
    *,
    primitives: PrimitiveSequence | None = None,
    max_rate: float | None = DEFAULT_MAX_RATE,
    overwrite: bool = False,
    inputs: tuple[str | os.PathLike[str], ...] = (),
    source: str | None = None,
) -> RecordingSummary:
    """Write ``log`` as a rerun recording at ``path`` (atomically; never over one of ``inputs``).

    Parameters
    ----------
    log : DemoLog
        A demo log or an execution log (recognised by its ``mj_qpos`` channel and ``meta['robot']``).
    path : path
        The .rrd to write.
    primitives : PrimitiveSequence, optional
        Adds ``labels/primitives`` (demo) / names the primitives of ``labels/primitive`` (execution).
    max_rate : float or None
        Largest rate [Hz] of the 3-D frames (sensor points, poses, arrows); time series keep
        every sample. None keeps every frame.
    overwrite : bool
        Replace an existing ``path``.
    source : str, optional
        Where the log came from (shown in the recording's ``meta`` document).
    """
    from pbd.robot.mug import is_glove_layout

    rr = import_rerun()
    start = time.perf_counter()
    kind = "execution" if is_execution_log(log) else "demo"
    logged: dict[str, Any] = {}
    with atomic_path(path, overwrite=overwrite, inputs=inputs) as tmp:
        rec = rr.RecordingStream(APPLICATION_ID)
        try:
            rec.save(str(tmp))
            for root in ("world", "sensors") if kind == "execution" else ("sensors",):  # MuJoCo's, the layouts'
                rec.log(root, rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
            rec.log("meta", rr.TextDocument(_meta_text(log, kind, source), media_type="text/markdown"), static=True)
            frames = decimated_frames(log.time, max_rate)
            scale = full_scale(log.readings, log.layout.saturation)
            logged["sensors"] = {"frames": int(frames.size), "sensors": log.n_sensors}
            logged["sensors"].update(
                log_sensor_points(rec, rr, "sensors", log.layout, log.time[frames], log.readings[frames], scale=scale)
            )
            if not is_glove_layout(log.layout):  # a glove's map is flat: its arrows would all point along -z
                logged["sensors"]["forces"] = log_force_arrows(
                    rec, rr, "sensors/forces", log.time[frames], log.layout.positions, log.forces()[frames]
                )
            logged["features"] = log_features(rec, rr, log)
            logged["labels"] = log_labels(rec, rr, log, primitives if kind == "demo" else None)
            if kind == "execution":
                logged["execution"] = log_execution(
                    rec, rr, log, max_rate=max_rate, primitive_names=primitive_names(primitives)
                )
            roots = {"sensors", *(f"features/{k}" for k in logged["features"])}
            if logged["labels"] or kind == "execution":
                roots.add("labels")
            if kind == "execution":
                roots |= {"world", "robot/force", "robot/tau"}
            rec.send_blueprint(make_blueprint(rr, roots))
        finally:
            rec.flush()
            rec.disconnect()
    return RecordingSummary(path=Path(path), kind=kind, logged=logged, seconds=time.perf_counter() - start)
