"""Safe file output: refuse to clobber, write atomically (temp file in the same folder, then rename).

A crash never leaves half a file behind, an input is never overwritten, and an existing
output is refused unless the caller says ``overwrite=True`` (``--force`` on the CLI).
"""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

from pbd.errors import ConfigError, ModelFormatError, OutputExistsError, PbdError

MAX_JSON_BYTES = 256 * 2**20
"""Largest JSON file :func:`read_json` reads [bytes]."""

__all__ = ["atomic_path", "atomic_write_bytes", "atomic_write_json", "check_output_path", "read_json", "to_jsonable"]


def check_output_path(
    path: str | os.PathLike[str], *, overwrite: bool = False, inputs: Iterable[str | os.PathLike[str]] = ()
) -> Path:
    """Validate that ``path`` may be written.

    Raises
    ------
    OutputExistsError
        If ``path`` is one of ``inputs`` (never overwrite an input, even with ``overwrite``),
        or exists and ``overwrite`` is false.
    """
    out = Path(path)
    resolved = out.resolve()
    for src in inputs:
        if Path(src).resolve() == resolved:
            raise OutputExistsError(f"{out}: refusing to overwrite an input file; choose another output path")
    if out.is_dir():
        raise OutputExistsError(f"{out}: is a directory; give a file path")
    if out.exists() and not overwrite:
        raise OutputExistsError(f"{out}: output exists already; pass --force (overwrite=True) to replace it")
    return out


@contextlib.contextmanager
def atomic_path(
    path: str | os.PathLike[str], *, overwrite: bool = False, inputs: Iterable[str | os.PathLike[str]] = ()
) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success it is renamed onto ``path``.

    On an exception the temporary file is removed and ``path`` is untouched.
    """
    out = check_output_path(path, overwrite=overwrite, inputs=inputs)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp_name = tempfile.mkstemp(prefix=f".{out.name}.", suffix=".tmp", dir=out.parent)
    except OSError as exc:
        raise ConfigError(
            f"{out}: cannot write there ({exc.strerror}: {exc.filename}); choose an output path in a writable folder"
        ) from None
    os.close(fd)
    tmp = Path(tmp_name)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; outputs get the usual permissions
    try:
        yield tmp
        if not overwrite and out.exists():
            raise OutputExistsError(f"{out}: appeared while writing; pass --force to replace it")
        os.replace(tmp, out)
    finally:
        if tmp.exists():
            tmp.unlink()


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes, *, overwrite: bool = False) -> Path:
    """Write ``data`` to ``path`` atomically. Returns the path."""
    with atomic_path(path, overwrite=overwrite) as tmp:
        tmp.write_bytes(data)
    return Path(path)


def to_jsonable(obj: Any) -> Any:
    """Convert numpy scalars/arrays (recursively inside dicts/lists) to plain JSON types."""
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.floating):
        return float(obj)
    if isinstance(obj, Path):
        return str(obj)
    return obj


def atomic_write_json(path: str | os.PathLike[str], obj: Any, *, overwrite: bool = False) -> Path:
    """Write ``obj`` (numpy values allowed) as indented JSON, atomically. Returns the path."""
    text = json.dumps(to_jsonable(obj), indent=2, allow_nan=False) + "\n"
    return atomic_write_bytes(path, text.encode("utf-8"), overwrite=overwrite)


def read_json(path: str | os.PathLike[str], what: str, *, error: type[PbdError] = ModelFormatError) -> Any:
    """Parse the JSON file ``path``, raising ``error`` with the file (and line) and what it should be.

    ``what`` completes "expected ...", e.g. "a primitive sequence (pbd.primitives/1) written by
    `pbd segment`".
    """
    p = Path(path)
    if p.is_dir():
        raise error(f"{p}: is a folder; expected {what}")
    try:
        size = p.stat().st_size
    except OSError as exc:
        raise error(f"{p}: cannot read {what} ({exc.strerror})") from None
    if size > MAX_JSON_BYTES:
        raise error(f"{p}: {size / 2**20:.0f} MiB is more than the {MAX_JSON_BYTES // 2**20} MiB a JSON file may have")
    try:
        text = p.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise error(
            f"{p}: not a JSON text file (byte 0x{exc.object[exc.start]:02x} at offset {exc.start} is not UTF-8); "
            f"expected {what}"
        ) from None
    except OSError as exc:
        raise error(f"{p}: cannot read {what} ({exc.strerror})") from None
    try:
        return json.loads(text, parse_constant=_no_constant)
    except json.JSONDecodeError as exc:
        raise error(f"{p}:{exc.lineno}: not valid JSON ({exc.msg}); expected {what}") from None
    except RecursionError:
        raise error(f"{p}: JSON nested too deeply to read; expected {what}") from None
    except _NonStandardJSON as exc:
        raise error(f"{p}: {exc} is not a JSON value (JSON has no NaN or Infinity); expected {what}") from None


class _NonStandardJSON(ValueError):
    pass


def _no_constant(name: str) -> Any:
    """Python's json reads NaN / Infinity / -Infinity; they are not JSON, and never a valid field value here."""
    raise _NonStandardJSON(name)
