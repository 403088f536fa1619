"""Import Tekscan ASCII "movie" exports (I-Scan ``.csv`` and F-Scan ``.asf`` variants).

An export is a header of ``KEY value`` lines up to ``ASCII_DATA @@``, then per frame a
``Frame ...`` line, ROWS lines of COLS comma-separated cells and a blank line, and ``@@`` at
the end. I-Scan frame lines carry the frame time and a checksum,
``Frame 2, 0.1,, 12/2/2019 6:21:52.44PM,,,Raw Sum=,,307``; F-Scan frame lines are bare
``Frame 2``. A ``B`` cell is outside the sensor map.

What the importer makes of it (documented in docs/formats.md):

* **Sensors**: one per grid cell that is inside the map (not ``B``) in at least one frame,
  named ``r{row:02d}c{col:02d}`` (0-based row and column of the export's grid), at
  ``(col * COL_SPACING, -row * ROW_SPACING, 0)`` [m] (x to the right, y up as the grid is
  printed), normal +z (towards the viewer), no regions, torque origin at their centroid.
  A cell that is ``B`` in some frames but in the map in others reads 0 in the frames where it
  is ``B`` (no load is measured outside the current map); ``meta['b_cells_zeroed']`` counts
  those cells.
* **Units**: ``UNITS raw`` stays raw (reading_units "raw", saturation 255; a header
  ``CALIBRATION_POINT_1 <m> (Kgs) <s> (Raw Sum)`` gives a linear calibration to newtons,
  ``gain = m g / s``). Pressure units (KPa, MPa, Pa, PSI, mmHg, kg/cm2, N/cm2, bar) are
  converted to newtons per sensel with SENSEL_AREA (reading_units "N", saturation =
  SATURATION_PRESSURE x area when given); force units (N, Lbs, Kgs) to newtons. The original
  units and the full header are kept in ``meta``.
* **Time**: the per-frame times of I-Scan frame lines, else
  ``(frame number - START_FRAME) * SECONDS_PER_FRAME``.
* **Checks**: the I-Scan ``Raw Sum`` of every frame must equal the sum of its imported cells.
  A file cut short, a malformed frame or a checksum mismatch raises :class:`LogFormatError`
  with the line number, unless ``allow_truncated=True``: then the complete, well-formed frames
  are kept and ``meta['frames_dropped']`` says how many were not.
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from pbd.errors import LogFormatError, shorten, unknown_choice
from pbd.logs.csv_import import remap_frame_error
from pbd.logs.demo_log import DemoLog
from pbd.sensing.layout import Calibration, SensorLayout

__all__ = ["FORCE_UNITS", "LENGTH_UNITS", "PRESSURE_UNITS", "RAW_SATURATION", "import_tekscan"]

RAW_SATURATION = 255.0
"""Largest raw reading of Tekscan's 8-bit electronics."""
G0 = 9.80665
"""Standard gravity [m/s²] (kgf -> N)."""

LENGTH_UNITS = {
    "mm": 1e-3, "millimeter": 1e-3, "millimeters": 1e-3, "millimetre": 1e-3, "millimetres": 1e-3,
    "cm": 1e-2, "centimeter": 1e-2, "centimeters": 1e-2, "centimetre": 1e-2, "centimetres": 1e-2,
    "m": 1.0, "meter": 1.0, "meters": 1.0, "metre": 1.0, "metres": 1.0,
    "in": 0.0254, "inch": 0.0254, "inches": 0.0254,
}  # fmt: skip
"""Length unit -> metres."""
_AREA_UNITS = {"mm2": 1e-6, "mm^2": 1e-6, "cm2": 1e-4, "cm^2": 1e-4, "m2": 1.0, "m^2": 1.0, "in2": 0.0254**2,
               "in^2": 0.0254**2, "sq in": 0.0254**2, "sqin": 0.0254**2}  # fmt: skip
PRESSURE_UNITS = {
    "pa": 1.0, "kpa": 1e3, "mpa": 1e6, "psi": 6894.757293168, "mmhg": 133.322387415, "bar": 1e5,
    "kg/cm2": G0 * 1e4, "kgf/cm2": G0 * 1e4, "n/cm2": 1e4, "g/cm2": G0 * 10.0, "n/mm2": 1e6, "atm": 101325.0,
}  # fmt: skip
"""Pressure unit (lower case) -> pascals."""
FORCE_UNITS = {"n": 1.0, "lbs": 4.4482216152605, "lb": 4.4482216152605, "lbf": 4.4482216152605, "kgs": G0,
               "kg": G0, "kgf": G0, "g": G0 * 1e-3}  # fmt: skip
"""Force unit (lower case) -> newtons (per sensel)."""

_KEY_RE = re.compile(r"^[A-Z][A-Z0-9_]*:?$")
_NUM_UNIT_RE = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*(.*?)\s*$")
_RAW_SUM_RE = re.compile(r"Raw\s*Sum\s*=[\s,]*([-+]?\d+(?:\.\d*)?)", re.IGNORECASE)
_FRAME_RE = re.compile(r"^Frame\s+(\d+)\b\s*(?:,(.*)|(.*))$", re.IGNORECASE)
"""``Frame N`` then optionally ``, <time>, ..., Raw Sum=,,S`` (I-Scan) or other text (ignored)."""


class _BadFrame(Exception):
    def __init__(self, line: int, message: str, frame: int | None) -> None:
        super().__init__(message)
        self.line, self.message, self.frame = line, message, frame


@dataclass
class _Frames:
    numbers: list[int] = field(default_factory=list)
    lines: list[int] = field(default_factory=list)
    times: list[float | None] = field(default_factory=list)
    grids: list[NDArray[np.float64]] = field(default_factory=list)
    masks: list[NDArray[np.bool_]] = field(default_factory=list)
    dropped: list[dict[str, Any]] = field(default_factory=list)


def _read_lines(p: Path) -> list[str]:
    try:
        data = p.read_bytes()
    except FileNotFoundError:
        raise LogFormatError(f"{p}: no such file") from None
    except IsADirectoryError:
        raise LogFormatError(f"{p}: is a directory, expected a Tekscan ASCII export") from None
    except OSError as exc:
        raise LogFormatError(f"{p}: cannot read ({exc.strerror})") from None
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError:
        text = data.decode("latin-1")  # Windows exports: header paths/comments in a legacy code page
    if "\x00" in text:
        line = text.count("\n", 0, text.index("\x00")) + 1
        raise LogFormatError(f"{p}:{line}: a NUL byte; not a Tekscan ASCII export (a binary file?)")
    return text.replace("\r\n", "\n").replace("\r", "\n").split("\n")


def _parse_header(lines: list[str], where: str) -> tuple[dict[str, str], dict[str, int], int]:
    """Header ``KEY value`` lines -> (values, 1-based line of each key, index of the ASCII_DATA line)."""
    header: dict[str, str] = {}
    line_of: dict[str, int] = {}
    last: str | None = None
    for i, raw in enumerate(lines):
        s = raw.strip()
        if s.upper().startswith("ASCII_DATA"):
            return header, line_of, i
        if not s:
            continue
        if _FRAME_RE.match(s):
            break
        key, _, value = s.partition(" ")
        if last == "COMMENTS" and not _KEY_RE.match(key):
            header["COMMENTS"] = (header["COMMENTS"] + "\n" + s).strip()
            continue
        key = key.rstrip(":")
        key = key.upper() if _KEY_RE.match(key) else key
        header[key] = value.strip()
        line_of.setdefault(key, i + 1)
        last = key
    raise LogFormatError(
        f"{where}: no 'ASCII_DATA @@' line; not a Tekscan ASCII movie export (a header of 'KEY value' lines, "
        "then 'ASCII_DATA @@' and the frames)"
    )


def _header_int(header: dict[str, str], key: str, where: str, line_of: dict[str, int]) -> int:
    if key not in header:
        raise LogFormatError(f"{where}: header has no {key} line; a Tekscan export gives ROWS and COLS")
    try:
        v = int(header[key].split()[0])
    except (ValueError, IndexError):
        raise LogFormatError(f"{where}:{line_of[key]}: {key} {shorten(header[key])} is not an integer") from None
    if v <= 0:
        raise LogFormatError(f"{where}:{line_of[key]}: {key} must be positive, got {v}")
    return v


def _quantity(header: dict[str, str], key: str, units: dict[str, float], where: str, line_of: dict[str, int]) -> float:
    """``KEY <number> <unit>`` -> number x units[unit] (SI)."""
    m = _NUM_UNIT_RE.match(header[key])
    unit = m.group(2).lower() if m else ""
    if m is None or unit not in units:
        raise LogFormatError(
            f"{where}:{line_of[key]}: {key} {shorten(header[key])} is not '<number> <unit>' with a unit among "
            f"{', '.join(sorted(set(units)))}"
        )
    value = float(m.group(1)) * units[unit]
    if not (math.isfinite(value) and value > 0):
        raise LogFormatError(f"{where}:{line_of[key]}: {key} must be positive, got {shorten(header[key])}")
    return value


def _n_lines(lines: list[str]) -> int:
    """Number of lines of the file (the empty string after a final newline is not a line)."""
    return len(lines) - 1 if lines and lines[-1] == "" else len(lines)


def _parse_frame_line(s: str, line: int) -> tuple[int, float | None, float | None]:
    m = _FRAME_RE.match(s)
    if m is None:
        raise _BadFrame(line, f"malformed frame line {shorten(s[:60])}; expected 'Frame <number>[, <time>, ...]'", None)
    number = int(m.group(1))
    rest = m.group(2)
    t: float | None = None
    raw_sum: float | None = None
    if rest:
        first = rest.split(",")[0].strip()
        if first:
            try:
                t = float(first)
            except ValueError:
                raise _BadFrame(line, f"frame time {shorten(first)} is not a number", number) from None
            if not math.isfinite(t):
                raise _BadFrame(line, f"frame time {shorten(first)} is not finite", number)
        rs = _RAW_SUM_RE.search(rest)
        if rs:
            raw_sum = float(rs.group(1))
        elif "raw sum" in rest.lower():
            raise _BadFrame(line, "malformed 'Raw Sum=' field on the frame line", number)
    return number, t, raw_sum


def _parse_grid(
    lines: list[str], start: int, rows: int, cols: int, number: int, frame_line: int
) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Rows ``lines[start:start+rows]`` -> (values (rows, cols) with B as 0, B mask (rows, cols))."""
    cells: list[list[str]] = []
    for r in range(rows):
        k = start + r
        if k >= _n_lines(lines):
            raise _BadFrame(
                _n_lines(lines), f"file ends inside frame {number} (line {frame_line}) after {r} of {rows} rows", number
            )
        s = lines[k].strip()
        if not s or s == "@@" or _FRAME_RE.match(s):
            raise _BadFrame(k + 1, f"frame {number} (line {frame_line}) has {r} rows, expected {rows}", number)
        row = [c.strip() for c in s.split(",")]
        if len(row) == cols + 1 and row[-1] == "":
            row.pop()
        if len(row) != cols:
            cut = k == _n_lines(lines) - 1 and len(row) < cols
            what = "file ends inside a row" if cut else "malformed row"
            raise _BadFrame(k + 1, f"frame {number}: {what}: {len(row)} cells, expected {cols} (COLS)", number)
        cells.append(row)
    arr = np.array(cells, dtype=np.str_)
    mask = np.char.upper(arr) == "B"
    try:
        values = np.where(mask, "0", arr).astype(np.float64)
    except ValueError:
        for r in range(rows):
            for c in range(cols):
                if mask[r, c]:
                    continue
                try:
                    float(arr[r, c])
                except ValueError:
                    what = "empty cell" if arr[r, c] == "" else f"cell {shorten(str(arr[r, c]))} is not a number or B"
                    raise _BadFrame(start + r + 1, f"frame {number}, row {r}, column {c}: {what}", number) from None
        raise  # pragma: no cover - astype and float agree
    bad = ~np.isfinite(values)
    if bad.any():
        r, c = np.argwhere(bad)[0]
        raise _BadFrame(
            start + r + 1, f"frame {number}, row {r}, column {c}: cell {shorten(str(arr[r, c]))} is not finite", number
        )
    return values, mask


def _read_frames(
    lines: list[str], first: int, rows: int, cols: int, where: str, allow_truncated: bool
) -> tuple[_Frames, bool]:
    """Frames from ``lines[first:]``; returns them and whether the ``@@`` end marker was seen."""
    fr = _Frames()
    k, n = first, len(lines)
    ended = False

    def fail(err: _BadFrame, frame_index: int) -> int:
        if not allow_truncated:
            hint = " (pass allow_truncated=True / --allow-truncated to keep the complete frames)"
            raise LogFormatError(f"{where}:{err.line}: {err.message}{hint}")
        fr.dropped.append({"frame": err.frame, "line": err.line, "reason": err.message})
        j = max(err.line - 1, frame_index + 1)  # resynchronise on the next frame line (or the end marker)
        while j < n:
            s = lines[j].strip()
            if s == "@@" or _FRAME_RE.match(s):
                return j
            j += 1
        return n

    while k < n:
        s = lines[k].strip()
        if not s:
            k += 1
            continue
        if s == "@@":
            ended = True
            break
        try:
            number, t, raw_sum = _parse_frame_line(s, k + 1)
            values, mask = _parse_grid(lines, k + 1, rows, cols, number, k + 1)
            if raw_sum is not None:
                total = float(values[~mask].sum())
                if abs(total - raw_sum) > 1e-6 * max(1.0, abs(raw_sum)):
                    raise _BadFrame(
                        k + 1,
                        f"frame {number}: Raw Sum on the frame line is {raw_sum:g} but its cells sum to "
                        f"{total:g} (corrupted frame)",
                        number,
                    )
        except _BadFrame as err:
            k = fail(err, k)
            continue
        fr.numbers.append(number)
        fr.lines.append(k + 1)
        fr.times.append(t)
        fr.grids.append(values)
        fr.masks.append(mask)
        k += 1 + rows
    return fr, ended


def _units(
    header: dict[str, str], where: str, line_of: dict[str, int], area: float
) -> tuple[str, float, float | None, Calibration | None]:
    """-> (reading_units, factor to them, saturation in them, calibration)."""
    units = header.get("UNITS", "raw").strip()
    u = units.lower()
    if u == "raw":
        cal = None
        cp = header.get("CALIBRATION_POINT_1")
        m = re.match(r"\s*([\d.eE+-]+)\s*\(\s*kgs?\s*\)\s*([\d.eE+-]+)\s*\(\s*raw sum\s*\)", cp or "", re.IGNORECASE)
        if m and float(m.group(2)) > 0:
            cal = Calibration(gain=np.asarray(float(m.group(1)) * G0 / float(m.group(2))), offset=np.asarray(0.0))
        return "raw", 1.0, RAW_SATURATION, cal
    if u in PRESSURE_UNITS:
        factor = PRESSURE_UNITS[u] * area
        sat = None
        if "SATURATION_PRESSURE" in header:
            sat = _quantity(header, "SATURATION_PRESSURE", PRESSURE_UNITS, where, line_of) * area
        return "N", factor, sat, None
    if u in FORCE_UNITS:
        return "N", FORCE_UNITS[u], None, None
    valid = ["raw", f"a pressure ({', '.join(sorted(PRESSURE_UNITS))})", f"a force ({', '.join(sorted(FORCE_UNITS))})"]
    raise LogFormatError(unknown_choice("UNITS", units, valid, where=f"{where}:{line_of.get('UNITS', 0)}"))


def import_tekscan(path: str | os.PathLike[str], *, allow_truncated: bool = False) -> DemoLog:
    """Read a Tekscan ASCII movie export (I-Scan or F-Scan) into a :class:`DemoLog`.

    Parameters
    ----------
    path : path
        The export (``.csv`` / ``.asf`` / ``.txt``).
    allow_truncated : bool
        Keep the complete, well-formed frames of a file that is cut short or has malformed
        frames, instead of failing; ``meta['frames_dropped']`` (and ``meta['dropped']``: frame,
        line and reason of each bad frame seen) say what was left out.

    Returns
    -------
    DemoLog
        time (T,) [s]; readings (T, N), N = cells inside the sensor map, in "raw" or [N] per
        sensel; the layout built from the grid (see module docstring); meta: device, source,
        rate [Hz], ``original_units``, ``tekscan_header`` (every header line), ``grid``
        (rows, cols, spacings [m], sensel area [m²]), ``frames_dropped``, ``b_cells_zeroed``.

    Raises
    ------
    LogFormatError
        ``path:LINE: ...``: not an export, a missing/malformed header value, a file cut short,
        a malformed frame, a Raw Sum mismatch, non-increasing frame times, an out-of-range value.
    """
    p = Path(path)
    where = str(p)
    lines = _read_lines(p)
    header, line_of, data_line = _parse_header(lines, where)
    grid = _grid_geometry(header, where, line_of)
    reading_units, factor, saturation, calibration = _units(header, where, line_of, grid.sensel_area)
    spf = _seconds_per_frame(header, where, line_of)
    fr, ended = _read_frames(lines, data_line + 1, grid.rows, grid.cols, where, allow_truncated)
    start_frame, end_frame = _header_frame_range(header)
    expected = end_frame - start_frame + 1 if start_frame is not None and end_frame is not None else None
    if expected is not None and len(fr.numbers) < expected and not allow_truncated:
        raise LogFormatError(
            f"{where}:{_n_lines(lines)}: file cut short: {len(fr.numbers)} frames, but the header says frames "
            f"{start_frame}..{end_frame} ({expected}){'' if ended else '; no @@ end marker'} "
            "(pass allow_truncated=True / --allow-truncated to keep the complete frames)"
        )
    if not fr.numbers:
        raise LogFormatError(f"{where}: no complete frame after the ASCII_DATA line (line {data_line + 1})")
    dropped = (expected - len(fr.numbers)) if expected is not None else len(fr.dropped)
    dropped = max(dropped, len(fr.dropped))
    rr, cc, grids, b_zeroed = _in_map_cells(fr, where)
    readings = grids[:, rr, cc] * factor  # B cells already read 0
    time = _frame_times(fr, spf, start_frame, where)
    layout = _grid_layout(header, line_of, grid, rr, cc, where, reading_units, saturation, calibration)
    rate = 1.0 / spf if spf is not None else (float(1.0 / np.median(np.diff(time))) if time.size > 1 else None)
    meta: dict[str, Any] = {
        "device": layout.name,
        "task": None,
        "subject": None,
        "source": where,
        "rate": rate,
        "original_units": header.get("UNITS", "raw"),
        "tekscan_header": header,
        "grid": grid._asdict(),
        "frame_numbers": [fr.numbers[0], fr.numbers[-1]],
        "frames_expected": expected,
        "frames_dropped": int(dropped),
        "dropped": fr.dropped,
        "b_cells_zeroed": b_zeroed,
    }
    log = DemoLog(time=time, readings=readings, layout=layout, meta=meta)
    try:
        log.validate(where=where)
    except LogFormatError as err:
        raise remap_frame_error(err, where, np.array(fr.lines, dtype=np.int64), fr.numbers) from None
    return log


class _Grid(NamedTuple):
    """The export's sensel grid: ROWS x COLS cells at ROW_SPACING, COL_SPACING [m], each SENSEL_AREA [m²]."""

    rows: int
    cols: int
    row_spacing: float
    col_spacing: float
    sensel_area: float


def _grid_geometry(header: dict[str, str], where: str, line_of: dict[str, int]) -> _Grid:
    """The grid of the header (the sensel area defaults to the product of the spacings)."""
    rows = _header_int(header, "ROWS", where, line_of)
    cols = _header_int(header, "COLS", where, line_of)
    for key in ("ROW_SPACING", "COL_SPACING"):
        if key not in header:
            raise LogFormatError(f"{where}: header has no {key} line (sensel pitch, e.g. '{key} 5.08 mm')")
    row_sp = _quantity(header, "ROW_SPACING", LENGTH_UNITS, where, line_of)
    col_sp = _quantity(header, "COL_SPACING", LENGTH_UNITS, where, line_of)
    if "SENSEL_AREA" in header:
        area = _quantity(header, "SENSEL_AREA", _AREA_UNITS, where, line_of)
    else:
        area = row_sp * col_sp
    return _Grid(rows, cols, row_sp, col_sp, area)


def _seconds_per_frame(header: dict[str, str], where: str, line_of: dict[str, int]) -> float | None:
    """The header's SECONDS_PER_FRAME [s] (> 0), or None without one."""
    if "SECONDS_PER_FRAME" not in header:
        return None
    try:
        spf = float(header["SECONDS_PER_FRAME"].split()[0])
    except (ValueError, IndexError):
        raise LogFormatError(
            f"{where}:{line_of['SECONDS_PER_FRAME']}: SECONDS_PER_FRAME {shorten(header['SECONDS_PER_FRAME'])} "
            "is not a number"
        ) from None
    if not (math.isfinite(spf) and spf > 0):
        raise LogFormatError(f"{where}:{line_of['SECONDS_PER_FRAME']}: SECONDS_PER_FRAME must be > 0, got {spf}")
    return spf


def _header_frame_range(header: dict[str, str]) -> tuple[int | None, int | None]:
    """START_FRAME and END_FRAME of the header; None for each one that is missing or not an integer.

    END_FRAME is read only after a valid START_FRAME (as the frame count needs both).
    """
    start = end = None
    try:
        start = int(header["START_FRAME"].split()[0])
        end = int(header["END_FRAME"].split()[0])
    except (KeyError, ValueError, IndexError):
        pass
    return start, end


def _in_map_cells(fr: _Frames, where: str) -> tuple[NDArray[np.intp], NDArray[np.intp], NDArray[np.float64], int]:
    """Rows and columns (N,) of the cells inside the map in some frame, the grids (T, rows, cols), B cells zeroed."""
    grids = np.stack(fr.grids)  # (T, rows, cols)
    masks = np.stack(fr.masks)
    in_map = ~masks.all(axis=0)  # (rows, cols): inside the map in at least one frame
    rr, cc = np.nonzero(in_map)
    if rr.size == 0:
        raise LogFormatError(f"{where}: every cell of every frame is B (outside the sensor map); no sensors")
    return rr, cc, grids, int((masks & in_map).sum())


def _frame_times(fr: _Frames, spf: float | None, start_frame: int | None, where: str) -> NDArray[np.float64]:
    """The frames' times [s]: those of the frame lines, else from the frame numbers and SECONDS_PER_FRAME."""
    if all(t is not None for t in fr.times):
        return np.array(fr.times, dtype=np.float64)
    if spf is not None:
        ref = start_frame if start_frame is not None else fr.numbers[0]
        return (np.array(fr.numbers, dtype=np.float64) - ref) * spf
    raise LogFormatError(
        f"{where}: no SECONDS_PER_FRAME in the header and no times on the frame lines; cannot time the frames"
    )


def _grid_layout(
    header: dict[str, str],
    line_of: dict[str, int],
    grid: _Grid,
    rr: NDArray[np.intp],
    cc: NDArray[np.intp],
    where: str,
    reading_units: str,
    saturation: float | None,
    calibration: Calibration | None,
) -> SensorLayout:
    """One sensor per in-map cell (module docstring), the layout named after the SENSOR_TYPE."""
    positions = np.column_stack([cc * grid.col_spacing, -rr * grid.row_spacing, np.zeros(rr.size)])
    sensor_type = header.get("SENSOR_TYPE", "grid").split()[0] if header.get("SENSOR_TYPE") else "grid"
    if len(sensor_type) > 64:
        raise LogFormatError(
            f"{where}:{line_of.get('SENSOR_TYPE', 0)}: SENSOR_TYPE {shorten(sensor_type)} is {len(sensor_type)} "
            "characters; expected a sensor model name (at most 64)"
        )
    return SensorLayout(
        name=f"tekscan-{sensor_type.lower()}",
        names=tuple(f"r{r:02d}c{c:02d}" for r, c in zip(rr.tolist(), cc.tolist(), strict=True)),
        positions=positions,
        normals=np.tile([0.0, 0.0, 1.0], (rr.size, 1)),
        regions=(),
        reading_units=reading_units,
        saturation=saturation,
        torque_origin=positions.mean(axis=0),
        calibration=calibration,
    )
