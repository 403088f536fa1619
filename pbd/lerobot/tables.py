"""The small metadata tables of a dataset.

``meta/tasks.parquet`` (LeRobot's), ``meta/subtasks.parquet`` and ``meta/labels.parquet``
(pbd's, same shape).

``tasks.parquet`` is what ``pandas.read_parquet`` gives LeRobot as a DataFrame indexed by the
task string with a ``task_index`` column: pbd writes the ``task`` column plus the ``pandas``
schema metadata that makes it the index (no pandas needed to write it). The subtask and label
tables are plain two-column tables ``(subtask_index, subtask)`` / ``(label_index, label)``,
one row per distinct name, indices from 0 in order of first appearance.
"""

from __future__ import annotations

import json
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from pbd.errors import LogFormatError

__all__ = ["read_name_table", "write_name_table", "write_tasks"]


def write_tasks(tasks: list[str], path: Path) -> None:
    """LeRobot's tasks table: ``task`` (the pandas index) -> ``task_index``."""
    meta = {
        "index_columns": ["task"],
        "column_indexes": [
            {
                "name": None,
                "field_name": None,
                "pandas_type": "unicode",
                "numpy_type": "object",
                "metadata": {"encoding": "UTF-8"},
            }
        ],
        "columns": [
            {
                "name": "task_index",
                "field_name": "task_index",
                "pandas_type": "int64",
                "numpy_type": "int64",
                "metadata": None,
            },
            {"name": "task", "field_name": "task", "pandas_type": "unicode", "numpy_type": "object", "metadata": None},
        ],
        "creator": {"library": "pyarrow", "version": pa.__version__},
        "pandas_version": "2.2.0",
    }
    table = pa.table(
        {"task_index": pa.array(range(len(tasks)), type=pa.int64()), "task": pa.array(tasks, type=pa.string())}
    )
    table = table.replace_schema_metadata({"pandas": json.dumps(meta)})
    pq.write_table(table, path)


def write_name_table(names: list[str], kind: str, path: Path) -> None:
    """A ``(<kind>_index, <kind>)`` table of ``names``."""
    table = pa.table(
        {f"{kind}_index": pa.array(range(len(names)), type=pa.int64()), kind: pa.array(names, type=pa.string())}
    )
    pq.write_table(table, path)


def read_name_table(path: Path, kind: str) -> dict[int, str]:
    """Index -> name of a tasks / subtasks / labels table (``kind`` = task, subtask, label)."""
    if not path.is_file():
        raise LogFormatError(f"{path}: no such file; the dataset's frames refer to {kind} indices it should list")
    try:
        table = pq.read_table(path)
    except (OSError, pa.ArrowException) as exc:
        raise LogFormatError(f"{path}: not a readable Parquet file ({exc})") from None
    for col in (f"{kind}_index", kind):
        if col not in table.column_names:
            raise LogFormatError(f"{path}: missing column {col!r}; expected columns {kind}_index and {kind}")
    idx = table.column(f"{kind}_index").to_pylist()
    names = table.column(kind).to_pylist()
    out: dict[int, str] = {}
    for i, n in zip(idx, names, strict=True):
        if not isinstance(i, int) or not isinstance(n, str):
            raise LogFormatError(f"{path}: row {i!r}: expected an integer {kind}_index and a {kind} string")
        out[i] = n
    return out
