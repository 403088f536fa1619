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
from collections.abc import Callable, Sequence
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
    reserved = [n for n in lay.names if n.lower() in TIME_COLUMNS or n.lower() == LABEL_COLUMN]
    if reserved:
        raise LayoutError(
            f"layout {shorten(lay.name)}: sensor name(s) {', '.join(map(repr, reserved))} clash with the CSV's "
            f"time / label columns ({', '.join(TIME_COLUMNS)}, {LABEL_COLUMN}); rename those sensors"
        )
    text = _read_text(p)
    lines = text.replace("\r\n", "\n").replace("\r", "\n").split("\n")
    content = [(i + 1, ln) for i, ln in enumerate(lines) if ln.strip() and not ln.lstrip().startswith("#")]
    if not content:
        raise LogFormatError(f"{where}: empty file; expected a header 'time,<sensor names>' and one row per frame")
    header_line, header_text = content[0]
    delim = _delimiter(header_text)
    header = _split_csv([header_text], delim, where, header_line)[0]
    trailing = len(header) > 1 and header[-1] == ""
    if trailing:
        header = header[:-1]
    ncol = len(header)
    # ---------------------------------------------------------------- header
    layout_names = set(lay.names)
    time_cols = [j for j, h in enumerate(header) if h.lower() in TIME_COLUMNS and h not in layout_names]
    if not time_cols:
        raise LogFormatError(
            f"{where}:{header_line}: no 'time' column in the header {shorten(header_text.strip()[:80])}; "
            f"expected 'time,<sensor names>[,label]' (time column names: {', '.join(TIME_COLUMNS)}; "
            "any letter case)"
        )
    if len(time_cols) > 1:
        raise LogFormatError(f"{where}:{header_line}: {len(time_cols)} time columns; give exactly one")
    jt = time_cols[0]
    t_scale = TIME_COLUMNS[header[jt].lower()]
    label_cols = [j for j, h in enumerate(header) if h.lower() == LABEL_COLUMN and h not in layout_names]
    if len(label_cols) > 1:
        raise LogFormatError(f"{where}:{header_line}: {len(label_cols)} label columns; give at most one")
    jl = label_cols[0] if label_cols else None
    if jl is not None and label is not None:
        raise LogFormatError(
            f"{where}:{header_line}: the file has a 'label' column and a label {shorten(label)} was given; "
            "use one of them"
        )
    sensor_cols = [j for j in range(ncol) if j != jt and j != jl]
    names = [header[j] for j in sensor_cols]
    seen: dict[str, int] = {}
    for j in sensor_cols:
        h = header[j]
        if h == "":
            raise LogFormatError(f"{where}:{header_line}: column {j + 1} has an empty name")
        if h in seen:
            raise LogFormatError(
                f"{where}:{header_line}: column name {shorten(h)} appears twice (columns {seen[h] + 1} and {j + 1})"
            )
        seen[h] = j
    missing = [n for n in lay.names if n not in seen]
    extra = [n for n in names if n not in layout_names]
    if missing or extra:
        raise _column_error(where, lay, missing, extra)
    # ---------------------------------------------------------------- rows
    body_lines = [ln for _, ln in content[1:]]
    line_no = np.array([ln for ln, _ in content[1:]], dtype=np.int64)
    if not body_lines:
        raise LogFormatError(f"{where}: has a header but no data rows; expected one row per frame")
    num_cols = [jt, *(seen[n] for n in lay.names)]
    body = _parse_body(
        body_lines, line_no, delim, ncol, trailing, num_cols, jl, where, header_line, [header[j] for j in num_cols]
    )
    values = body.values
    time = values[:, 0] * t_scale
    readings = values[:, 1:]
    # row-level checks with line numbers (validate() below is the safety net, remapped to lines)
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
    labels: NDArray[np.str_] | None = None
    if jl is not None:
        labels = np.array(body.labels, dtype=np.str_)
        empty = np.flatnonzero(labels == "")
        if empty.size:
            raise LogFormatError(
                f"{where}:{line_no[empty[0]]}: empty label; label every row or drop the 'label' column"
            )
    elif label is not None:
        if not str(label).strip():
            raise LogFormatError(f"{where}: the label given is empty")
        labels = np.full(time.shape, str(label).strip())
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
