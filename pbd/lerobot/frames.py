"""One log as the frames of one LeRobot episode: which feature holds what (the mapping of docs/lerobot.md).

* ``observation.tactile`` (T, N): the log's readings, ``names`` = the layout's sensor names, in
  the smallest dtype that holds them exactly (uint8 for an 8-bit glove, float32 when every value
  is a float32, else float64);
* ``observation.state`` (T, n + 3M) float32, execution logs: joint angles ``q`` [rad] then the
  measured fingertip contact forces ``force_meas`` [N] (x, y, z per fingertip), the control step
  at or before each frame (zero-order hold);
* ``action`` (T, n) float32, execution logs: the commanded joint torques ``tau`` [N m];
* ``pbd.time`` float64: the exact log time [s] (``timestamp`` is float32 from the episode start);
* subtask names per frame: the primitive of each frame, from a primitive sequence
  (``--primitives``) or from an execution log's ``primitive`` channel.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pbd.logs.demo_log import DemoLog
from pbd.primitives import PrimitiveSequence

__all__ = ["ACTION_KEY", "READINGS_KEY", "STATE_KEY", "TIME_KEY", "EpisodeFrames", "episode_frames", "exact_readings"]

READINGS_KEY = "observation.tactile"
STATE_KEY = "observation.state"
ACTION_KEY = "action"
TIME_KEY = "pbd.time"


@dataclass
class EpisodeFrames:
    """The feature columns of one episode.

    Attributes
    ----------
    columns : dict of str -> ndarray (T, *shape)
        Feature key -> values.
    features : dict of str -> dict
        Feature key -> LeRobot declaration ``{"dtype", "shape", "names"}``.
    units : dict of str -> str or list of str
        Feature key -> units (one per element where they differ).
    subtasks : ndarray of str (T,) or None
        Subtask name of each frame (``""``: none).
    """

    columns: dict[str, NDArray[Any]] = field(default_factory=dict)
    features: dict[str, dict[str, Any]] = field(default_factory=dict)
    units: dict[str, Any] = field(default_factory=dict)
    subtasks: NDArray[np.str_] | None = None


def exact_readings(readings: NDArray[np.float64]) -> NDArray[Any]:
    """``readings`` in the smallest dtype that holds them exactly: an integer type, float32, or float64.

    Same choice as the HDF5 log's :func:`~pbd.logs.hdf5.storage_dtype` for integer-valued
    readings (uint8 for an 8-bit glove), plus float32 when every value is a float32. Costs two
    reductions (min, max), one cast and one comparison: no float64 temporaries.
    """
    lo, hi = float(readings.min(initial=np.inf)), float(readings.max(initial=-np.inf))
    if np.isfinite(lo) and np.isfinite(hi):
        kinds = (np.uint8, np.uint16, np.uint32) if lo >= 0 else (np.int8, np.int16, np.int32)
        for kind in kinds:
            info = np.iinfo(kind)
            if info.min <= lo and hi <= info.max:
                cast = readings.astype(kind)
                if np.array_equal(cast, readings):
                    return cast
                break
    cast32 = readings.astype(np.float32)
    return cast32 if np.array_equal(cast32, readings) else readings


def _hold(channel_time: NDArray[np.float64], values: NDArray[Any], t: NDArray[np.float64]) -> NDArray[Any]:
    """``values`` of the last step at or before each time ``t`` (the first step before it starts)."""
    idx = np.searchsorted(channel_time, t, side="right") - 1
    return values[np.clip(idx, 0, len(channel_time) - 1)]


def _names(meta: dict[str, Any], key: str, n: int, prefix: str) -> list[str]:
    names = meta.get(key)
    if isinstance(names, list) and len(names) == n and all(isinstance(x, str) for x in names):
        return list(names)
    return [f"{prefix}{i}" for i in range(n)]


def _robot_features(log: DemoLog, frames: EpisodeFrames) -> None:
    ch = log.channels
    t = log.time
    if "q" in ch and ch["q"].ndim == 2 and ch["q"].shape[0]:
        q = _hold(log.channel_times("q"), ch["q"], t)
        joints = _names(log.meta, "joint_names", q.shape[1], "joint")
        parts, names, units = [q], [f"q.{j}" for j in joints], ["rad"] * q.shape[1]
        fm = ch.get("force_meas")
        if fm is not None and fm.ndim == 3 and fm.shape[2] == 3 and fm.shape[0]:
            f = _hold(log.channel_times("force_meas"), fm, t).reshape(len(t), -1)
            tips = _names(log.meta, "fingertips", fm.shape[1], "tip")
            parts.append(f)
            names += [f"force_meas.{tip}.{ax}" for tip in tips for ax in "xyz"]
            units += ["N"] * f.shape[1]
        state = np.concatenate(parts, axis=1).astype(np.float32)
        frames.columns[STATE_KEY] = state
        frames.features[STATE_KEY] = {"dtype": "float32", "shape": [state.shape[1]], "names": names}
        frames.units[STATE_KEY] = units
    if "tau" in ch and ch["tau"].ndim == 2 and ch["tau"].shape[0]:
        tau = _hold(log.channel_times("tau"), ch["tau"], t).astype(np.float32)
        joints = _names(log.meta, "joint_names", tau.shape[1], "joint")
        frames.columns[ACTION_KEY] = tau
        names = [f"tau.{j}" for j in joints]
        frames.features[ACTION_KEY] = {"dtype": "float32", "shape": [tau.shape[1]], "names": names}
        frames.units[ACTION_KEY] = "N m"


def primitive_name(seq: PrimitiveSequence, pid: int) -> str:
    """Subtask name of primitive ``pid``: its ground-truth label if it has one, else ``primitive <id> (<kind>)``."""
    p = seq.primitive(pid)
    return p.label if p.label else f"primitive {pid} ({p.kind})"


def _subtasks(log: DemoLog, primitives: PrimitiveSequence | None) -> NDArray[np.str_] | None:
    if primitives is not None:
        ids = primitives.frame_labels(log.time)
        names = {int(i): primitive_name(primitives, int(i)) for i in np.unique(ids)}
        return np.array([names[int(i)] for i in ids]) if len(names) > 1 else np.full(len(ids), names[int(ids[0])])
    if "primitive" in log.channels and log.channels["primitive"].ndim == 1 and log.channels["primitive"].size:
        ids = _hold(log.channel_times("primitive"), log.channels["primitive"], log.time).astype(np.int64)
        uniq = np.unique(ids)
        table = np.array(["" if i < 0 else f"primitive {int(i)}" for i in uniq])
        return table[np.searchsorted(uniq, ids)]
    return None


def episode_frames(log: DemoLog, readings: NDArray[Any], primitives: PrimitiveSequence | None = None) -> EpisodeFrames:
    """The feature columns of ``log`` (validated), its readings given in their storage dtype.

    Parameters
    ----------
    log : DemoLog
        A demo or execution log.
    readings : ndarray (T, N)
        ``log.readings`` in the dtype to store (see :func:`exact_readings`; must hold them exactly).
    primitives : PrimitiveSequence, optional
        The log's primitive sequence: the subtask of each frame.
    """
    frames = EpisodeFrames()
    lay = log.layout
    frames.columns[READINGS_KEY] = readings
    frames.features[READINGS_KEY] = {"dtype": readings.dtype.name, "shape": [lay.n_sensors], "names": list(lay.names)}
    frames.units[READINGS_KEY] = lay.reading_units
    frames.columns[TIME_KEY] = log.time
    frames.features[TIME_KEY] = {"dtype": "float64", "shape": [1], "names": None}
    frames.units[TIME_KEY] = "s"
    _robot_features(log, frames)
    frames.subtasks = _subtasks(log, primitives)
    return frames
