"""Numpy arrays <-> Arrow frame columns: ``(T, *shape)`` values as nested ``fixed_size_list`` columns.

Writing is zero-copy for numeric data (the flat buffer becomes the innermost Arrow values).
Reading accepts what LeRobot datasets hold in the wild: scalar columns, ``fixed_size_list``
and variable ``list`` columns (``datasets``' ``Sequence``/``Array2D`` storage), Arrow extension
types (their storage is read), in one or many chunks; irregular lists or nulls raise a
:class:`~pbd.errors.LogFormatError` naming the file and column.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pyarrow as pa
from numpy.typing import NDArray

from pbd.errors import LogFormatError

__all__ = ["column_shape", "from_arrow", "to_arrow"]


def to_arrow(values: NDArray[Any]) -> pa.Array:
    """Arrow array of ``T`` rows from ``values`` (T, *shape): a scalar column if ``shape == ()``.

    Bool and numeric dtypes are kept; ``str`` arrays (T,) become Arrow strings.
    """
    values = np.asarray(values)
    if values.dtype.kind == "U":
        if values.ndim != 1:
            raise LogFormatError(f"string values must be one per frame (T,), got shape {values.shape}")
        return pa.array(values.tolist(), type=pa.string())
    if values.dtype.kind == "b":
        flat = pa.array(np.ascontiguousarray(values).reshape(-1), type=pa.bool_())
    else:
        flat = pa.array(np.ascontiguousarray(values).reshape(-1))
    arr = flat
    for n in reversed(values.shape[1:]):
        arr = pa.FixedSizeListArray.from_arrays(arr, int(n))
    return arr


def _storage(arr: pa.Array) -> pa.Array:
    while isinstance(arr.type, pa.ExtensionType):
        arr = arr.storage
    return arr


def column_shape(typ: pa.DataType) -> tuple[tuple[int | None, ...], pa.DataType]:
    """Per-row shape of an Arrow column type (``None`` for variable-length lists) and its leaf type."""
    shape: list[int | None] = []
    while True:
        if isinstance(typ, pa.ExtensionType):
            typ = typ.storage_type
        elif pa.types.is_fixed_size_list(typ):
            shape.append(typ.list_size)
            typ = typ.value_type
        elif pa.types.is_list(typ) or pa.types.is_large_list(typ):
            shape.append(None)
            typ = typ.value_type
        else:
            return tuple(shape), typ


def from_arrow(column: pa.ChunkedArray | pa.Array, shape: tuple[int, ...], where: str) -> NDArray[Any]:
    """Values (T, *shape) of an Arrow column whose rows each hold an array of ``shape``.

    ``shape == ()`` (or ``(1,)`` for a scalar column) reads a scalar column as (T,) (or (T, 1)).

    Raises
    ------
    LogFormatError
        Nulls, a nesting depth other than ``len(shape)``, or rows whose lengths are not ``shape``
        (``where`` names the file and column).
    """
    chunks = column.chunks if isinstance(column, pa.ChunkedArray) else [column]
    n_rows = sum(len(c) for c in chunks)
    typ = column.type
    row_shape, leaf = column_shape(typ)
    want = tuple(shape)
    scalar_as_1 = want == (1,) and row_shape == ()
    if not scalar_as_1 and len(row_shape) != len(want):
        raise LogFormatError(
            f"{where}: column holds arrays of {len(row_shape)} dimension(s) per frame, expected shape {list(want)}"
        )
    for got, exp in zip(row_shape, want, strict=False):
        if got is not None and got != exp:
            raise LogFormatError(
                f"{where}: column holds arrays of shape {[g if g is not None else '?' for g in row_shape]} "
                f"per frame, expected {list(want)}"
            )
    if not (pa.types.is_integer(leaf) or pa.types.is_floating(leaf) or pa.types.is_boolean(leaf)):
        if not (pa.types.is_string(leaf) or pa.types.is_large_string(leaf)) or row_shape:
            raise LogFormatError(f"{where}: column type {typ} is not numeric; expected numbers of shape {list(want)}")
    parts = []
    for chunk in chunks:
        arr = _storage(chunk)
        if arr.null_count:
            row = int(np.flatnonzero(np.asarray(arr.is_null()))[0])
            raise LogFormatError(f"{where}: row {row} is null; every frame needs a value")
        expected = len(arr)
        depth = 0
        while pa.types.is_fixed_size_list(arr.type) or pa.types.is_list(arr.type) or pa.types.is_large_list(arr.type):
            if pa.types.is_fixed_size_list(arr.type):
                inner = arr.flatten()
            else:
                lengths = np.asarray(arr.value_lengths().fill_null(0))
                bad = np.flatnonzero(lengths != want[depth])
                if bad.size:
                    raise LogFormatError(
                        f"{where}: a row holds {int(lengths[bad[0]])} values at dimension {depth}, "
                        f"expected {want[depth]} (shape {list(want)})"
                    )
                inner = arr.flatten()
            expected *= want[depth]
            arr = _storage(inner)
            if arr.null_count:
                raise LogFormatError(f"{where}: holds null values; every element needs a number")
            depth += 1
        if len(arr) != expected:
            raise LogFormatError(f"{where}: holds {len(arr)} values, expected {expected} for shape {list(want)}")
        if pa.types.is_string(arr.type) or pa.types.is_large_string(arr.type):
            parts.append(np.array(arr.to_pylist(), dtype=str))
        else:
            parts.append(arr.to_numpy(zero_copy_only=False))
    flat = np.concatenate(parts) if len(parts) != 1 else parts[0]
    if n_rows == 0:
        flat = np.zeros(0, dtype=flat.dtype if parts else np.float64)
    return flat.reshape((n_rows, *want)) if want != () else flat.reshape(n_rows)
