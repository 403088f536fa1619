"""Tekscan ASCII movie import: both real exports (I-Scan raw, F-Scan KPa), B cells, units, Raw Sum,
truncated and corrupted copies."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from pbd.errors import LogFormatError
from pbd.logs import import_tekscan, load, save

DATA = Path(__file__).resolve().parent / "data" / "tekscan"  # copies of ../shared/data/tekscan
ISCAN = DATA / "iscan_finger_28x28.csv"
FSCAN = DATA / "fscan_insole_60x21.asf"


def _grids(path: Path, rows: int):
    """Independent reading of an export: per frame (frame line, grid of str cells)."""
    lines = path.read_text().splitlines()
    out = []
    for i, ln in enumerate(lines):
        if ln.startswith("Frame"):
            out.append((ln, [lines[i + 1 + r].split(",") for r in range(rows)]))
    return out


@pytest.fixture(scope="module")
def iscan():
    return import_tekscan(ISCAN)


@pytest.fixture(scope="module")
def fscan():
    return import_tekscan(FSCAN)


def test_iscan_grid_units_time(iscan):
    frames = _grids(ISCAN, 28)
    assert iscan.n_frames == 309 == len(frames)
    in_map = [(r, c) for r in range(28) for c in range(28) if frames[0][1][r][c] != "B"]
    assert iscan.n_sensors == len(in_map) == 484
    assert iscan.layout.names[0] == "r{:02d}c{:02d}".format(*in_map[0]) == "r02c02"
    assert iscan.layout.reading_units == "raw" and iscan.layout.saturation == 255.0
    assert iscan.meta["original_units"] == "raw"
    # per-frame times of the I-Scan frame lines (not a uniform grid: 30 periods are 0.11 s)
    times = [float(ln.split(",")[1]) for ln, _ in frames]
    np.testing.assert_array_equal(iscan.time, times)
    assert iscan.time[-1] == pytest.approx(31.1)
    assert iscan.meta["rate"] == pytest.approx(10.0)  # SECONDS_PER_FRAME 0.1
    # values: frame 0 in layout order equals the file's cells
    np.testing.assert_array_equal(iscan.readings[0], [float(frames[0][1][r][c]) for r, c in in_map])
    # geometry: 0.127 cm pitch, normals +z
    lay = iscan.layout
    a, b, c = lay.index("r02c02"), lay.index("r02c03"), lay.index("r03c02")
    np.testing.assert_allclose(lay.positions[b] - lay.positions[a], [0.00127, 0, 0], atol=1e-15)
    np.testing.assert_allclose(lay.positions[c] - lay.positions[a], [0, -0.00127, 0], atol=1e-15)
    np.testing.assert_array_equal(lay.normals, np.tile([0, 0, 1.0], (484, 1)))
    assert lay.region_names == ()


def test_iscan_raw_sum_equals_frame_sum(iscan):
    sums = [float(re.search(r"Raw Sum=,,(\d+)", ln).group(1)) for ln, _ in _grids(ISCAN, 28)]
    np.testing.assert_array_equal(iscan.readings.sum(axis=1), sums)
    assert sums[0] == 310.0


def test_fscan_pressure_converted_to_newtons(fscan):
    frames = _grids(FSCAN, 60)
    assert fscan.n_frames == 205 == len(frames)
    assert fscan.n_sensors == 955
    assert fscan.layout.reading_units == "N"
    assert fscan.meta["original_units"] == "KPa"
    area = 25.8064e-6  # SENSEL_AREA 25.8064 mm2
    assert fscan.meta["grid"]["sensel_area"] == pytest.approx(area)
    assert fscan.layout.saturation == pytest.approx(1514.73e3 * area)  # SATURATION_PRESSURE 1514.73 KPa
    in_map = [(r, c) for r in range(60) for c in range(21) if frames[0][1][r][c] != "B"]
    kpa = np.array([[float(g[r][c]) for r, c in in_map] for _, g in frames])
    np.testing.assert_allclose(fscan.readings, kpa * 1e3 * area, rtol=1e-12)
    np.testing.assert_allclose(fscan.time, np.arange(205) * 0.032, atol=1e-12)  # SECONDS_PER_FRAME
    assert fscan.meta["rate"] == pytest.approx(31.25)
    lay = fscan.layout
    d = lay.positions[lay.index("r00c10")] - lay.positions[lay.index("r00c09")]
    np.testing.assert_allclose(d, [0.00508, 0, 0], atol=1e-15)
    np.testing.assert_allclose(lay.torque_origin, lay.positions.mean(axis=0))
    hdr = fscan.meta["tekscan_header"]
    assert hdr["SENSOR_TYPE"] == "FSCAN" and hdr["COMMENTS"] == "overground walk p10"
    assert hdr["CALIBRATION_MODE_1"] == "Walk"
    assert fscan.meta["frames_dropped"] == 0


def test_real_files_round_trip_compactly(tmp_path, iscan):
    out = save(iscan, tmp_path / "iscan.h5")
    back = load(out)
    np.testing.assert_array_equal(back.readings, iscan.readings)
    assert back.layout == iscan.layout
    assert back.meta["tekscan_header"]["SENSOR_TYPE"] == "6900"
    assert out.stat().st_size < ISCAN.stat().st_size / 10


# ---------------------------------------------------------------- damaged copies


def times_of(path: Path) -> list[float]:
    return [float(ln.split(",")[1]) for ln in path.read_text().splitlines() if ln.startswith("Frame")]


def _copy(tmp_path: Path, lines: list[str], name: str = "cut.csv") -> Path:
    p = tmp_path / name
    p.write_text("\n".join(lines))
    return p


def _frame_line_numbers(lines: list[str]) -> list[int]:
    return [i + 1 for i, ln in enumerate(lines) if ln.startswith("Frame")]


def test_cut_inside_a_frame(tmp_path):
    lines = ISCAN.read_text().splitlines()
    starts = _frame_line_numbers(lines)
    cut = starts[99] + 10  # frame 100's line plus 10 rows; the 10th row cut in half
    kept = [*lines[: cut - 1], lines[cut - 1][:20]]
    p = _copy(tmp_path, kept)
    with pytest.raises(LogFormatError) as info:
        import_tekscan(p)
    msg = str(info.value)
    assert msg.startswith(f"{p}:{cut}: frame 100: file ends inside a row: ")
    assert "--allow-truncated" in msg
    log = import_tekscan(p, allow_truncated=True)
    assert log.n_frames == 99
    assert log.meta["frames_dropped"] == 309 - 99
    full = import_tekscan(ISCAN)
    np.testing.assert_array_equal(log.readings, full.readings[:99])
    p2 = _copy(tmp_path, lines[: starts[49] + 3], name="cut2.csv")  # frame 50 with 3 of 28 rows
    with pytest.raises(
        LogFormatError,
        match=rf"cut2\.csv:{starts[49] + 3}: file ends inside frame 50 "
        rf"\(line {starts[49]}\) after 3 of 28 rows",
    ):
        import_tekscan(p2)


def test_cut_between_frames(tmp_path):
    lines = ISCAN.read_text().splitlines()
    starts = _frame_line_numbers(lines)
    p = _copy(tmp_path, lines[: starts[200] - 1])  # frames 1..200 complete, no @@
    with pytest.raises(
        LogFormatError,
        match=r"file cut short: 200 frames, but the header says frames 1\.\.309 "
        r"\(309\); no @@ end marker",
    ):
        import_tekscan(p)
    log = import_tekscan(p, allow_truncated=True)
    assert log.n_frames == 200 and log.meta["frames_dropped"] == 109


def test_corrupted_cell_and_missing_row(tmp_path):
    lines = ISCAN.read_text().splitlines()
    starts = _frame_line_numbers(lines)
    bad = list(lines)
    row = starts[9] + 5  # 5th grid row of frame 10
    bad[row - 1] = bad[row - 1].replace("0", "x", 1)
    p = _copy(tmp_path, bad)
    with pytest.raises(LogFormatError, match=rf"cut\.csv:{row}: frame 10, row 4, column \d+: cell 'x' is not a number"):
        import_tekscan(p)
    log = import_tekscan(p, allow_truncated=True)
    assert log.n_frames == 308 and log.meta["frames_dropped"] == 1
    assert log.meta["dropped"][0]["frame"] == 10 and log.meta["dropped"][0]["line"] == row
    assert 0.9 not in log.time.tolist()  # frame 10 (t = 0.9 s) is the one left out
    # a frame missing one of its rows
    short = lines[: starts[20] + 3] + lines[starts[20] + 4 :]
    p = _copy(tmp_path, short, name="short.csv")
    with pytest.raises(
        LogFormatError,
        match=rf"short\.csv:{starts[20] + 28}: frame 21 \(line {starts[20]}\) "
        r"has 27 rows, expected 28",
    ):
        import_tekscan(p)
    assert import_tekscan(p, allow_truncated=True).n_frames == 308
    # a row and the blank separator missing: the next frame's line comes early and is kept
    short = lines[: starts[20] + 3] + lines[starts[20] + 4 : starts[21] - 2] + lines[starts[21] - 1 :]
    p = _copy(tmp_path, short, name="short2.csv")
    with pytest.raises(LogFormatError, match=rf"short2\.csv:{starts[20] + 28}: frame 21 .* has 27 rows"):
        import_tekscan(p)
    log = import_tekscan(p, allow_truncated=True)
    assert log.n_frames == 308 and log.meta["dropped"][0]["frame"] == 21
    times = times_of(ISCAN)
    np.testing.assert_array_equal(log.time[19:21], [times[19], times[21]])


def test_raw_sum_mismatch(tmp_path):
    lines = ISCAN.read_text().splitlines()
    starts = _frame_line_numbers(lines)
    bad = list(lines)
    bad[starts[4] - 1] = re.sub(r"Raw Sum=,,(\d+)", lambda m: f"Raw Sum=,,{int(m.group(1)) + 7}", bad[starts[4] - 1])
    p = _copy(tmp_path, bad)
    with pytest.raises(
        LogFormatError,
        match=rf"cut\.csv:{starts[4]}: frame 5: Raw Sum on the frame line is \d+ but "
        r"its cells sum to \d+",
    ):
        import_tekscan(p)
    assert import_tekscan(p, allow_truncated=True).n_frames == 308


# ---------------------------------------------------------------- small synthetic exports


def _export(frames: list[list[str]], *, units: str = "raw", extra: str = "", times: bool = False) -> str:
    head = (
        "DATA_TYPE MOVIE\nVERSION Tekscan 7\nSENSOR_TYPE 5027\nROWS 2\nCOLS 3\nROW_SPACING 0.1 inches\n"
        f"COL_SPACING 2 mm\nSECONDS_PER_FRAME 0.01\n{extra}START_FRAME 1\nEND_FRAME {len(frames)}\nUNITS {units}\n"
        "ASCII_DATA @@\n\n"
    )
    body = ""
    for k, rows in enumerate(frames):
        body += f"Frame {k + 1}" + (f", {0.02 * k},, x" if times else "") + "\n" + "\n".join(rows) + "\n\n"
    return head + body + "@@\n"


def test_b_cells_that_differ_between_frames_read_zero(tmp_path):
    p = tmp_path / "b.asf"
    p.write_text(_export([["B,1,2", "3,B,B"], ["5,B,2", "3,4,B"]]), encoding="utf-8")
    log = import_tekscan(p)
    assert log.layout.names == ("r00c00", "r00c01", "r00c02", "r01c00", "r01c01")  # r01c02 never in the map
    np.testing.assert_array_equal(log.readings, [[0, 1, 2, 3, 0], [5, 0, 2, 3, 4]])
    assert log.meta["b_cells_zeroed"] == 3
    np.testing.assert_allclose(log.time, [0.0, 0.01])
    np.testing.assert_allclose(log.layout.positions[log.layout.index("r01c01")], [0.002, -0.00254, 0])
    assert log.layout.name == "tekscan-5027"


def test_units_and_calibration(tmp_path):
    p = tmp_path / "psi.asf"
    p.write_text(_export([["1,2,3", "4,5,6"]], units="PSI", extra="SENSEL_AREA 0.1 in2\n"))
    log = import_tekscan(p)
    np.testing.assert_allclose(log.readings[0], np.arange(1, 7) * 6894.757293168 * 0.1 * 0.0254**2)
    assert log.layout.saturation is None
    p = tmp_path / "cal.asf"
    p.write_text(_export([["1,2,3", "4,5,6"]], extra="CALIBRATION_POINT_1 10 (Kgs) 2000 (Raw Sum) 9 (Number)\n"))
    log = import_tekscan(p)
    np.testing.assert_allclose(log.layout.to_newtons(log.readings)[0], np.arange(1, 7) * 10 * 9.80665 / 2000)
    p = tmp_path / "odd.asf"
    p.write_text(_export([["1,2,3", "4,5,6"]], units="furlongs"))
    with pytest.raises(
        LogFormatError, match=r"odd\.asf:11: unknown UNITS 'furlongs'; valid: raw, a pressure \(.*\), a force \("
    ):
        import_tekscan(p)


def test_format_errors(tmp_path):
    p = tmp_path / "notes.txt"
    p.write_text("hello\nworld\n")
    with pytest.raises(LogFormatError, match=r"notes\.txt: no 'ASCII_DATA @@' line; not a Tekscan ASCII movie"):
        import_tekscan(p)
    with pytest.raises(LogFormatError, match=r"none\.asf: no such file"):
        import_tekscan(tmp_path / "none.asf")
    p = tmp_path / "rows.asf"
    p.write_text(_export([["1,2,3", "4,5,6"]]).replace("ROWS 2", "ROWS two"))
    with pytest.raises(LogFormatError, match=r"rows\.asf:4: ROWS 'two' is not an integer"):
        import_tekscan(p)
    p = tmp_path / "sat.asf"
    p.write_text(_export([["1,2,3", "4,300,6"], ["1,2,3", "4,5,6"]]))
    with pytest.raises(
        LogFormatError,
        match=r"sat\.asf:14: frame 1 \(t=0 s\), sensor 'r01c01': reading 300 raw is "
        r"above the saturation 255 raw",
    ):
        import_tekscan(p)
    p = tmp_path / "dup.asf"
    p.write_text(_export([["1,2,3", "4,5,6"]] * 3, times=True).replace("Frame 3, 0.04", "Frame 3, 0.02"))
    with pytest.raises(LogFormatError, match=r"dup\.asf:22: frame 3: duplicate time 0\.02 s after 0\.02 s"):
        import_tekscan(p)
    p = tmp_path / "frame.asf"
    p.write_text(_export([["1,2,3", "4,5,6"]] * 2).replace("Frame 2", "Frame two"))
    with pytest.raises(LogFormatError, match=r"frame\.asf:18: malformed frame line 'Frame two'"):
        import_tekscan(p)
