"""Read a LeRobot v3.0 dataset back into demo logs, one :class:`~pbd.logs.DemoLog` per episode.

A dataset pbd wrote (it has ``meta/pbd.json``) comes back exactly: readings, times, labels,
layout, meta, channels and primitive sequences. A third-party dataset needs a layout and one
tactile feature (a vector or a pressure grid); its cells are mapped to the layout's sensors by
:func:`pbd.lerobot.grid.grid_sensor_cells`, its other numeric features become channels on the
frame times, its ``timestamp`` the log time, its ``fps`` the rate and its tasks the meta task.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, NamedTuple, cast

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
from numpy.typing import NDArray

from pbd._io import read_json
from pbd.errors import LayoutError, LogFormatError, ModelFormatError
from pbd.lerobot.channels import read_channels
from pbd.lerobot.columns import from_arrow
from pbd.lerobot.format import (
    DEFAULT_FEATURES,
    INFO_PATH,
    LABELS_PATH,
    NUMERIC_DTYPES,
    PBD_META_PATH,
    PBD_SCHEMA,
    SUBTASKS_PATH,
)
from pbd.lerobot.frames import ACTION_KEY, STATE_KEY, TIME_KEY
from pbd.lerobot.grid import grid_sensor_cells
from pbd.lerobot.tables import read_name_table
from pbd.logs.demo_log import DemoLog
from pbd.primitives import PrimitiveSequence
from pbd.sensing.layout import SensorLayout

__all__ = ["EpisodeVideo", "LeRobotEpisode", "read_info", "read_lerobot"]

_EPISODE_COLUMNS = ("episode_index", "length", "data/chunk_index", "data/file_index")
_PBD_COLUMNS = (TIME_KEY, "subtask_index", "label_index")


class EpisodeVideo(NamedTuple):
    """Where an episode's frames of one video feature are: ``file`` from ``start`` to ``end`` [s]."""

    file: Path
    start: float
    end: float
    shared: bool
    """Other episodes' frames are in the same file (cut it, do not copy it)."""


@dataclass(frozen=True)
class LeRobotEpisode:
    """One episode read back: its index, the log, its primitive sequence (if exported with one), its videos."""

    index: int
    log: DemoLog
    primitives: PrimitiveSequence | None
    videos: dict[str, EpisodeVideo] = field(default_factory=dict)


def _fail(msg: str) -> LogFormatError:
    return LogFormatError(msg)


def read_info(root: Path) -> dict[str, Any]:
    """``meta/info.json`` of the dataset in ``root``, checked (version, fps, features, data_path)."""
    path = root / INFO_PATH
    if not root.is_dir():
        raise _fail(f"{root}: no such folder; expected a LeRobot v3 dataset folder (with {INFO_PATH})")
    if not path.is_file():
        raise _fail(f"{path}: no such file; a LeRobot v3 dataset has {INFO_PATH} (is {root} the dataset root?)")
    info = read_json(path, "LeRobot dataset info (meta/info.json)", error=LogFormatError)
    if not isinstance(info, dict):
        raise _fail(f"{path}: expected a JSON object, got {type(info).__name__}")
    version = info.get("codebase_version")
    if not isinstance(version, str) or not version.startswith("v3"):
        hint = " (convert v2.1 datasets with lerobot's convert_dataset_v21_to_v30)" if isinstance(version, str) else ""
        raise _fail(f"{path}: field 'codebase_version' is {version!r}; pbd reads LeRobot v3 datasets ('v3.0'){hint}")
    fps = info.get("fps")
    if isinstance(fps, bool) or not isinstance(fps, int | float) or not math.isfinite(fps) or fps <= 0:
        raise _fail(f"{path}: field 'fps' is {fps!r}; expected a positive frame rate [Hz]")
    features = info.get("features")
    if not isinstance(features, dict) or not features:
        raise _fail(f"{path}: field 'features' must be an object of feature key -> {{dtype, shape, names}}")
    for key, ft in features.items():
        here = f"{path}: features[{key!r}]"
        if not isinstance(ft, dict) or "dtype" not in ft or "shape" not in ft:
            raise _fail(f"{here}: expected an object with 'dtype' and 'shape'")
        shape = ft["shape"]
        if not isinstance(shape, list) or not shape or not all(isinstance(n, int) and n > 0 for n in shape):
            raise _fail(f"{here}: 'shape' is {shape!r}; expected a list of positive integers, e.g. [16, 16]")
    for key in ("data_path",):
        if not isinstance(info.get(key), str):
            raise _fail(f"{path}: field {key!r} must be a path template like 'data/chunk-{{chunk_index:03d}}/...'")
    return info


def _read_pbd_meta(root: Path) -> dict[str, Any] | None:
    path = root / PBD_META_PATH
    if not path.is_file():
        return None
    meta = read_json(path, f"pbd's dataset metadata ({PBD_SCHEMA})", error=LogFormatError)
    if not isinstance(meta, dict) or meta.get("schema") != PBD_SCHEMA:
        got = meta.get("schema") if isinstance(meta, dict) else type(meta).__name__
        raise _fail(f"{path}: field 'schema' is {got!r}; expected {PBD_SCHEMA!r}")
    if not isinstance(meta.get("episodes"), list):
        raise _fail(f"{path}: field 'episodes' must be a list of per-episode objects")
    return meta


def _read_episodes(root: Path) -> pa.Table:
    folder = root / "meta" / "episodes"
    paths = sorted(folder.glob("*/*.parquet"))
    if not paths:
        raise _fail(f"{folder}: no episode files (chunk-XXX/file-YYY.parquet); the dataset lists no episodes")
    tables = []
    for p in paths:
        try:
            schema = pq.read_schema(p)
        except (OSError, pa.ArrowException) as exc:
            raise _fail(f"{p}: not a readable Parquet file ({exc})") from None
        missing = [c for c in _EPISODE_COLUMNS if c not in schema.names]
        if missing:
            raise _fail(f"{p}: missing column(s) {missing}; LeRobot v3 episode rows have {list(_EPISODE_COLUMNS)}")
        videos = [c for c in schema.names if c.startswith("videos/")]
        cols = [*_EPISODE_COLUMNS, *(["tasks"] if "tasks" in schema.names else []), *videos]
        t = pq.read_table(p, columns=cols)
        if "tasks" not in cols:
            t = t.append_column("tasks", pa.array([[]] * t.num_rows, type=pa.list_(pa.string())))
        tables.append(t.select([*_EPISODE_COLUMNS, "tasks", *videos]))
    try:
        return pa.concat_tables(tables, promote_options="permissive")
    except pa.ArrowException as exc:
        raise _fail(f"{folder}: episode files have incompatible columns ({exc})") from None


def _pick_feature(info: dict[str, Any], feature: str | None, pbd_meta: dict[str, Any] | None, where: Path) -> str:
    features = info["features"]
    if feature is not None:
        if feature not in features:
            raise _fail(f"{where}: has no feature {feature!r}; features are {sorted(features)}")
        return feature
    readings_feature = pbd_meta.get("readings_feature") if pbd_meta is not None else None
    if isinstance(readings_feature, str) and readings_feature in features:
        return readings_feature
    skip = set(DEFAULT_FEATURES) | {STATE_KEY, ACTION_KEY, *_PBD_COLUMNS}
    cands = [
        k
        for k, ft in features.items()
        if k.startswith("observation.") and k not in skip and ft.get("dtype") in NUMERIC_DTYPES
    ]
    if len(cands) != 1:
        raise _fail(
            f"{where}: cannot tell which feature holds the tactile readings (candidates: {cands or 'none'}); "
            "pass --feature KEY"
        )
    return cands[0]


def _data_file(root: Path, info: dict[str, Any], chunk: int, file: int) -> Path:
    try:
        rel = info["data_path"].format(chunk_index=chunk, file_index=file)
    except (KeyError, IndexError, ValueError) as exc:
        raise _fail(
            f"{root / INFO_PATH}: field 'data_path' {info['data_path']!r} is not a template of "
            f"chunk_index and file_index ({exc})"
        ) from None
    path = root / rel
    if rel.startswith("/") or ".." in Path(rel).parts:
        raise _fail(f"{root / INFO_PATH}: field 'data_path' points outside the dataset ({rel!r})")
    return path


class _FileColumns:
    """The columns of one data file as numpy arrays, each converted once."""

    def __init__(self, path: Path, table: pa.Table) -> None:
        self.path, self.table = path, table
        self.cache: dict[str, NDArray[Any]] = {}

    def __call__(self, name: str, shape: tuple[int, ...]) -> NDArray[Any]:
        if name not in self.cache:
            self.cache[name] = from_arrow(self.table.column(name), shape, f"{self.path}: column {name!r}")
        return self.cache[name]


def _channel_key(key: str) -> str:
    return key.replace("/", "_")


class _Dataset(NamedTuple):
    """What every episode of a dataset is read with: its metadata, the tactile feature, the layouts."""

    root: Path
    info: dict[str, Any]
    key: str
    """The tactile feature."""
    shape: tuple[int, ...]
    """Its shape per frame (a vector ``(N,)`` or a grid ``(H, W)``)."""
    fps: float
    pbd_episodes: dict[int, dict[str, Any]]
    """Episode index -> its entry of ``meta/pbd.json`` (empty for a dataset pbd did not write)."""
    subtask_names: dict[int, str] | None
    label_names: dict[int, str] | None
    user_layout: SensorLayout | None
    base_layout: SensorLayout
    extra: list[str]
    """Other numeric features of a third-party dataset: read as channels."""
    wanted: list[str]
    """The data columns to read besides episode_index, frame_index and timestamp."""

    @property
    def feature(self) -> dict[str, Any]:
        """The tactile feature's declaration in ``meta/info.json``."""
        return cast(dict[str, Any], self.info["features"][self.key])


def _pbd_episodes(root: Path, pbd_meta: dict[str, Any] | None) -> dict[int, dict[str, Any]]:
    """Episode index -> its entry of ``meta/pbd.json``."""
    out: dict[int, dict[str, Any]] = {}
    for i, e in enumerate(pbd_meta["episodes"] if pbd_meta is not None else []):
        if not isinstance(e, dict) or not isinstance(e.get("episode_index"), int):
            raise _fail(f"{root / PBD_META_PATH}: episodes[{i}] must be an object with an integer episode_index")
        out[e["episode_index"]] = e
    return out


def _open_dataset(root: Path, layout: SensorLayout | None, feature: str | None) -> _Dataset:
    """Read and check the dataset's metadata; pick its tactile feature and layout."""
    info = read_info(root)
    pbd_meta = _read_pbd_meta(root)
    if layout is None and pbd_meta is None:
        raise LayoutError(
            f"{root}: the dataset has no pbd layout ({PBD_META_PATH}); "
            "pass --layout L.json saying where its sensors are"
        )
    key = _pick_feature(info, feature, pbd_meta, root / INFO_PATH)
    features = info["features"]
    ft = features[key]
    if ft.get("dtype") not in NUMERIC_DTYPES:
        raise _fail(f"{root / INFO_PATH}: feature {key!r} has dtype {ft.get('dtype')!r}; expected numbers")
    shape = tuple(int(n) for n in ft["shape"])
    own = pbd_meta is not None
    pbd_eps = _pbd_episodes(root, pbd_meta)
    label_names = read_name_table(root / LABELS_PATH, "label") if "label_index" in features else None
    subtask_names = read_name_table(root / SUBTASKS_PATH, "subtask") if "subtask_index" in features and own else None
    base_layout = layout
    if base_layout is None:
        assert pbd_meta is not None
        base_layout = SensorLayout.from_dict(pbd_meta.get("layout"), where=f"{root / PBD_META_PATH}: layout")
    skip = set(DEFAULT_FEATURES) | {key, *_PBD_COLUMNS}
    extra = [] if own else [k for k, f in features.items() if k not in skip and f.get("dtype") in NUMERIC_DTYPES]
    wanted = [key, *[c for c in _PBD_COLUMNS if c in features], *extra]
    fps = float(info["fps"])
    return _Dataset(
        root, info, key, shape, fps, pbd_eps, subtask_names, label_names, layout, base_layout, extra, wanted
    )


def _video_refs(rows: list[dict[str, Any]]) -> dict[tuple[str, Any, Any], int]:
    """(video key, chunk, file) -> how many episodes have frames in that video file."""
    refs: dict[tuple[str, Any, Any], int] = {}
    for r in rows:
        for c in r:
            if c.startswith("videos/") and c.endswith("/chunk_index"):
                k = c[len("videos/") : -len("/chunk_index")]
                ref = (k, r[c], r.get(f"videos/{k}/file_index"))
                refs[ref] = refs.get(ref, 0) + 1
    return refs


def _rows_by_file(root: Path, rows: list[dict[str, Any]]) -> dict[tuple[int, int], list[dict[str, Any]]]:
    """The episode rows grouped by their data file (chunk, file), each row's columns checked."""
    by_file: dict[tuple[int, int], list[dict[str, Any]]] = {}
    for r in rows:
        for c in _EPISODE_COLUMNS:
            if not isinstance(r[c], int):
                raise _fail(f"{root / 'meta/episodes'}: episode row {r.get('episode_index')!r}: {c} is {r[c]!r}")
        by_file.setdefault((r["data/chunk_index"], r["data/file_index"]), []).append(r)
    return by_file


def _read_data_file(ds: _Dataset, chunk: int, file: int, rows: list[dict[str, Any]]) -> list[LeRobotEpisode]:
    """The episodes of ``rows`` (meta/episodes) from their data file ``chunk``, ``file``."""
    path = _data_file(ds.root, ds.info, chunk, file)
    if not path.is_file():
        raise _fail(f"{path}: no such file (episode {rows[0]['episode_index']}'s data, from meta/episodes)")
    try:
        names = pq.read_schema(path).names
    except (OSError, pa.ArrowException) as exc:
        raise _fail(f"{path}: not a readable Parquet file ({exc})") from None
    need = ["episode_index", "frame_index", "timestamp", *ds.wanted]
    missing = [c for c in need if c not in names]
    if missing:
        raise _fail(f"{path}: missing column(s) {missing} declared in {INFO_PATH} features")
    try:
        table = pq.read_table(path, columns=need)
    except (OSError, pa.ArrowException) as exc:
        raise _fail(f"{path}: cannot read columns {need} ({exc})") from None
    ep_col = from_arrow(table.column("episode_index"), (), f"{path}: column 'episode_index'")
    frame_col = from_arrow(table.column("frame_index"), (), f"{path}: column 'frame_index'")
    column = _FileColumns(path, table)
    out = []
    for r in rows:
        ep = r["episode_index"]
        idx = np.flatnonzero(ep_col == ep)
        if idx.size != r["length"]:
            raise _fail(f"{path}: episode {ep} has {idx.size} frames, meta/episodes says length {r['length']}")
        idx = idx[np.argsort(frame_col[idx], kind="stable")]
        out.append(_episode(ds, path, column, idx, r))
    return out


def read_lerobot(
    root: str | os.PathLike[str],
    *,
    layout: SensorLayout | None = None,
    feature: str | None = None,
) -> list[LeRobotEpisode]:
    """Every episode of the LeRobot v3 dataset in ``root`` as a validated DemoLog.

    Parameters
    ----------
    root : path
        The dataset folder (with ``meta/info.json``).
    layout : SensorLayout, optional
        The sensors of the tactile feature; required unless the dataset carries pbd's layout
        (``meta/pbd.json``). Given, it replaces pbd's layout (re-mapping the cells).
    feature : str, optional
        Key of the tactile feature (default: pbd's, else the only numeric ``observation.*``
        feature other than ``observation.state``).

    Returns
    -------
    list of LeRobotEpisode
        In episode order.

    Raises
    ------
    LogFormatError
        Missing or malformed metadata, files or columns, wrong shapes, or readings a log may
        not hold (NaN, negative, beyond saturation): the message names the file and the field.
    LayoutError
        The layout cannot be mapped onto the feature.
    """
    root = Path(root)
    ds = _open_dataset(root, layout, feature)
    rows = _read_episodes(root).to_pylist()
    by_file = _rows_by_file(root, rows)  # checks the index columns of every row
    refs = _video_refs(rows)
    by_ep = {r["episode_index"]: r for r in rows}
    out: list[LeRobotEpisode] = []
    for (chunk, file), eps in sorted(by_file.items()):
        out += _read_data_file(ds, chunk, file, eps)
    out = [replace(e, videos=_videos(root, ds.info, by_ep[e.index], refs)) for e in out]
    out.sort(key=lambda e: e.index)
    return out


def _videos(
    root: Path, info: dict[str, Any], row: dict[str, Any], refs: dict[tuple[str, Any, Any], int]
) -> dict[str, EpisodeVideo]:
    """The episode's video features whose file exists (a missing or malformed entry is skipped)."""
    out: dict[str, EpisodeVideo] = {}
    template = info.get("video_path")
    if not isinstance(template, str):
        return out
    for key, ft in info["features"].items():
        if ft.get("dtype") != "video":
            continue
        vals = [row.get(f"videos/{key}/{c}") for c in ("chunk_index", "file_index", "from_timestamp", "to_timestamp")]
        if not (isinstance(vals[0], int) and isinstance(vals[1], int)) or None in vals:
            continue
        try:
            rel = template.format(video_key=key, chunk_index=vals[0], file_index=vals[1])
        except (KeyError, IndexError, ValueError):
            continue
        path = root / rel
        if rel.startswith("/") or ".." in Path(rel).parts or not path.is_file():
            continue
        shared = refs.get((key, vals[0], vals[1]), 1) > 1
        start, end = cast(float, vals[2]), cast(float, vals[3])
        out[key] = EpisodeVideo(path, float(start), float(end), shared)
    return out


def _numbers(values: NDArray[Any], path: Path, name: str) -> NDArray[Any]:
    """``values`` of column ``name``, refused unless they are numbers (not strings)."""
    if values.dtype.kind not in "biuf":
        kind = "text" if values.dtype.kind in "US" else str(values.dtype)
        raise _fail(f"{path}: column {name!r} holds {kind} values; expected numbers")
    return values


def _labels(ds: _Dataset, path: Path, li: NDArray[Any]) -> NDArray[np.str_]:
    """Label names of the frames' ``label_index`` values ``li`` (-1: no label)."""
    assert ds.label_names is not None
    table = {**ds.label_names, -1: ""}
    unknown = sorted(set(np.unique(li).tolist()) - set(table))
    if unknown:
        raise _fail(f"{path}: column 'label_index' holds {unknown[0]}, not in {ds.root / LABELS_PATH}")
    uniq, inv = np.unique(li, return_inverse=True)
    return np.array([table[int(u)] for u in uniq])[inv]


class _EpisodeParts(NamedTuple):
    """An episode's meta, channels (with their own times) and primitive sequence."""

    meta: dict[str, Any]
    channels: dict[str, NDArray[Any]]
    channel_time: dict[str, NDArray[np.float64]]
    primitives: PrimitiveSequence | None


def _pbd_parts(ds: _Dataset, ep: int, entry: dict[str, Any], time: NDArray[np.float64]) -> _EpisodeParts:
    """What pbd stored of episode ``ep`` in ``meta/pbd.json`` (and the channel files it names)."""
    here = f"{ds.root / PBD_META_PATH}: episode {ep}"
    meta = entry.get("meta")
    if not isinstance(meta, dict):
        raise _fail(f"{here}: 'meta' must be an object")
    channels, ctime = read_channels(ds.root, entry.get("channels") or {}, time, here)
    primitives = None
    if entry.get("primitives") is not None:
        try:
            primitives = PrimitiveSequence.from_dict(entry["primitives"], where=here)
        except ModelFormatError as exc:
            raise _fail(str(exc)) from None
    return _EpisodeParts(meta, channels, ctime, primitives)


def _foreign_parts(
    ds: _Dataset, row: dict[str, Any], column: _FileColumns, idx: NDArray[np.intp], device: str
) -> _EpisodeParts:
    """A third-party episode's meta (from its tasks) and its other numeric features as channels."""
    raw = row.get("tasks") or []
    tasks = [raw] if isinstance(raw, str) else [t for t in raw if isinstance(t, str)]
    meta = {"device": device, "task": "; ".join(tasks), "source": f"lerobot:{ds.root}", "rate": ds.fps}
    channels: dict[str, NDArray[Any]] = {}
    for name in ds.extra:
        fshape = tuple(int(n) for n in ds.info["features"][name]["shape"])
        vals = column(name, fshape)[idx]
        channels[_channel_key(name)] = vals.reshape(len(idx)) if fshape == (1,) else vals
    if ds.subtask_names is None and "subtask_index" in ds.info["features"]:
        channels["subtask_index"] = column("subtask_index", ())[idx]
    return _EpisodeParts(meta, channels, {}, None)


def _episode(
    ds: _Dataset, path: Path, column: _FileColumns, idx: NDArray[np.intp], row: dict[str, Any]
) -> LeRobotEpisode:
    """Episode ``row`` from the frames ``idx`` (in frame order) of its data file ``path``, validated."""
    ep = int(row["episode_index"])
    entry = ds.pbd_episodes.get(ep)
    lay = ds.base_layout
    if ds.user_layout is None and entry is not None and entry.get("layout") is not None:
        lay = SensorLayout.from_dict(entry["layout"], where=f"{ds.root / PBD_META_PATH}: episode {ep} layout")
    cells = grid_sensor_cells(
        lay, ds.shape, ds.feature.get("names"), where=f"{ds.root / INFO_PATH}: feature {ds.key!r}"
    )
    values = _numbers(column(ds.key, ds.shape), path, ds.key)[idx].reshape(len(idx), -1)
    readings = values[:, cells].astype(np.float64)
    time_key = TIME_KEY if TIME_KEY in ds.info["features"] else "timestamp"
    time = _numbers(column(time_key, ()), path, time_key).astype(np.float64)[idx]
    labels = None
    if ds.label_names is not None and (entry is None or entry.get("has_labels", True)):
        labels = _labels(ds, path, column("label_index", ())[idx])
    parts = _pbd_parts(ds, ep, entry, time) if entry is not None else _foreign_parts(ds, row, column, idx, lay.name)
    log = DemoLog(
        time=time,
        readings=readings,
        layout=lay,
        labels=labels,
        meta=parts.meta,
        channels=parts.channels,
        channel_time=parts.channel_time,
    )
    log.validate(where=f"{path}: episode {ep}, feature {ds.key!r}")
    return LeRobotEpisode(ep, log, parts.primitives)
