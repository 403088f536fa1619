"""Checked reading of one field of a user file: the message names the file, the field and the value.

Every loader of a JSON/TOML format reads its fields through these helpers, so that a wrong type,
a NaN, a negative count or a short vector gives one line such as::

    prims.json: primitives[0].cfi_mean: expected 6 finite numbers, got [nan, 1.0, ...] (non-finite at index 0)

instead of a numpy ``ValueError``. Values in messages are cut by :func:`pbd.errors.shorten`.
Booleans are never taken as numbers (``true`` is not 1).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pbd.errors import ModelFormatError, PbdError, shorten

__all__ = ["NAME_LENGTH", "array", "integer", "mapping", "number", "sequence", "text"]

Err = type[PbdError]


def _fail(error: Err, where: str, field: str, expected: str, value: Any, why: str = "") -> PbdError:
    at = f"{where}: {field}" if field else where
    return error(f"{at}: expected {expected}, got {shorten(value)}{f' ({why})' if why else ''}")


NAME_LENGTH = 256
"""Longest name (device, sensor, region, units, robot) a file may give [characters]."""


def text(
    value: Any,
    where: str,
    field: str,
    *,
    error: Err = ModelFormatError,
    optional: bool = False,
    empty: bool = False,
    max_len: int = 4096,
) -> str | None:
    """A string field (``optional``: null allowed; ``empty``: "" allowed; at most ``max_len`` characters)."""
    if value is None and optional:
        return None
    if not isinstance(value, str) or (not empty and not value.strip()):
        kind = "a string or null" if optional else "a non-empty string"
        raise _fail(error, where, field, kind, value)
    if len(value) > max_len or "\x00" in value:
        raise _fail(error, where, field, f"a string of at most {max_len} characters, without NUL", value)
    return value


def number(
    value: Any,
    where: str,
    field: str,
    *,
    error: Err = ModelFormatError,
    optional: bool = False,
    positive: bool = False,
    nonnegative: bool = False,
    maximum: float | None = None,
) -> float | None:
    """A finite real number (not a bool, not a string); ``positive`` / ``nonnegative`` / ``maximum`` bound it."""
    if value is None and optional:
        return None
    kind = "a positive" if positive else "a non-negative" if nonnegative else "a"
    expected = (
        f"{kind} finite number" + (f" <= {maximum:g}" if maximum is not None else "") + (" or null" if optional else "")
    )
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise _fail(error, where, field, expected, value)
    try:
        x = float(value)
    except OverflowError:
        raise _fail(error, where, field, expected, value, "too large") from None
    if not math.isfinite(x):
        raise _fail(error, where, field, expected, value)
    if (positive and x <= 0) or (nonnegative and x < 0) or (maximum is not None and x > maximum):
        raise _fail(error, where, field, expected, value)
    return x


def integer(
    value: Any,
    where: str,
    field: str,
    *,
    error: Err = ModelFormatError,
    minimum: int | None = 0,
    maximum: int | None = 2**31 - 1,
    optional: bool = False,
) -> int | None:
    """A whole number in [minimum, maximum] (a JSON integer, or a float with no fractional part)."""
    if value is None and optional:
        return None
    lo = "" if minimum is None else f" >= {minimum}"
    hi = "" if maximum is None else f" <= {maximum}"
    expected = f"a whole number{lo}{' and' if lo and hi else ''}{hi}"
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise _fail(error, where, field, expected, value)
    if isinstance(value, float) and not (math.isfinite(value) and value.is_integer()):
        raise _fail(error, where, field, expected, value)
    k = int(value)
    if (minimum is not None and k < minimum) or (maximum is not None and k > maximum):
        raise _fail(error, where, field, expected, value)
    return k


def mapping(value: Any, where: str, field: str, *, error: Err = ModelFormatError, optional: bool = False) -> dict:
    """A JSON object / TOML table."""
    if value is None and optional:
        return {}
    if not isinstance(value, dict):
        raise _fail(error, where, field, "an object {...}" + (" or null" if optional else ""), value)
    return value


def sequence(
    value: Any,
    where: str,
    field: str,
    *,
    error: Err = ModelFormatError,
    nonempty: bool = False,
    length: int | None = None,
) -> list:
    """A JSON array (``length``: exactly that many entries)."""
    if not isinstance(value, list):
        raise _fail(error, where, field, "a list [...]", value)
    if nonempty and not value:
        raise _fail(error, where, field, "a non-empty list", value)
    if length is not None and len(value) != length:
        raise _fail(error, where, field, f"a list of {length} entries", value, f"it has {len(value)}")
    return value


def _is_number(v: Any) -> bool:
    return isinstance(v, int | float | np.integer | np.floating) and not isinstance(v, bool | np.bool_)


def _check_nested(value: Any, shape: Sequence[int | None], depth: int = 0) -> bool:
    """Whether ``value`` is nested lists of plain numbers of ``len(shape)`` levels (None: any length)."""
    if depth == len(shape):
        return _is_number(value)
    if not isinstance(value, list):
        return False
    want = shape[depth]
    if want is not None and len(value) != want:
        return False
    return all(_check_nested(v, shape, depth + 1) for v in value)


def array(
    value: Any,
    where: str,
    field: str,
    shape: Sequence[int | None],
    *,
    error: Err = ModelFormatError,
    finite: bool = True,
    optional: bool = False,
    nonnegative: bool = False,
) -> NDArray[np.float64] | None:
    """Nested lists of numbers of the given ``shape`` (None: any length) -> float64 array.

    The message says the expected shape and whether the problem is a type, a length or a NaN/inf.
    """
    if value is None and optional:
        return None
    dims = " x ".join("N" if s is None else str(s) for s in shape)
    expected = (
        f"{shape[0]} finite numbers"
        if len(shape) == 1 and shape[0] is not None
        else f"a {dims} array of finite numbers"
    )
    if len(shape) == 0:
        expected = "a finite number"
    if not _check_nested(value, shape):
        raise _fail(error, where, field, expected + (" or null" if optional else ""), value)
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (ValueError, OverflowError):  # ragged rows of a None-length dimension
        raise _fail(error, where, field, expected, value, "rows of different lengths") from None
    if arr.ndim != len(shape):
        raise _fail(error, where, field, expected, value, "rows of different lengths")
    if finite and not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        idx = ", ".join(map(str, bad))
        raise _fail(error, where, field, expected, value, f"{arr[tuple(bad)]} at index [{idx}]")
    if nonnegative and np.any(arr < 0):
        bad = np.argwhere(arr < 0)[0]
        raise _fail(error, where, field, expected.replace("finite", "non-negative finite"), value, "negative entry")
    return arr
