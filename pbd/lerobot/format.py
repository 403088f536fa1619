"""The LeRobot v3.0 dataset layout, as far as pbd writes and reads it (no lerobot/torch needed).

A dataset is a folder::

    meta/info.json                              codebase_version "v3.0", fps, features, totals, path templates
    meta/stats.json                             per-feature min/max/mean/std/count over all frames
    meta/tasks.parquet                          one row per task: task (pandas index) -> task_index
    meta/episodes/chunk-000/file-000.parquet    one row per episode: episode_index, tasks, length,
                                                data/chunk_index, data/file_index, dataset_from_index,
                                                dataset_to_index, videos/<key>/..., stats/<feature>/<stat>
    data/chunk-000/file-000.parquet             one row per frame: timestamp, frame_index, episode_index,
                                                index, task_index and the features
    videos/<key>/chunk-000/file-000.mp4         the frames of a video feature

pbd's additions (ignored by LeRobot's loaders; see docs/lerobot.md): the frame columns
``pbd.time`` (exact float64 log time [s]), ``subtask_index`` and ``label_index``, the tables
``meta/subtasks.parquet`` and ``meta/labels.parquet``, ``meta/pbd.json`` (layout, units, each
episode's meta and primitives) and ``meta/pbd/channels/`` (every channel of a log on its own
time base, exactly).

Feature dtypes map to Arrow types as LeRobot's ``datasets.Features`` do: shape ``[1]`` -> a
scalar column, ``[n]`` -> ``fixed_size_list<dtype>[n]``, ``[h, w]`` -> a list of ``h`` lists of
``w`` (pbd writes ``fixed_size_list`` at every level).
"""

from __future__ import annotations

from typing import Any

__all__ = [
    "CHANNELS_DIR",
    "CODEBASE_VERSION",
    "DATA_PATH",
    "DEFAULT_FEATURES",
    "EPISODES_PATH",
    "INFO_PATH",
    "LABELS_PATH",
    "NUMERIC_DTYPES",
    "PBD_META_PATH",
    "PBD_SCHEMA",
    "STATS_PATH",
    "SUBTASKS_PATH",
    "TASKS_PATH",
    "VIDEO_PATH",
    "arrow_type",
]

CODEBASE_VERSION = "v3.0"
"""The LeRobot dataset format version pbd writes (``info.json`` ``codebase_version``)."""

PBD_SCHEMA = "pbd.lerobot/1"
"""Schema of ``meta/pbd.json``."""

INFO_PATH = "meta/info.json"
STATS_PATH = "meta/stats.json"
TASKS_PATH = "meta/tasks.parquet"
SUBTASKS_PATH = "meta/subtasks.parquet"
LABELS_PATH = "meta/labels.parquet"
PBD_META_PATH = "meta/pbd.json"
CHANNELS_DIR = "meta/pbd/channels"
EPISODES_PATH = "meta/episodes/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
DATA_PATH = "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
VIDEO_PATH = "videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4"

CHUNKS_SIZE = 1000
"""Files per chunk folder (LeRobot's default)."""
DATA_FILES_SIZE_IN_MB = 100
"""A new data file is started once the current one holds this much (an episode never spans files)."""
VIDEO_FILES_SIZE_IN_MB = 200

DEFAULT_FEATURES: dict[str, dict[str, Any]] = {
    "timestamp": {"dtype": "float32", "shape": [1], "names": None},
    "frame_index": {"dtype": "int64", "shape": [1], "names": None},
    "episode_index": {"dtype": "int64", "shape": [1], "names": None},
    "index": {"dtype": "int64", "shape": [1], "names": None},
    "task_index": {"dtype": "int64", "shape": [1], "names": None},
}
"""The bookkeeping columns every LeRobot frame has."""

NUMERIC_DTYPES = (
    "bool",
    "int8",
    "int16",
    "int32",
    "int64",
    "uint8",
    "uint16",
    "uint32",
    "uint64",
    "float16",
    "float32",
    "float64",
)
"""Feature dtypes stored as numbers (``video``, ``image`` and ``string`` are the others)."""


def arrow_type(dtype: str, shape: list[int] | tuple[int, ...]) -> Any:
    """The Arrow type of a frame column holding one value of ``dtype`` and ``shape`` per frame.

    Parameters
    ----------
    dtype : str
        A numpy dtype name from :data:`NUMERIC_DTYPES` (or ``"string"``).
    shape : sequence of int
        Feature shape; ``[1]`` is a scalar column.
    """
    import pyarrow as pa

    base = pa.string() if dtype == "string" else pa.from_numpy_dtype(dtype)
    shape = list(shape)
    if shape == [1]:
        return base
    t = base
    for n in reversed(shape):
        t = pa.list_(t, int(n))
    return t
