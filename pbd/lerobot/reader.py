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
from pathlib import Path
from typing import Any, NamedTuple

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


class LeRobotEpisode(NamedTuple):
    """One episode read back: its index, the log, its primitive sequence (if exported with one), its videos."""

    index: int
    log: DemoLog
    primitives: PrimitiveSequence | None
    videos: dict[str, EpisodeVideo] = {}  # noqa: RUF012 (a NamedTuple default, never mutated)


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
    if pbd_meta is not None and pbd_meta.get("readings_feature") in features:
        return str(pbd_meta["readings_feature"])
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

    Raises
    ------
    LogFormatError
        Missing or malformed metadata, files or columns, wrong shapes, or readings a log may
        not hold (NaN, negative, beyond saturation): the message names the file and the field.
    LayoutError
        The layout cannot be mapped onto the feature.
    """
    root = Path(root)
    info = read_info(root)
    pbd_meta = _read_pbd_meta(root)
    if layout is None and pbd_meta is None:
        raise LayoutError(
            f"{root}: the dataset has no pbd layout ({PBD_META_PATH}); "
            "pass --layout L.json saying where its sensors are"
        )
    key = _pick_feature(info, feature, pbd_meta, root / INFO_PATH)
    ft = info["features"][key]
    if ft.get("dtype") not in NUMERIC_DTYPES:
        raise _fail(f"{root / INFO_PATH}: feature {key!r} has dtype {ft.get('dtype')!r}; expected numbers")
    shape = tuple(int(n) for n in ft["shape"])
    fps = float(info["fps"])
    features = info["features"]
    own = pbd_meta is not None
    pbd_eps: dict[int, dict[str, Any]] = {}
    if own:
        assert pbd_meta is not None
        for i, e in enumerate(pbd_meta["episodes"]):
            if not isinstance(e, dict) or not isinstance(e.get("episode_index"), int):
                raise _fail(f"{root / PBD_META_PATH}: episodes[{i}] must be an object with an integer episode_index")
            pbd_eps[e["episode_index"]] = e
    subtask_names = label_names = None
    if "label_index" in features:
        label_names = read_name_table(root / LABELS_PATH, "label")
    if "subtask_index" in features and own:
        subtask_names = read_name_table(root / SUBTASKS_PATH, "subtask")
    base_layout = layout
    if base_layout is None:
        assert pbd_meta is not None
        base_layout = SensorLayout.from_dict(pbd_meta.get("layout"), where=f"{root / PBD_META_PATH}: layout")
    skip = set(DEFAULT_FEATURES) | {key, *_PBD_COLUMNS}
    extra = [] if own else [k for k, f in features.items() if k not in skip and f.get("dtype") in NUMERIC_DTYPES]
    wanted = [key, *[c for c in _PBD_COLUMNS if c in features], *extra]

    episodes = _read_episodes(root)
    rows = episodes.to_pylist()
    refs: dict[tuple[str, Any, Any], int] = {}
    for r in rows:
        for c in r:
            if c.startswith("videos/") and c.endswith("/chunk_index"):
                k = c[len("videos/") : -len("/chunk_index")]
                ref = (k, r[c], r.get(f"videos/{k}/file_index"))
                refs[ref] = refs.get(ref, 0) + 1
    by_ep = {}
    for r in rows:
        r["_video_refs"] = refs
        by_ep[r["episode_index"]] = r
    by_file: dict[tuple[int, int], list[dict[str, Any]]] = {}
    for r in rows:
        for c in _EPISODE_COLUMNS:
            if not isinstance(r[c], int):
                raise _fail(f"{root / 'meta/episodes'}: episode row {r.get('episode_index')!r}: {c} is {r[c]!r}")
        by_file.setdefault((r["data/chunk_index"], r["data/file_index"]), []).append(r)

    out: list[LeRobotEpisode] = []
    for (chunk, file), eps in sorted(by_file.items()):
        path = _data_file(root, info, chunk, file)
        if not path.is_file():
            raise _fail(f"{path}: no such file (episode {eps[0]['episode_index']}'s data, from meta/episodes)")
        try:
            names = pq.read_schema(path).names
        except (OSError, pa.ArrowException) as exc:
            raise _fail(f"{path}: not a readable Parquet file ({exc})") from None
        need = ["episode_index", "frame_index", "timestamp", *wanted]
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

        for r in eps:
            ep = r["episode_index"]
            idx = np.flatnonzero(ep_col == ep)
            if idx.size != r["length"]:
                raise _fail(f"{path}: episode {ep} has {idx.size} frames, meta/episodes says length {r['length']}")
            idx = idx[np.argsort(frame_col[idx], kind="stable")]
            out.append(
                _episode(
                    root,
                    path,
                    info,
                    key,
                    shape,
                    ft,
                    column,
                    idx,
                    r,
                    pbd_eps.get(ep),
                    layout,
                    base_layout,
                    subtask_names,
                    label_names,
                    extra,
                    fps,
                )
            )
    out = [e._replace(videos=_videos(root, info, by_ep[e.index])) for e in out]
    out.sort(key=lambda e: e.index)
    return out


def _videos(root: Path, info: dict[str, Any], row: dict[str, Any]) -> dict[str, EpisodeVideo]:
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
        shared = row["_video_refs"].get((key, vals[0], vals[1]), 1) > 1
        out[key] = EpisodeVideo(path, float(vals[2]), float(vals[3]), shared)
    return out


def _episode(
    root: Path,
    path: Path,
    info: dict[str, Any],
    key: str,
    shape: tuple[int, ...],
    ft: dict[str, Any],
    column: _FileColumns,
    idx: NDArray[np.intp],
    row: dict[str, Any],
    entry: dict[str, Any] | None,
    user_layout: SensorLayout | None,
    base_layout: SensorLayout,
    subtask_names: dict[int, str] | None,
    label_names: dict[int, str] | None,
    extra: list[str],
    fps: float,
) -> LeRobotEpisode:
    ep = int(row["episode_index"])
    where = f"{path}: episode {ep}"
    lay = base_layout
    if user_layout is None and entry is not None and entry.get("layout") is not None:
        lay = SensorLayout.from_dict(entry["layout"], where=f"{root / PBD_META_PATH}: episode {ep} layout")
    cells = grid_sensor_cells(lay, shape, ft.get("names"), where=f"{root / INFO_PATH}: feature {key!r}")
    values = column(key, shape)[idx].reshape(len(idx), -1)
    readings = values[:, cells].astype(np.float64)
    if TIME_KEY in info["features"]:
        time = column(TIME_KEY, ()).astype(np.float64)[idx]
    else:
        time = column("timestamp", ()).astype(np.float64)[idx]
    labels = None
    if label_names is not None and (entry is None or entry.get("has_labels", True)):
        li = column("label_index", ())[idx]
        table = {**label_names, -1: ""}
        unknown = sorted(set(np.unique(li).tolist()) - set(table))
        if unknown:
            raise _fail(f"{path}: column 'label_index' holds {unknown[0]}, not in {root / LABELS_PATH}")
        uniq, inv = np.unique(li, return_inverse=True)
        labels = np.array([table[int(u)] for u in uniq])[inv]
    primitives = None
    channels: dict[str, NDArray[Any]] = {}
    ctime: dict[str, NDArray[np.float64]] = {}
    if entry is not None:
        meta = entry.get("meta")
        if not isinstance(meta, dict):
            raise _fail(f"{root / PBD_META_PATH}: episode {ep}: 'meta' must be an object")
        here = f"{root / PBD_META_PATH}: episode {ep}"
        channels, ctime = read_channels(root, entry.get("channels") or {}, time, here)
        if entry.get("primitives") is not None:
            try:
                primitives = PrimitiveSequence.from_dict(entry["primitives"], where=here)
            except ModelFormatError as exc:
                raise _fail(str(exc)) from None
    else:
        raw = row.get("tasks") or []
        tasks = [raw] if isinstance(raw, str) else [t for t in raw if isinstance(t, str)]
        meta = {"device": lay.name, "task": "; ".join(tasks), "source": f"lerobot:{root}", "rate": fps}
        for name in extra:
            fshape = tuple(int(n) for n in info["features"][name]["shape"])
            vals = column(name, fshape)[idx]
            channels[_channel_key(name)] = vals.reshape(len(idx)) if fshape == (1,) else vals
        if subtask_names is None and "subtask_index" in info["features"]:
            channels["subtask_index"] = column("subtask_index", ())[idx]
    log = DemoLog(
        time=time, readings=readings, layout=lay, labels=labels, meta=meta, channels=channels, channel_time=ctime
    )
    log.validate(where=f"{where}, feature {key!r}")
    return LeRobotEpisode(ep, log, primitives)
