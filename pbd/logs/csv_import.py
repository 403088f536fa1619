"""Import a demo recorded as CSV: one row per frame, sensor columns named as in a layout.

Format (see docs/formats.md)::

    time,f0p0,f0p1,...,f5p9[,label]
    0.000,0.0,1.25,...,0.0[,noncontact]
    0.030,0.0,1.31,...,0.0[,noncontact]

* The header names a ``time`` column [s] (``time [s]``, ``time (s)``, ``time_s`` and
  ``time [ms]`` are accepted too), one column per sensor of the layout, by NAME, in any
  order, and optionally a ``label`` column (per-frame ground truth) anywhere.
* Readings are in the layout's ``reading_units``; times strictly increase.
* Tolerated: a UTF-8 byte-order mark, CRLF line endings, spaces around cells, quoted cells,
  blank lines (anywhere), lines starting with ``#`` (comments), a trailing comma on every line,
  and ``;`` or tab as the separator when the header has no comma.

Every error names the file and the line number (``path:LINE: ...``).
"""

from __future__ import annotations

import csv
import os
import re
from collections.abc import Callable, Container, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pbd.errors import LayoutError, LogFormatError, shorten
from pbd.logs.demo_log import DemoLog
from pbd.sensing.layout import SensorLayout

__all__ = ["LABEL_COLUMN", "TIME_COLUMNS", "import_csv", "remap_frame_error"]

TIME_COLUMNS = {
    "time": 1.0,
    "time [s]": 1.0,
    "time (s)": 1.0,
    "time_s": 1.0,
    "time [ms]": 1e-3,
    "time (ms)": 1e-3,
    "time_ms": 1e-3,
}
"""Accepted names (case-insensitive) of the time column -> factor to seconds."""
LABEL_COLUMN = "label"

_FRAME_RE = re.compile(r"^(?P<where>.*?): frame (?P<frame>\d+)\b")


def remap_frame_error(
    err: LogFormatError,
    where: str,
    frame_lines: NDArray[np.int64],
    frame_numbers: Sequence[int] | None = None,
) -> LogFormatError:
    """Rewrite ``"<where>: frame i ..."`` of a :meth:`DemoLog.validate` error as ``"<where>:LINE: frame i ..."``.

    ``frame_lines[i]`` is the file line of frame i; ``frame_numbers[i]``, if given, replaces the
    0-based index in the message by the file's own frame number (Tekscan's ``Frame 12``).
    """
    msg = str(err)
    m = _FRAME_RE.match(msg)
    if m is None or m.group("where") != where:
        return err
    i = int(m.group("frame"))
    if not 0 <= i < frame_lines.size:
        return err
    rest = msg[m.end() :]
    number = i if frame_numbers is None else frame_numbers[i]
    return LogFormatError(f"{where}:{int(frame_lines[i])}: frame {number}{rest}")


def _read_text(p: Path) -> str:
    try:
        data = p.read_bytes()
    except FileNotFoundError:
        raise LogFormatError(f"{p}: no such file") from None
    except IsADirectoryError:
        raise LogFormatError(f"{p}: is a directory, expected a CSV file") from None
    except OSError as exc:
        raise LogFormatError(f"{p}: cannot read ({exc.strerror})") from None
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        raise LogFormatError(
            f"{p}:{line}: not UTF-8 text (byte 0x{data[exc.start]:02x}); save the CSV as UTF-8"
        ) from None


def _delimiter(header: str) -> str:
    if "," in header:
        return ","
    for d in (";", "\t"):
        if d in header:
            return d
    return ","


def _layout_of(layout: SensorLayout | str | os.PathLike[str]) -> SensorLayout:
    if isinstance(layout, SensorLayout):
        return layout
    return SensorLayout.load_json(layout)


def _column_error(where: str, layout: SensorLayout, missing: list[str], extra: list[str]) -> LayoutError:
    def shown(names: list[str]) -> str:
        return ", ".join(names[:12]) + (f", ... ({len(names)} in all)" if len(names) > 12 else "")

    parts = []
    if missing:
        parts.append(f"missing sensor column(s) {shown(missing)}")
    if extra:
        parts.append(f"unknown column(s) {shown(extra)}")
    hint = ""
    lower = {m.lower(): m for m in missing}
    close = [(e, lower[e.lower()]) for e in extra if e.lower() in lower]
    if close:
        hint = f" (names are case-sensitive: {shorten(close[0][0])} vs {shorten(close[0][1])})"
    return LayoutError(
        f"{where}:1: columns do not match layout {shorten(layout.name)} ({layout.n_sensors} sensors): "
        + "; ".join(parts)
        + hint
        + "; the header must be 'time', one column per layout sensor name, and optionally 'label'"
    )


def import_csv(
    path: str | os.PathLike[str],
    layout: SensorLayout | str | os.PathLike[str],
    *,
    label: str | None = None,
    task: str | None = None,
    subject: str | None = None,
) -> DemoLog:
    """Read a CSV demo (one row per frame) recorded with ``layout``'s sensors.

    Parameters
    ----------
    path : path
        The CSV file (format in the module docstring).
    layout : SensorLayout or path
        The device, or its ``pbd.layout/1`` JSON file; sensor columns are matched by name.
    label : str, optional
        Label every frame with this ground truth (one file per training run). Not allowed
        together with a ``label`` column.
    task, subject : str, optional
        Stored in ``meta``.

    Returns
    -------
    DemoLog
        time (T,) [s], readings (T, N) in layout column order, labels (T,) or None, meta with
        device (layout name), task, subject, source (the path) and rate [Hz] (median period).

    Raises
    ------
    LogFormatError
        ``path:LINE: ...`` for a malformed number, a wrong number of cells, a non-increasing
        time, NaN/inf, a reading out of the sensor's range, an empty file.
    LayoutError
        The header's sensor names do not match the layout (missing and unknown names listed).
    """
    p = Path(path)
    where = str(p)
    lay = _layout_of(layout)
    _check_reserved_names(lay)
    content = _content_lines(p, where)
    head = _parse_header(content[0], lay, label, where)
    body_lines = [ln for _, ln in content[1:]]
    line_no = np.array([ln for ln, _ in content[1:]], dtype=np.int64)
    if not body_lines:
        raise LogFormatError(f"{where}: has a header but no data rows; expected one row per frame")
    columns = head.columns
    num_cols = [head.time_col, *(columns[n] for n in lay.names)]
    body = _parse_body(
        body_lines,
        line_no,
        head.delim,
        head.n_columns,
        head.trailing,
        num_cols,
        head.label_col,
        where,
        head.line,
        [head.names[j] for j in num_cols],
    )
    time = body.values[:, 0] * head.time_scale
    readings = body.values[:, 1:]
    dt = _check_rows(time, readings, body, line_no, lay, where)
    labels = _frame_labels(head, body, label, line_no, time.shape, where)
    meta: dict[str, Any] = {
        "device": lay.name,
        "task": task,
        "subject": subject,
        "source": where,
        "rate": float(1.0 / np.median(dt)) if dt.size else None,
    }
    log = DemoLog(time=time, readings=readings, layout=lay, labels=labels, meta=meta)
    try:
        log.validate(where=where)
    except LogFormatError as err:
        raise remap_frame_error(err, where, line_no) from None
    return log


def _check_reserved_names(lay: SensorLayout) -> None:
    """Refuse a layout whose sensor names clash with the CSV's time / label columns."""
    reserved = [n for n in lay.names if n.lower() in TIME_COLUMNS or n.lower() == LABEL_COLUMN]
    if reserved:
        raise LayoutError(
            f"layout {shorten(lay.name)}: sensor name(s) {', '.join(map(repr, reserved))} clash with the CSV's "
            f"time / label columns ({', '.join(TIME_COLUMNS)}, {LABEL_COLUMN}); rename those sensors"
        )


def _content_lines(p: Path, where: str) -> list[tuple[int, str]]:
    """The file's (line number, text) lines that are neither blank nor ``#`` comments; at least one."""
    text = _read_text(p)
    lines = text.replace("\r\n", "\n").replace("\r", "\n").split("\n")
    content = [(i + 1, ln) for i, ln in enumerate(lines) if ln.strip() and not ln.lstrip().startswith("#")]
    if not content:
        raise LogFormatError(f"{where}: empty file; expected a header 'time,<sensor names>' and one row per frame")
    return content


@dataclass
class _Header:
    """The CSV header: separator, column names and which column holds what."""

    line: int
    """Its line number in the file."""
    text: str
    delim: str
    names: list[str]
    """Column names (without the empty one of a trailing separator)."""
    trailing: bool
    """Lines end with a separator (an empty last cell)."""
    time_col: int
    time_scale: float
    """Factor from the time column's unit to seconds."""
    label_col: int | None

    @property
    def n_columns(self) -> int:
        """Number of columns."""
        return len(self.names)

    @property
    def sensor_cols(self) -> list[int]:
        """Columns that are neither the time nor the label."""
        return [j for j in range(self.n_columns) if j != self.time_col and j != self.label_col]

    @property
    def columns(self) -> dict[str, int]:
        """Sensor name -> its column."""
        return {self.names[j]: j for j in self.sensor_cols}


def _special_column(names: list[str], accepted: Container[str], layout_names: set[str]) -> list[int]:
    """Columns whose name (any case) is ``in accepted`` and is not a sensor of the layout."""
    return [j for j, h in enumerate(names) if h.lower() in accepted and h not in layout_names]


def _parse_header(first: tuple[int, str], lay: SensorLayout, label: str | None, where: str) -> _Header:
    """Read the header line: the time and label columns, one column per sensor of ``lay`` by name."""
    header_line, header_text = first
    delim = _delimiter(header_text)
    names = _split_csv([header_text], delim, where, header_line)[0]
    trailing = len(names) > 1 and names[-1] == ""
    if trailing:
        names = names[:-1]
    layout_names = set(lay.names)
    time_cols = _special_column(names, TIME_COLUMNS, layout_names)
    if not time_cols:
        raise LogFormatError(
            f"{where}:{header_line}: no 'time' column in the header {shorten(header_text.strip()[:80])}; "
            f"expected 'time,<sensor names>[,label]' (time column names: {', '.join(TIME_COLUMNS)}; "
            "any letter case)"
        )
    if len(time_cols) > 1:
        raise LogFormatError(f"{where}:{header_line}: {len(time_cols)} time columns; give exactly one")
    label_cols = _special_column(names, (LABEL_COLUMN,), layout_names)
    if len(label_cols) > 1:
        raise LogFormatError(f"{where}:{header_line}: {len(label_cols)} label columns; give at most one")
    jl = label_cols[0] if label_cols else None
    if jl is not None and label is not None:
        raise LogFormatError(
            f"{where}:{header_line}: the file has a 'label' column and a label {shorten(label)} was given; "
            "use one of them"
        )
    jt = time_cols[0]
    head = _Header(header_line, header_text, delim, names, trailing, jt, TIME_COLUMNS[names[jt].lower()], jl)
    _check_sensor_columns(head, lay, where)
    return head


def _check_sensor_columns(head: _Header, lay: SensorLayout, where: str) -> None:
    """Every sensor column has a name, once, and the names are exactly the layout's sensors."""
    seen: dict[str, int] = {}
    for j in head.sensor_cols:
        h = head.names[j]
        if h == "":
            raise LogFormatError(f"{where}:{head.line}: column {j + 1} has an empty name")
        if h in seen:
            raise LogFormatError(
                f"{where}:{head.line}: column name {shorten(h)} appears twice (columns {seen[h] + 1} and {j + 1})"
            )
        seen[h] = j
    layout_names = set(lay.names)
    missing = [n for n in lay.names if n not in seen]
    extra = [head.names[j] for j in head.sensor_cols if head.names[j] not in layout_names]
    if missing or extra:
        raise _column_error(where, lay, missing, extra)


def _check_rows(
    time: NDArray[np.float64],
    readings: NDArray[np.float64],
    body: _Body,
    line_no: NDArray[np.int64],
    lay: SensorLayout,
    where: str,
) -> NDArray[np.float64]:
    """Finite, strictly increasing times and finite readings, errors naming the line; the periods (T-1,) [s].

    :meth:`DemoLog.validate` is the safety net after these, its errors remapped to lines.
    """
    bad = np.flatnonzero(~np.isfinite(time))
    if bad.size:
        raise LogFormatError(
            f"{where}:{line_no[bad[0]]}: time is {shorten(body.text(bad[0], 0))}; times must be finite numbers"
        )
    dt = np.diff(time)
    bad = np.flatnonzero(dt <= 0)
    if bad.size:
        k = bad[0] + 1
        kind = "same time as" if dt[bad[0]] == 0 else "time earlier than"
        raise LogFormatError(
            f"{where}:{line_no[k]}: {kind} line {line_no[k - 1]} ({body.text(k, 0)} after {body.text(k - 1, 0)}); "
            "times must strictly increase, one row per frame"
        )
    nonfinite = ~np.isfinite(readings)
    if nonfinite.any():
        k, j = np.argwhere(nonfinite)[0]
        raise LogFormatError(
            f"{where}:{line_no[k]}: sensor {shorten(lay.names[j])}: reading is {shorten(body.text(k, j + 1))}; "
            "readings must be finite numbers"
        )
    return dt


def _frame_labels(
    head: _Header,
    body: _Body,
    label: str | None,
    line_no: NDArray[np.int64],
    shape: tuple[int, ...],
    where: str,
) -> NDArray[np.str_] | None:
    """The frames' labels: the label column (none empty), else ``label`` on every frame, else None."""
    if head.label_col is not None:
        labels = np.array(body.labels, dtype=np.str_)
        empty = np.flatnonzero(labels == "")
        if empty.size:
            raise LogFormatError(
                f"{where}:{line_no[empty[0]]}: empty label; label every row or drop the 'label' column"
            )
        return labels
    if label is not None:
        if not str(label).strip():
            raise LogFormatError(f"{where}: the label given is empty")
        return np.full(shape, str(label).strip())
    return None


def _split_csv(lines: list[str], delim: str, where: str, first_line: int) -> list[list[str]]:
    """Split lines with the csv module (quotes allowed); cells stripped of surrounding spaces."""
    try:
        return [[c.strip() for c in row] for row in csv.reader(lines, delimiter=delim, skipinitialspace=True)]
    except csv.Error as exc:
        raise LogFormatError(f"{where}:{first_line}: malformed CSV ({exc})") from None


@dataclass
class _Body:
    """Parsed data rows: values (R, C) of the numeric columns, label cells, original cell text."""

    values: NDArray[np.float64]
    labels: list[str] | None
    cells: Callable[[int, int], str]

    def text(self, k: int, j: int) -> str:
        """Original text of row k, numeric column j."""
        return self.cells(int(k), int(j))


def _not_a_number(cell: str) -> str:
    """What is wrong with a cell that does not parse as a number."""
    if cell == "":
        return "empty cell"
    if "," in cell and cell.replace(",", "", 1).lstrip("+-").isdigit():
        return f"{shorten(cell)} is not a number (decimal comma? write numbers with a '.' decimal point)"
    return f"{shorten(cell)} is not a number"


def _locate_bad_cell(
    lines: list[str], line_no: NDArray[np.int64], delim: str, num_cols: list[int], where: str, columns: list[str]
) -> None:
    """Raise naming the first line and column whose cell is not a number (rows have regular lengths)."""
    for k, ln in enumerate(lines):
        parts = ln.split(delim)
        for j, c in enumerate(num_cols):
            cell = parts[c].strip()
            try:
                float(cell)
            except ValueError:
                what = _not_a_number(cell)
                raise LogFormatError(f"{where}:{line_no[k]}: column {shorten(columns[j])}: {what}") from None


def _parse_body(
    lines: list[str],
    line_no: NDArray[np.int64],
    delim: str,
    ncol: int,
    trailing: bool,
    num_cols: list[int],
    jl: int | None,
    where: str,
    header_line: int,
    columns: list[str],
) -> _Body:
    """Rows -> numbers. Fast path (no quotes, regular rows): numpy's C parser; else the csv module.

    Any irregularity on the fast path falls back to the exact path, which names the line.
    """
    if not any('"' in ln for ln in lines):
        counts = np.fromiter((ln.count(delim) for ln in lines), dtype=np.int64, count=len(lines))
        ok = counts == ncol - 1
        if trailing:
            ok |= (counts == ncol) & np.array([ln.rstrip().endswith(delim) for ln in lines])
        if ok.all():
            try:
                values = np.loadtxt(lines, delimiter=delim, usecols=num_cols, dtype=np.float64, comments=None, ndmin=2)
            except ValueError:
                _locate_bad_cell(lines, line_no, delim, num_cols, where, columns)
                values = None
            if values is not None and values.shape == (len(lines), len(num_cols)):
                labels = [ln.split(delim)[jl].strip() for ln in lines] if jl is not None else None
                return _Body(values, labels, lambda k, j: lines[k].split(delim)[num_cols[j]].strip())
    rows = _split_csv(lines, delim, where, int(line_no[0]))
    for k, row in enumerate(rows):
        if trailing and len(row) == ncol + 1 and row[-1] == "":
            row.pop()
        elif len(row) != ncol:
            raise LogFormatError(
                f"{where}:{line_no[k]}: {len(row)} cells, but the header (line {header_line}) has {ncol} columns"
            )
    cells = np.array([[row[j] for j in num_cols] for row in rows], dtype=np.str_)
    try:
        values = cells.astype(np.float64)
    except ValueError:
        for k in range(cells.shape[0]):
            for j in range(cells.shape[1]):
                try:
                    float(cells[k, j])
                except ValueError:
                    what = _not_a_number(str(cells[k, j]))
                    raise LogFormatError(f"{where}:{line_no[k]}: column {shorten(columns[j])}: {what}") from None
        raise  # pragma: no cover - astype and float agree
    labels = [row[jl] for row in rows] if jl is not None else None
    return _Body(values, labels, lambda k, j: str(cells[k, j]))
