"""The native demo-log file: HDF5 (via h5py), schema ``pbd.demo/1``.

Layout of a file (every name below is fixed by the schema; see docs/formats.md)::

    /                      attrs: schema = "pbd.demo/1", n_frames, n_sensors, reading_units
    /time                  (T,) float64 [s]
    /readings              (T, N) smallest unsigned (or signed) integer type that holds them
                           exactly when they are integer-valued (8-bit glove, Tekscan raw),
                           else float64; always restored as float64. attrs: units
    /labels                (T,) UTF-8 fixed-length strings, only if the log has labels
    /layout                (L,) uint8: the UTF-8 bytes of the pbd.layout/1 JSON document
    /meta                  (M,) uint8: the UTF-8 bytes of the meta JSON object
    /channels/<name>/data  (T_c, ...) a channel's values (dtype kept)
    /channels/<name>/time  (T_c,) float64 [s], only for a channel with its own time base
                           (channels with equal time bases share one dataset: hard links)

Every dataset is gzip-compressed with the shuffle filter. Files are byte-deterministic: the
same log saved twice gives identical bytes (no timestamps, fixed library version bounds).
Writes are atomic (:func:`pbd._io.atomic_path`): a crash never leaves half a file.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import h5py
import numpy as np
from numpy.typing import NDArray

from pbd._io import atomic_path, to_jsonable
from pbd.errors import LayoutError, LogFormatError, shorten
from pbd.logs.demo_log import DemoLog
from pbd.sensing.layout import SensorLayout

__all__ = ["DEMO_SCHEMA", "load", "save", "storage_dtype"]

DEMO_SCHEMA = "pbd.demo/1"
"""Schema string stored in the root attribute ``schema``."""

_LIBVER = ("earliest", "v110")
"""Fixed HDF5 format bounds: readable by HDF5 >= 1.8, and the same bytes whatever h5py's default."""
_GZIP_LEVEL = 4
_REQUIRED = ("time", "readings", "layout", "meta")


def storage_dtype(values: NDArray[np.float64]) -> np.dtype[Any]:
    """Smallest integer dtype holding ``values`` exactly if they are integer-valued, else float64.

    Non-negative values get an unsigned type (uint8 for 8-bit glove / Tekscan raw readings).
    """
    if values.size == 0 or not np.all(np.isfinite(values)) or not np.array_equal(values, np.rint(values)):
        return np.dtype(np.float64)
    lo, hi = float(values.min()), float(values.max())
    kinds = (np.uint8, np.uint16, np.uint32) if lo >= 0 else (np.int8, np.int16, np.int32)
    for kind in kinds:
        info = np.iinfo(kind)
        if info.min <= lo and hi <= info.max:
            return np.dtype(kind)
    return np.dtype(np.float64)


def _json_bytes(obj: Any, what: str, where: str) -> NDArray[np.uint8]:
    try:
        text = json.dumps(to_jsonable(obj), ensure_ascii=False, separators=(",", ":"))
    except (TypeError, ValueError) as exc:
        raise LogFormatError(f"{where}: {what} cannot be stored as JSON ({exc})") from None
    return np.frombuffer(text.encode("utf-8"), dtype=np.uint8)


def _create(group: h5py.Group, name: str, data: NDArray[Any]) -> h5py.Dataset:
    """A compressed, timestamp-free dataset (compression needs chunks: skipped for empty/scalar data)."""
    kw: dict[str, Any] = {"track_times": False}
    if data.size > 0 and data.ndim > 0:
        kw.update(compression="gzip", compression_opts=_GZIP_LEVEL, shuffle=True)
    return group.create_dataset(name, data=data, **kw)


def _channel_array(name: str, values: NDArray[Any], where: str) -> NDArray[Any]:
    if values.dtype.kind in "biuf":
        return values
    if values.dtype.kind == "U":
        enc = np.char.encode(values, "utf-8")
        return enc.astype(f"S{max(1, enc.dtype.itemsize)}")
    raise LogFormatError(
        f"{where}: channel {name!r} has dtype {values.dtype}; channels must be numbers, booleans or strings"
    )


def save(
    log: DemoLog,
    path: str | os.PathLike[str],
    *,
    overwrite: bool = False,
    inputs: Iterable[str | os.PathLike[str]] = (),
) -> Path:
    """Validate ``log`` and write it to ``path`` as a ``pbd.demo/1`` HDF5 file (atomically).

    Parameters
    ----------
    log : DemoLog
        The log; it is validated first (an invalid log is never written).
    path : path
        Output file.
    overwrite : bool
        Replace an existing file (``--force``); without it an existing output raises.
    inputs : paths
        Files the log was read from (e.g. the CSV of an import): never overwritten, even
        with ``overwrite``.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    OutputExistsError
        ``path`` exists (and not ``overwrite``) or is an input.
    LogFormatError
        The log is invalid or holds something that cannot be stored.
    """
    out = Path(path)
    where = str(out)
    log.validate(where=f"{where} (log to save)")
    for name in log.channels:
        if not name or "/" in name or name in (".", ".."):
            raise LogFormatError(f"{where}: channel name {name!r} is not valid (no '/', not empty)")
    layout_bytes = _json_bytes(log.layout.to_dict(), "the layout", where)
    meta_bytes = _json_bytes(log.meta, "meta", where)
    readings = log.readings.astype(storage_dtype(log.readings))
    with atomic_path(out, overwrite=overwrite, inputs=inputs) as tmp:
        with h5py.File(tmp, "w", libver=_LIBVER) as f:
            f.attrs["schema"] = DEMO_SCHEMA
            f.attrs["n_frames"] = np.int64(log.n_frames)
            f.attrs["n_sensors"] = np.int64(log.n_sensors)
            f.attrs["reading_units"] = log.layout.reading_units
            _create(f, "time", log.time)
            ds = _create(f, "readings", readings)
            ds.attrs["units"] = log.layout.reading_units
            if log.labels is not None:
                enc = np.char.encode(log.labels.astype(str), "utf-8")
                lab = _create(f, "labels", enc.astype(f"S{max(1, enc.dtype.itemsize)}"))
                lab.attrs["encoding"] = "utf-8"
            _create(f, "layout", layout_bytes).attrs["content"] = "pbd.layout/1 JSON, UTF-8"
            _create(f, "meta", meta_bytes).attrs["content"] = "JSON object, UTF-8"
            if log.channels:
                ch = f.create_group("channels")
                written: list[tuple[NDArray[np.float64], h5py.Dataset]] = []
                for name in sorted(log.channels):
                    g = ch.create_group(name)
                    _create(g, "data", _channel_array(name, log.channels[name], where))
                    if name in log.channel_time:
                        ct = log.channel_time[name]
                        same = next((d for t, d in written if t.shape == ct.shape and np.array_equal(t, ct)), None)
                        if same is not None:
                            g["time"] = same  # hard link: one copy of a shared time base
                        else:
                            written.append((ct, _create(g, "time", ct)))
    return out


MAX_ELEMENTS = 2**28
"""Smallest cap on a dataset :func:`load` reads, in elements (2**28 float64 = 2 GiB). The cap in force is
the larger of this and the elements whose float64 copy takes half the machine's physical memory (a 1-hour
500 Hz × 360 glove log, 6.5e8 elements, loads on a 24 GiB machine); a file declaring more is refused
before anything is allocated. ``PBD_MAX_ELEMENTS`` sets the cap outright."""

MAX_JSON_BYTES = 64 * 2**20
"""Largest ``/layout`` or ``/meta`` document [bytes]."""

_NUMERIC = "fiub"


def _physical_memory() -> int:
    """Physical memory of this machine [bytes], 0 where the OS does not say."""
    try:
        return int(os.sysconf("SC_PHYS_PAGES")) * int(os.sysconf("SC_PAGE_SIZE"))
    except (AttributeError, OSError, ValueError):
        return 0


def _max_elements() -> int:
    """The dataset-size cap in force (:data:`MAX_ELEMENTS`)."""
    try:
        return int(os.environ["PBD_MAX_ELEMENTS"])
    except (KeyError, ValueError):
        return max(MAX_ELEMENTS, _physical_memory() // 16)


def _dataset(
    group: h5py.Group,
    name: str,
    where: str,
    *,
    kinds: str = _NUMERIC,
    ndim: tuple[int, ...] | None = None,
    limit: int | None = None,
) -> NDArray[Any]:
    """Read ``group[name]`` after checking, without reading data, what it is.

    A link to another file, a dangling soft link, a group, a dtype of another kind (strings,
    compound records where numbers are expected), another rank or more than ``limit`` elements
    is refused; a chunk that cannot be decoded (corrupt or truncated file) too.
    """
    path = f"{group.name.rstrip('/')}/{name}"
    link = group.get(name, getlink=True)
    if isinstance(link, h5py.ExternalLink):
        raise LogFormatError(
            f"{where}: {path} is a link to another file ({shorten(link.filename)}:{shorten(link.path)}); "
            "a pbd.demo/1 log holds its own data (external links are not followed)"
        )
    try:
        obj = group.get(name)
    except (KeyError, OSError, RuntimeError, ValueError) as exc:
        raise LogFormatError(f"{where}: {path} cannot be opened ({shorten(str(exc), 120)})") from None
    if obj is None:
        target = (
            f" (a soft link to {shorten(link.path)}, which does not exist)" if isinstance(link, h5py.SoftLink) else ""
        )
        raise LogFormatError(f"{where}: {path} is missing{target}")
    if not isinstance(obj, h5py.Dataset):
        raise LogFormatError(f"{where}: {path} is a {type(obj).__name__.lower()}, expected a dataset")
    dt = obj.dtype
    if dt.kind not in kinds or dt.fields is not None or dt.subdtype is not None:
        want = {"fiub": "numbers", "SOU": "strings", "fiubSOU": "numbers or strings"}.get(kinds, kinds)
        raise LogFormatError(f"{where}: {path} has dtype {shorten(str(dt))}, expected {want}")
    if obj.shape is None:
        raise LogFormatError(f"{where}: {path} is an empty (null-space) dataset, expected data")
    if ndim is not None and len(obj.shape) not in ndim:
        dims = " or ".join(f"{d}-D" for d in ndim)
        raise LogFormatError(f"{where}: {path} has shape {obj.shape}, expected a {dims} array")
    n = int(np.prod(obj.shape, dtype=object))
    cap = _max_elements() if limit is None else limit
    if n > cap:
        raise LogFormatError(
            f"{where}: {path} declares shape {obj.shape} ({n:.3g} elements); the limit is {cap:.3g} elements "
            "(PBD_MAX_ELEMENTS); split the recording"
        )
    try:
        return np.asarray(obj[()])
    except (OSError, ValueError, RuntimeError, KeyError, TypeError) as exc:
        raise LogFormatError(
            f"{where}: {path} cannot be read, the file is corrupted or truncated ({shorten(str(exc), 120)})"
        ) from None


def _read_json(f: h5py.File, name: str, where: str) -> Any:
    value = _dataset(f, name, where, kinds="uiSO", ndim=(0, 1), limit=MAX_JSON_BYTES)
    if value.ndim == 0:
        value = value[()]
    try:
        if isinstance(value, bytes | str):  # also accept a JSON string dataset written by hand
            text = value.decode("utf-8") if isinstance(value, bytes) else value
        else:
            arr = np.asarray(value)
            if arr.dtype.kind not in "ui" or (arr.size and (arr.min() < 0 or arr.max() > 255)):
                raise ValueError(f"values of dtype {arr.dtype} are not bytes")
            text = arr.astype(np.uint8).tobytes().decode("utf-8")
        return json.loads(text)
    except RecursionError:
        raise LogFormatError(f"{where}: dataset '/{name}' holds JSON nested too deeply to read") from None
    except (UnicodeDecodeError, json.JSONDecodeError, ValueError, TypeError) as exc:
        raise LogFormatError(
            f"{where}: dataset '/{name}' is not valid UTF-8 JSON ({shorten(str(exc), 120)}); "
            "expected the UTF-8 bytes of a JSON document as a uint8 array (docs/formats.md)"
        ) from None


def _decode_strings(values: NDArray[Any], where: str = "", path: str = "") -> NDArray[np.str_]:
    try:
        if values.dtype.kind == "S":
            return np.char.decode(values, "utf-8")
        if values.dtype.kind == "O":
            flat = [v.decode("utf-8") if isinstance(v, bytes) else str(v) for v in values.ravel()]
            return np.array(flat, dtype=str).reshape(values.shape)
    except UnicodeDecodeError as exc:
        raise LogFormatError(f"{where}: {path} holds strings that are not UTF-8 ({shorten(str(exc), 100)})") from None
    return values.astype(str)


def load(path: str | os.PathLike[str]) -> DemoLog:
    """Read and validate a ``pbd.demo/1`` HDF5 log.

    Returns
    -------
    DemoLog
        Readings as float64 (T, N) in the layout's reading units.

    Raises
    ------
    LogFormatError
        The file is missing, not HDF5, has another schema, lacks a dataset, or holds an
        invalid log (the message names the file and the frame/sensor).
    """
    p = Path(path)
    where = str(p)
    if not p.exists():
        raise LogFormatError(f"{where}: no such file")
    if p.is_dir():
        raise LogFormatError(f"{where}: is a directory, expected a .h5 demo log")
    try:
        f = h5py.File(p, "r")
    except (OSError, ValueError, RuntimeError):
        raise LogFormatError(
            f"{where}: not an HDF5 file; expected a {DEMO_SCHEMA} log (import CSV or Tekscan exports with `pbd import`)"
        ) from None
    with f:
        try:
            time, readings, layout, meta, labels, channels, ctime = _read_all(f, where)
        except LogFormatError:
            raise
        except (OSError, RuntimeError, KeyError, ValueError, TypeError) as exc:  # h5py on a damaged file
            raise LogFormatError(
                f"{where}: cannot read the log, the file is corrupted or truncated ({shorten(str(exc), 120)})"
            ) from None
    log = DemoLog(
        time=time, readings=readings, layout=layout, labels=labels, meta=meta, channels=channels, channel_time=ctime
    )
    return log.validate(where=where)


def _read_all(f: h5py.File, where: str) -> tuple[Any, ...]:
    """The datasets of an open ``pbd.demo/1`` file, each checked before it is read."""
    schema = f.attrs.get("schema")
    if isinstance(schema, bytes):
        schema = schema.decode("utf-8", "replace")
    if schema is None:
        raise LogFormatError(f"{where}: HDF5 file has no 'schema' attribute; expected schema {DEMO_SCHEMA!r}")
    if not isinstance(schema, str) or schema != DEMO_SCHEMA:
        raise LogFormatError(f"{where}: schema {shorten(schema)} is not supported; expected {DEMO_SCHEMA!r}")
    missing = [n for n in _REQUIRED if n not in f.keys()]
    if missing:
        raise LogFormatError(
            f"{where}: missing dataset(s) {', '.join('/' + m for m in missing)} "
            f"(a {DEMO_SCHEMA} file has /time, /readings, /layout, /meta)"
        )
    try:
        layout = SensorLayout.from_dict(_read_json(f, "layout", where), where=f"{where}: /layout")
    except LayoutError as exc:
        raise LogFormatError(str(exc)) from None
    meta = _read_json(f, "meta", where)
    if not isinstance(meta, dict):
        raise LogFormatError(f"{where}: /meta must be a JSON object, got {type(meta).__name__}")
    time = np.asarray(_dataset(f, "time", where, ndim=(1,)), dtype=np.float64)
    readings = np.asarray(_dataset(f, "readings", where, ndim=(2,)), dtype=np.float64)
    labels = None
    if "labels" in f.keys():
        labels = _decode_strings(_dataset(f, "labels", where, kinds="SOU", ndim=(1,)), where, "/labels")
    channels: dict[str, NDArray[Any]] = {}
    ctime: dict[str, NDArray[np.float64]] = {}
    if "channels" in f.keys():
        group = f.get("channels")
        if not isinstance(group, h5py.Group):
            raise LogFormatError(f"{where}: /channels must be a group of channel groups")
        for name in group.keys():
            link = group.get(name, getlink=True)
            g = None if isinstance(link, h5py.ExternalLink) else group.get(name)
            if not isinstance(g, h5py.Group) or "data" not in g.keys():
                raise LogFormatError(f"{where}: /channels/{shorten(name)} must be a group with a 'data' dataset")
            values = _dataset(g, "data", where, kinds="fiubSOU")
            channels[name] = _decode_strings(values, where, g.name + "/data") if values.dtype.kind in "SOU" else values
            if "time" in g.keys():
                ctime[name] = np.asarray(_dataset(g, "time", where, ndim=(1,)), dtype=np.float64)
    return time, readings, layout, meta, labels, channels, ctime
