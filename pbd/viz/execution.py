"""An execution log's robot side in rerun: the posed scene, the contact-force arrows and the robot series.

The MuJoCo scene the execution ran in is rebuilt from the log's meta (robot, fixture, layout:
:func:`pbd.execution.video.scene_for_log`, as ``pbd replay`` does), and each recorded state
(channel ``mj_qpos``, the pad frames) is posed by forward kinematics.

Entities (world frame, decimated frames unless said otherwise)
---------------------------------------------------------------
``world/bodies/...``
    Hand and object geometry with their poses (:mod:`pbd.viz.scene_geometry`).
``world/pads``
    The replica's pads at their world positions, coloured/sized by the pad readings (instrumented
    objects only; a glove's readings are on ``sensors``).
``world/forces/{commanded,measured,target}``
    ``Arrows3D``, one per fingertip: the force on the object (channels ``force_cmd``,
    ``force_meas``, ``force_target``) times :data:`~pbd.viz.force_arrows.ARROW_SCALE` [m/N],
    its head at the contact point (channel ``contact_points``); the control step at or before
    each frame.
``robot/tau``, ``robot/q``
    Joint torques [N m] and angles [rad], every control step, one series per joint.
``robot/force/{commanded,measured,target}``
    Force magnitudes [N] per fingertip, every control step.
``labels/primitive``, ``labels/phase``
    The active primitive and the executor's phase, as state lanes.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from pbd.errors import LogFormatError
from pbd.logs import DemoLog
from pbd.viz.force_arrows import ARROW_SCALE, log_force_arrows
from pbd.viz.force_style import full_scale
from pbd.viz.scene_geometry import body_poses, log_body_poses, log_static_geometry
from pbd.viz.sensors import log_sensor_points
from pbd.viz.states import log_state_changes
from pbd.viz.timeline import decimated_frames, time_column

__all__ = ["ARROW_SCALE", "FORCE_CHANNELS", "is_execution_log", "log_execution"]

FORCE_CHANNELS = {"commanded": "force_cmd", "measured": "force_meas", "target": "force_target"}
"""Arrow/series name -> execution-log channel."""

_FORCE_COLORS = {"commanded": (60, 130, 255), "measured": (255, 120, 20), "target": (40, 200, 80)}


def is_execution_log(log: DemoLog) -> bool:
    """Tell whether the log has the robot channels and meta of a pbd execution (``mj_qpos``, ``meta['robot']``)."""
    return "mj_qpos" in log.channels and bool(log.meta.get("robot"))


def _at_frames(ctime: NDArray[np.float64], t: NDArray[np.float64]) -> NDArray[np.intp]:
    """Index of the control step at or before each time (the first one before the first step)."""
    return np.clip(np.searchsorted(ctime, t + 1e-9, side="right") - 1, 0, max(ctime.shape[0] - 1, 0))


def _series(rec: Any, rr: Any, entity: str, times: NDArray[np.float64], values: NDArray[Any], names: list[str]) -> None:
    rec.log(entity, rr.SeriesLines(names=names), static=True)
    rec.send_columns(entity, indexes=[time_column(rr, times)], columns=rr.Scalars.columns(scalars=values))


def log_execution(
    rec: Any,
    rr: Any,
    log: DemoLog,
    *,
    max_rate: float | None,
    primitive_names: dict[int, str] | None = None,
) -> dict[str, Any]:
    """Log the robot side of execution ``log`` (see the module docstring); return counts of what was logged."""
    from pbd.execution.video import scene_for_log
    from pbd.robot.mug import is_glove_layout

    if not is_execution_log(log):
        raise LogFormatError("log has no 'mj_qpos' channel or no meta 'robot': not an execution log of pbd")
    scene = scene_for_log(log)
    model = scene.model
    qpos = np.asarray(log.channels["mj_qpos"], dtype=np.float64)
    if qpos.shape[1] != model.nq:
        raise LogFormatError(f"log's mj_qpos has {qpos.shape[1]} values per frame, the rebuilt scene has nq={model.nq}")
    qtime = log.channel_times("mj_qpos")
    frames = decimated_frames(qtime, max_rate)
    t = qtime[frames]
    done: dict[str, Any] = {"frames": int(frames.size)}
    done["geoms"] = log_static_geometry(rec, rr, model)
    poses = body_poses(model, qpos[frames])
    done["bodies"] = log_body_poses(rec, rr, model, t, poses)

    if not is_glove_layout(log.layout) and scene.replica.pad_sites:
        sites = np.array([model.site(s).id for s in scene.replica.pad_sites])
        rows = np.clip(np.searchsorted(log.time, t - 1e-9), 0, log.n_frames - 1)
        log_sensor_points(
            rec,
            rr,
            "world/pads",
            log.layout,
            t,
            log.readings[rows],
            positions=poses.site_xpos[:, sites],
            scale=full_scale(log.readings, log.layout.saturation),
        )
        done["pads"] = int(sites.size)

    tips = [str(x) for x in log.meta.get("fingertips") or []]
    joints = [str(x) for x in log.meta.get("joint_names") or []]
    ch = log.channels
    if "contact_points" in ch:
        ctime = log.channel_times("contact_points")
        k = _at_frames(ctime, t)
        origins = np.asarray(ch["contact_points"], dtype=np.float64)[k]
        m = origins.shape[1]
        tips = tips if len(tips) == m else [f"tip{j}" for j in range(m)]
        for name, channel in FORCE_CHANNELS.items():
            if channel not in ch:
                continue
            f = np.asarray(ch[channel], dtype=np.float64)
            log_force_arrows(rec, rr, f"world/forces/{name}", t, origins, f[k], labels=tips, color=_FORCE_COLORS[name])
            _series(rec, rr, f"robot/force/{name}", log.channel_times(channel), np.linalg.norm(f, axis=-1), tips)
        done["arrows"] = m
    for name in ("tau", "q"):
        if name in ch:
            v = np.asarray(ch[name], dtype=np.float64)
            names = joints if len(joints) == v.shape[1] else [f"joint{j}" for j in range(v.shape[1])]
            _series(rec, rr, f"robot/{name}", log.channel_times(name), v, names)
            done[name] = v.shape
    if "primitive" in ch:
        given = primitive_names or {}
        lane = {int(i): given.get(int(i), "none" if i < 0 else f"P{int(i)}") for i in np.unique(ch["primitive"])}
        done["primitive_changes"] = log_state_changes(
            rec, rr, "labels/primitive", log.channel_times("primitive"), ch["primitive"], lane
        )
    if "phase" in ch:
        kinds = log.meta.get("phase_kinds") or []
        done["phase_changes"] = log_state_changes(
            rec, rr, "labels/phase", log.channel_times("phase"), ch["phase"], dict(enumerate(kinds))
        )
    return done
