"""Write logs as a LeRobot v3.0 dataset (one episode per log) with pyarrow; no lerobot or torch needed.

See :mod:`pbd.lerobot.format` for the files and :mod:`pbd.lerobot.frames` for which feature
holds what. The dataset is built in a temporary folder beside ``out_dir`` and renamed into
place at the end, so a failure never leaves half a dataset.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
from numpy.typing import NDArray

from pbd._io import to_jsonable
from pbd.errors import ConfigError, LogFormatError, OutputExistsError
from pbd.lerobot.channels import write_channels
from pbd.lerobot.columns import to_arrow
from pbd.lerobot.format import (
    CHUNKS_SIZE,
    CODEBASE_VERSION,
    DATA_FILES_SIZE_IN_MB,
    DATA_PATH,
    DEFAULT_FEATURES,
    EPISODES_PATH,
    INFO_PATH,
    LABELS_PATH,
    PBD_META_PATH,
    PBD_SCHEMA,
    STATS_PATH,
    SUBTASKS_PATH,
    TASKS_PATH,
    VIDEO_FILES_SIZE_IN_MB,
    VIDEO_PATH,
)
from pbd.lerobot.frames import READINGS_KEY, EpisodeFrames, episode_frames, exact_readings
from pbd.lerobot.stats import FeatureStats, feature_stats, merge_stats
from pbd.lerobot.tables import write_name_table, write_tasks
from pbd.lerobot.video import MAX_VIDEO_FPS, VIDEO_KEY, encode_video, video_stats
from pbd.logs.demo_log import DemoLog
from pbd.primitives import PrimitiveSequence

__all__ = ["ExportResult", "export_lerobot"]

_ROW_GROUP_BYTES = 64 << 20
_COMPRESSION = ("zstd", 1)
_SMALL_COLUMNS = ("episode_index", "task_index", "subtask_index", "label_index")
"""Few distinct values: dictionary-encoded."""


class ExportResult(NamedTuple):
    """What :func:`export_lerobot` wrote."""

    root: Path
    n_episodes: int
    n_frames: int
    fps: int
    features: dict[str, dict[str, Any]]
    video: bool
    n_bytes: int


def _fps(log: DemoLog, where: str) -> int:
    rate = log.rate
    if not np.isfinite(rate) or rate <= 0:
        raise LogFormatError(f"{where}: has one frame and no meta 'rate'; LeRobot needs a frame rate [Hz]")
    return max(1, round(rate))


def _task(log: DemoLog) -> str:
    task = log.meta.get("task")
    if isinstance(task, str) and task.strip():
        return task.strip()
    if log.meta.get("source") == "pbd.execution":
        return f"robot execution ({log.meta.get('robot', 'robot')}) of a demonstration"
    return f"demonstration ({log.layout.name})"


def _check_out(out: Path, overwrite: bool, sources: Sequence[str | None]) -> None:
    if out.exists() and not out.is_dir():
        raise OutputExistsError(f"{out}: exists and is not a folder; give a new folder for the dataset")
    if out.is_dir() and any(out.iterdir()):
        if not overwrite:
            raise OutputExistsError(f"{out}: folder exists and is not empty; pass --force to replace the dataset")
        if not (out / INFO_PATH).is_file():
            raise OutputExistsError(
                f"{out}: folder is not a LeRobot dataset (no {INFO_PATH}); --force only replaces a dataset"
            )
        resolved = out.resolve()
        for src in sources:
            if src is not None and resolved in Path(src).resolve().parents:
                raise OutputExistsError(f"{out}: holds the input {src}; refusing to replace it")


def _features_match(ref: dict[str, dict[str, Any]], got: dict[str, dict[str, Any]], where: str) -> None:
    if set(ref) != set(got):
        raise LogFormatError(
            f"{where}: has features {sorted(got)} but the first log {sorted(ref)}; "
            "one dataset holds logs of one kind (demo or execution): export them to separate folders"
        )
    for key, ft in got.items():
        if ft["shape"] != ref[key]["shape"] or ft.get("names") != ref[key].get("names"):
            raise LogFormatError(
                f"{where}: feature {key!r} has shape {ft['shape']} (names {str(ft.get('names'))[:60]}) but the first "
                f"log {ref[key]['shape']}; one dataset holds one sensor layout and robot"
            )


def _index_of(names: list[str], table: dict[str, int], values: np.ndarray | None, n: int) -> np.ndarray:
    if values is None:
        return np.full(n, -1, dtype=np.int64)
    uniq, inverse = np.unique(values, return_inverse=True)
    codes = np.empty(len(uniq), dtype=np.int64)
    for i, name in enumerate(uniq.tolist()):
        if name == "":
            codes[i] = -1
            continue
        if name not in table:
            table[name] = len(names)
            names.append(name)
        codes[i] = table[name]
    return codes[inverse]


def _first_appearance(values: np.ndarray) -> list[str]:
    """Distinct non-empty strings of ``values`` in order of first appearance."""
    uniq, first = np.unique(values, return_index=True)
    return [str(uniq[i]) for i in np.argsort(first) if uniq[i] != ""]


def _small_ints(schema: pa.Schema, name: str) -> bool:
    """Dictionary-encode 8/16-bit integer features (at most 65536 distinct values: e.g. 8-bit glove readings).

    Parquet stores them as 32-bit integers; dictionary indices bit-packed per page take ~15 %
    less room after zstd than the plain values, at the same speed (bench/lerobot_export.py).
    """
    t = schema.field(name).type
    while pa.types.is_fixed_size_list(t):
        t = t.value_type
    return pa.types.is_integer(t) and t.bit_width <= 16


def _leaf(schema: pa.Schema, name: str) -> str:
    """Parquet path of a column's values (``x.list.element`` for a list column)."""
    t, path = schema.field(name).type, name
    while pa.types.is_fixed_size_list(t):
        t, path = t.value_type, path + ".list.element"
    return path


class _DataWriter:
    """Appends episodes to ``data/chunk-XXX/file-YYY.parquet``, starting a new file past the size limit."""

    def __init__(self, root: Path) -> None:
        self.root = root
        self.chunk, self.file = 0, 0
        self.writer: pq.ParquetWriter | None = None
        self.file_bytes = 0

    def write(self, table: pa.Table) -> tuple[int, int]:
        if self.writer is not None and self.file_bytes >= DATA_FILES_SIZE_IN_MB * (1 << 20):
            self.writer.close()
            self.writer = None
            self.file += 1
            if self.file == CHUNKS_SIZE:
                self.chunk, self.file = self.chunk + 1, 0
        if self.writer is None:
            path = self.root / DATA_PATH.format(chunk_index=self.chunk, file_index=self.file)
            path.parent.mkdir(parents=True, exist_ok=True)
            scalars = [f.name for f in table.schema if not pa.types.is_fixed_size_list(f.type)]
            self.writer = pq.ParquetWriter(
                path,
                table.schema,
                compression=_COMPRESSION[0],
                compression_level=_COMPRESSION[1],
                use_dictionary=[
                    *[c for c in _SMALL_COLUMNS if c in table.column_names],
                    *[_leaf(table.schema, c) for c in table.column_names if _small_ints(table.schema, c)],
                ],
                write_statistics=scalars,
            )
            self.file_bytes = 0
        row_bytes = max(1, table.nbytes // max(1, table.num_rows))
        self.writer.write_table(table, row_group_size=max(1024, _ROW_GROUP_BYTES // row_bytes))
        self.file_bytes += table.nbytes
        return self.chunk, self.file

    def close(self) -> None:
        if self.writer is not None:
            self.writer.close()
            self.writer = None


def _stats_columns(stats: dict[str, FeatureStats]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, st in stats.items():
        for name, value in st.to_dict().items():
            out[f"stats/{key}/{name}"] = value
    return out


def export_lerobot(
    logs: Sequence[DemoLog],
    out_dir: str | os.PathLike[str],
    *,
    sources: Sequence[str | None] | None = None,
    primitives: Sequence[PrimitiveSequence | None] | None = None,
    videos: Sequence[str | os.PathLike[str] | None] | None = None,
    overwrite: bool = False,
    validate: bool = True,
) -> ExportResult:
    """Write ``logs`` as the episodes of a LeRobot v3.0 dataset in ``out_dir``.

    Parameters
    ----------
    logs : sequence of DemoLog
        One episode each, in order; all with the same sensor names and frame rate, and all demo
        logs or all execution logs (a dataset has one set of features).
    out_dir : path
        The dataset folder (created; an existing dataset is replaced only with ``overwrite``).
    sources : sequence of str or None, optional
        The file each log was read from (kept in ``meta/pbd.json``; never overwritten).
    primitives : sequence of PrimitiveSequence or None, optional
        Each log's primitive sequence: the ``subtask_index`` of every frame.
    videos : sequence of path or None, optional
        Each log's MP4; the video feature is written when every log has one and the dataset
        is at most :data:`~pbd.lerobot.video.MAX_VIDEO_FPS`.
    overwrite : bool
        Replace an existing dataset in ``out_dir``.
    validate : bool
        Validate each log first (:meth:`DemoLog.validate`); ``False`` skips it for logs that
        :func:`pbd.logs.load` has just validated (the CLI does so).

    Returns
    -------
    ExportResult

    Raises
    ------
    LogFormatError
        A log is invalid, or the logs cannot share one dataset (sensor names, rate, features).
    OutputExistsError
        ``out_dir`` is not empty (without ``overwrite``) or is not a dataset.
    """
    logs = list(logs)
    if not logs:
        raise ConfigError("no logs to export; give at least one .h5 log")
    n = len(logs)
    sources = list(sources) if sources is not None else [None] * n
    prims = list(primitives) if primitives is not None else [None] * n
    vids = list(videos) if videos is not None else [None] * n
    for what, seq in (("sources", sources), ("primitives", prims), ("videos", vids)):
        if len(seq) != n:
            raise ConfigError(f"{len(seq)} {what} for {n} logs; give one per log")
    where = [s or f"log {i}" for i, s in enumerate(sources)]
    out = Path(out_dir)
    _check_out(out, overwrite, sources)

    fps = None
    dtype = None
    stored: list[np.ndarray] = []
    for i, log in enumerate(logs):
        if validate:
            log.validate(where=where[i])
        f = _fps(log, where[i])
        if fps is None:
            fps = f
        elif f != fps:
            raise LogFormatError(
                f"{where[i]}: frame rate {log.rate:g} Hz differs from the first log's {fps} Hz; "
                "a LeRobot dataset has one fps: export logs of different rates to separate folders"
            )
        if log.layout.names != logs[0].layout.names:
            raise LogFormatError(
                f"{where[i]}: layout {log.layout.name!r} has other sensors than the first log's "
                f"{logs[0].layout.name!r}; one dataset holds one sensor layout"
            )
        stored.append(exact_readings(log.readings))
        dtype = stored[-1].dtype if dtype is None else np.result_type(dtype, stored[-1].dtype)
    assert fps is not None and dtype is not None
    use_video = all(v is not None for v in vids) and fps <= MAX_VIDEO_FPS

    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".tmp", dir=out.parent))
    except OSError as exc:
        raise ConfigError(f"{out}: cannot write there ({exc.strerror}); choose a writable folder") from None
    try:
        stored = [r if r.dtype == dtype else r.astype(dtype) for r in stored]
        result = _write(tmp, logs, stored, sources, prims, vids if use_video else [None] * n, fps, where)
        if out.exists():
            shutil.rmtree(out)
        os.replace(tmp, out)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    return result._replace(root=out)


class _NameTable:
    """Names in order of first use (tasks, subtasks, labels): a name's index is its row in the table."""

    def __init__(self) -> None:
        self.names: list[str] = []
        self.index: dict[str, int] = {}

    def add(self, name: str) -> int:
        """The index of ``name``, appended at the end if new."""
        if name not in self.index:
            self.index[name] = len(self.names)
            self.names.append(name)
        return self.index[name]

    def codes(self, values: NDArray[np.str_] | None, n: int) -> NDArray[np.int64]:
        """The index of each of the ``n`` frames' names (-1 for ``""`` or no ``values``)."""
        return _index_of(self.names, self.index, values, n)


@dataclass
class _Catalog:
    """What the episodes written so far add to the dataset's meta files."""

    has_subtasks: bool
    """Some episode has subtasks (a primitive per frame): every episode gets a ``subtask_index``."""
    has_labels: bool
    """Some episode has ground-truth labels: every episode gets a ``label_index``."""
    tasks: _NameTable = field(default_factory=_NameTable)
    subtasks: _NameTable = field(default_factory=_NameTable)
    labels: _NameTable = field(default_factory=_NameTable)
    episode_rows: list[dict[str, Any]] = field(default_factory=list)
    """One row of ``meta/episodes`` per episode."""
    episode_meta: list[dict[str, Any]] = field(default_factory=list)
    """One entry of ``meta/pbd.json`` ``episodes`` per episode."""
    stats: dict[str, list[FeatureStats]] = field(default_factory=dict)
    """Feature key -> the statistics of each episode."""
    video_info: dict[str, Any] | None = None
    n_frames: int = 0

    def add_stats(self, stats: dict[str, FeatureStats]) -> None:
        for key, st in stats.items():
            self.stats.setdefault(key, []).append(st)


def _episode_columns(
    log: DemoLog, fr: EpisodeFrames, i: int, offset: int, task_index: int, cat: _Catalog
) -> dict[str, NDArray[Any]]:
    """The data columns of episode ``i``: its features, then LeRobot's index columns."""
    t = log.n_frames
    cols: dict[str, NDArray[Any]] = dict(fr.columns)
    cols["timestamp"] = (log.time - log.time[0]).astype(np.float32)
    cols["frame_index"] = np.arange(t, dtype=np.int64)
    cols["episode_index"] = np.full(t, i, dtype=np.int64)
    cols["index"] = np.arange(offset, offset + t, dtype=np.int64)
    cols["task_index"] = np.full(t, task_index, dtype=np.int64)
    if cat.has_subtasks:
        cols["subtask_index"] = cat.subtasks.codes(fr.subtasks, t)
    if cat.has_labels:
        cols["label_index"] = cat.labels.codes(log.labels, t)
    return cols


def _episode_video(root: Path, i: int, video: Any, log: DemoLog, cat: _Catalog) -> tuple[FeatureStats, dict[str, Any]]:
    """Encode episode ``i``'s MP4 into the dataset: its statistics and its ``videos/...`` episode columns."""
    t = log.n_frames
    vchunk, vfile = divmod(i, CHUNKS_SIZE)
    rel = VIDEO_PATH.format(video_key=VIDEO_KEY, chunk_index=vchunk, file_index=vfile)
    info = encode_video(Path(video), root / rel, log.rate, t)
    cat.video_info = cat.video_info or info
    row = {
        f"videos/{VIDEO_KEY}/chunk_index": vchunk,
        f"videos/{VIDEO_KEY}/file_index": vfile,
        f"videos/{VIDEO_KEY}/from_timestamp": 0.0,
        f"videos/{VIDEO_KEY}/to_timestamp": float(t) / log.rate,
    }
    return video_stats(root / rel, t), row


class _EpisodeInputs(NamedTuple):
    """What one episode is written from besides its log and frames."""

    source: str | None
    primitives: PrimitiveSequence | None
    video: Any
    first_layout: dict[str, Any]
    """The first log's layout (``to_dict``): another layout is kept in the episode's entry."""


def _write_episode(
    root: Path, data: _DataWriter, i: int, log: DemoLog, fr: EpisodeFrames, ep: _EpisodeInputs, cat: _Catalog
) -> None:
    """Write episode ``i``'s data rows (and video, channels) and add it to ``cat``."""
    t, offset = log.n_frames, cat.n_frames
    task = _task(log)
    cols = _episode_columns(log, fr, i, offset, cat.tasks.add(task), cat)
    chunk, file = data.write(pa.table({k: to_arrow(v) for k, v in cols.items()}))
    stats = {k: feature_stats(v) for k, v in cols.items()}
    cat.add_stats(stats)
    row: dict[str, Any] = {
        "episode_index": i,
        "tasks": [task],
        "length": t,
        "data/chunk_index": chunk,
        "data/file_index": file,
        "dataset_from_index": offset,
        "dataset_to_index": offset + t,
    }
    if ep.video is not None:
        stats[VIDEO_KEY], video_row = _episode_video(root, i, ep.video, log, cat)
        cat.stats.setdefault(VIDEO_KEY, []).append(stats[VIDEO_KEY])
        row.update(video_row)
    row["meta/episodes/chunk_index"] = 0
    row["meta/episodes/file_index"] = 0
    row.update(_stats_columns(stats))
    cat.episode_rows.append(row)
    entry: dict[str, Any] = {
        "episode_index": i,
        "source": ep.source,
        "meta": log.meta,
        "has_labels": log.labels is not None,
        "subtask_names": None if fr.subtasks is None else _first_appearance(fr.subtasks),
        "primitives": None if ep.primitives is None else ep.primitives.to_dict(),
        "channels": write_channels(log, root, i),
    }
    if log.layout.to_dict() != ep.first_layout:
        entry["layout"] = log.layout.to_dict()
    cat.episode_meta.append(entry)
    cat.n_frames = offset + t


def _write_json(root: Path, rel: str, obj: Any) -> None:
    try:
        text = json.dumps(to_jsonable(obj), indent=2, allow_nan=False) + "\n"
    except (TypeError, ValueError) as exc:
        raise LogFormatError(f"{rel}: a log's meta cannot be stored as strict JSON ({exc})") from None
    (root / rel).write_text(text, encoding="utf-8")


def _write_meta(root: Path, logs: list[DemoLog], first: EpisodeFrames, fps: int, cat: _Catalog) -> dict[str, Any]:
    """Write ``meta/``: episodes, tasks, subtasks, labels, info, stats and pbd.json; the features declared."""
    any_subtask, any_label = cat.has_subtasks, cat.has_labels
    features: dict[str, dict[str, Any]] = dict(first.features)
    for extra in (["subtask_index"] if any_subtask else []) + (["label_index"] if any_label else []):
        features[extra] = {"dtype": "int64", "shape": [1], "names": None}
    if cat.video_info is not None:
        features[VIDEO_KEY] = cat.video_info
    features.update(DEFAULT_FEATURES)
    units: dict[str, Any] = {**first.units, "timestamp": "s"}
    (root / "meta").mkdir(parents=True, exist_ok=True)
    ep_path = root / EPISODES_PATH.format(chunk_index=0, file_index=0)
    ep_path.parent.mkdir(parents=True, exist_ok=True)
    pq.write_table(pa.Table.from_pylist(cat.episode_rows), ep_path, compression="snappy")
    write_tasks(cat.tasks.names, root / TASKS_PATH)
    if any_subtask:
        write_name_table(cat.subtasks.names, "subtask", root / SUBTASKS_PATH)
    if any_label:
        write_name_table(cat.labels.names, "label", root / LABELS_PATH)
    info = {
        "codebase_version": CODEBASE_VERSION,
        "robot_type": logs[0].meta.get("robot") if isinstance(logs[0].meta.get("robot"), str) else None,
        "total_episodes": len(logs),
        "total_frames": cat.n_frames,
        "total_tasks": len(cat.tasks.names),
        "chunks_size": CHUNKS_SIZE,
        "data_files_size_in_mb": DATA_FILES_SIZE_IN_MB,
        "video_files_size_in_mb": VIDEO_FILES_SIZE_IN_MB,
        "fps": fps,
        "splits": {"train": f"0:{len(logs)}"},
        "data_path": DATA_PATH,
        "video_path": VIDEO_PATH if cat.video_info is not None else None,
        "features": features,
    }
    pbd_meta = {
        "schema": PBD_SCHEMA,
        "readings_feature": READINGS_KEY,
        "layout": logs[0].layout.to_dict(),
        "units": units,
        "subtasks": "meta/subtasks.parquet" if any_subtask else None,
        "labels": "meta/labels.parquet" if any_label else None,
        "episodes": cat.episode_meta,
    }
    _write_json(root, INFO_PATH, info)
    _write_json(root, STATS_PATH, {k: merge_stats(v).to_dict() for k, v in cat.stats.items()})
    _write_json(root, PBD_META_PATH, pbd_meta)
    return features


def _write(
    root: Path,
    logs: list[DemoLog],
    stored: list[NDArray[Any]],
    sources: list[str | None],
    prims: Sequence[PrimitiveSequence | None],
    vids: list[Any],
    fps: int,
    where: list[str],
) -> ExportResult:
    frames_all: list[EpisodeFrames] = []
    for i, log in enumerate(logs):
        fr = episode_frames(log, stored[i], prims[i])
        if frames_all:
            _features_match(frames_all[0].features, fr.features, where[i])
        frames_all.append(fr)
    first_layout = logs[0].layout.to_dict()
    cat = _Catalog(
        has_subtasks=any(fr.subtasks is not None for fr in frames_all),
        has_labels=any(log.labels is not None for log in logs),
    )
    data = _DataWriter(root)
    try:
        for i, (log, fr) in enumerate(zip(logs, frames_all, strict=True)):
            ep = _EpisodeInputs(sources[i], prims[i], vids[i], first_layout)
            _write_episode(root, data, i, log, fr, ep, cat)
    finally:
        data.close()
    features = _write_meta(root, logs, frames_all[0], fps, cat)
    n_bytes = sum(p.stat().st_size for p in root.rglob("*") if p.is_file())
    return ExportResult(root, len(logs), cat.n_frames, fps, features, cat.video_info is not None, n_bytes)
