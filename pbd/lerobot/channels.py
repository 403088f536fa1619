"""Every channel of a log, exactly, beside the LeRobot frames: ``meta/pbd/channels/episode-<i>/``.

A LeRobot episode has one frame rate; an execution log's robot channels run at the control
rate on their own time base. pbd keeps them all, unresampled, in one Parquet file per time
base (``timebase-<k>.parquet``: a float64 ``time`` column [s] and one column per channel of
that base, dtype and shape kept; channels on the log's frame times have no ``time`` column).
``meta/pbd.json`` lists, per episode, each channel's file, dtype, shape and whether it has its
own time base.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
from numpy.typing import NDArray

from pbd.errors import LogFormatError
from pbd.lerobot.columns import from_arrow, to_arrow
from pbd.lerobot.format import CHANNELS_DIR
from pbd.logs.demo_log import DemoLog

__all__ = ["read_channels", "write_channels"]


def write_channels(log: DemoLog, root: Path, episode: int) -> dict[str, dict[str, Any]]:
    """Write ``log``'s channels under ``root``; return their entries for ``meta/pbd.json``."""
    if not log.channels:
        return {}
    groups: list[tuple[NDArray[np.float64] | None, list[str]]] = []
    for name in sorted(log.channels):
        ct = log.channel_time.get(name)
        for base, names in groups:
            if (base is None and ct is None) or (
                base is not None and ct is not None and base.shape == ct.shape and np.array_equal(base, ct)
            ):
                names.append(name)
                break
        else:
            groups.append((ct, [name]))
    folder = f"{CHANNELS_DIR}/episode-{episode:06d}"
    (root / folder).mkdir(parents=True, exist_ok=True)
    entries: dict[str, dict[str, Any]] = {}
    for k, (base, names) in enumerate(groups):
        rel = f"{folder}/timebase-{k}.parquet"
        cols: dict[str, pa.Array] = {}
        if base is not None:
            cols["time"] = pa.array(base)
        for name in names:
            values = log.channels[name]
            cols[name] = to_arrow(values)
            entries[name] = {
                "file": rel,
                "dtype": "string" if values.dtype.kind == "U" else values.dtype.name,
                "shape": list(values.shape[1:]),
                "own_time": base is not None,
            }
        pq.write_table(pa.table(cols), root / rel, compression="zstd", compression_level=1, use_dictionary=False)
    return entries


def read_channels(
    root: Path, entries: Any, frame_time: NDArray[np.float64], where: str
) -> tuple[dict[str, NDArray[Any]], dict[str, NDArray[np.float64]]]:
    """Channels and their time bases from the files ``entries`` (``meta/pbd.json``) name."""
    if not isinstance(entries, dict):
        raise LogFormatError(f"{where}: 'channels' must be an object of channel name -> file entry")
    tables: dict[str, pa.Table] = {}
    channels: dict[str, NDArray[Any]] = {}
    ctime: dict[str, NDArray[np.float64]] = {}
    for name, e in entries.items():
        here = f"{where}: channel {name!r}"
        if not isinstance(e, dict) or not {"file", "dtype", "shape", "own_time"} <= set(e):
            raise LogFormatError(f"{here}: entry must have file, dtype, shape, own_time")
        rel = str(e["file"])
        path = root / rel
        if rel.startswith("/") or ".." in Path(rel).parts:
            raise LogFormatError(f"{here}: file {rel!r} must be a path inside the dataset")
        if rel not in tables:
            if not path.is_file():
                raise LogFormatError(f"{path}: no such file (channel {name!r} of {where})")
            try:
                tables[rel] = pq.read_table(path)
            except (OSError, pa.ArrowException) as exc:
                raise LogFormatError(f"{path}: not a readable Parquet file ({exc})") from None
        table = tables[rel]
        for col in [name] + (["time"] if e["own_time"] else []):
            if col not in table.column_names:
                raise LogFormatError(f"{path}: missing column {col!r} (channel {name!r})")
        try:
            shape = tuple(int(n) for n in e["shape"])
            dtype = None if e["dtype"] == "string" else np.dtype(e["dtype"])
        except (TypeError, ValueError):
            raise LogFormatError(f"{here}: shape {e['shape']!r} / dtype {e['dtype']!r} are not valid") from None
        values = from_arrow(table.column(name), shape, f"{path}: column {name!r}")
        if dtype is not None:
            values = values.astype(dtype, copy=False)
        channels[name] = values
        if e["own_time"]:
            ctime[name] = from_arrow(table.column("time"), (), f"{path}: column 'time'").astype(np.float64)
        elif values.shape[0] != frame_time.shape[0]:
            raise LogFormatError(
                f"{path}: channel {name!r} has {values.shape[0]} rows, the episode {frame_time.shape[0]} frames"
            )
    return channels, ctime
