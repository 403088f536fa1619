"""Every user-caused failure of `pbd import|info|layout` exits 2 with one `pbd: error:` line, no traceback."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest

from pbd.cli import main
from pbd.logs import load
from pbd.sensing import matsuo_prism

TEKSCAN = Path(__file__).resolve().parent / "data" / "tekscan"
ISCAN = TEKSCAN / "iscan_finger_28x28.csv"


def _fail(capsys, argv: list[str]) -> str:
    """Run the CLI, expect exit status 2 and exactly one stderr line; return it without the prefix."""
    rc = main([str(a) for a in argv])
    captured = capsys.readouterr()
    assert rc == 2, captured
    assert "Traceback" not in captured.err
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith("pbd: error: ")
    return lines[0][len("pbd: error: ") :]


@pytest.fixture
def prism_json(tmp_path):
    p = tmp_path / "prism.json"
    assert main(["layout", "prism", "-o", str(p)]) == 0
    return p


def _csv(tmp_path, rows: list[str], header: str | None = None, name: str = "demo.csv") -> Path:
    names = matsuo_prism().names
    header = header or "time," + ",".join(names)
    p = tmp_path / name
    p.write_text(header + "\n" + "\n".join(rows) + "\n")
    return p


def _row(t: float, value: str = "1.0", at: int | None = None) -> str:
    cells = ["0.5"] * 60
    if at is not None:
        cells[at] = value
    return f"{t}," + ",".join(cells)


def test_import_csv_success_and_info(tmp_path, prism_json, capsys):
    p = _csv(tmp_path, [_row(0.0), _row(0.03), _row(0.06)])
    out = tmp_path / "out.h5"
    assert main(["import", "csv", str(p), "--layout", str(prism_json), "-o", str(out), "--label", "grasp"]) == 0
    assert "wrote" in capsys.readouterr().out
    log = load(out)
    assert log.labels.tolist() == ["grasp"] * 3 and log.n_sensors == 60
    assert main(["info", str(out)]) == 0
    text = capsys.readouterr().out
    assert "device:    matsuo-prism" in text
    assert "sensors:   60 (N, saturation 110 N, 6 regions)" in text
    assert "frames:    3" in text and "duration:  0.060 s" in text
    assert "frames per label: grasp: 3" in text
    assert "min 0.5, max 0.5, mean 0.5 N" in text


@pytest.mark.parametrize(
    ("rows", "expected"),
    [
        ([_row(0.0), _row(0.03, "abc", 4)], r"demo\.csv:3: column 'f0p4': 'abc' is not a number"),
        ([_row(0.0), _row(0.03) + ",7"], r"demo\.csv:3: 62 cells, but the header \(line 1\) has 61 columns"),
        ([_row(0.0), _row(0.03), _row(0.02)], r"demo\.csv:4: time earlier than line 3"),
        ([_row(0.0), _row(0.0)], r"demo\.csv:3: same time as line 2"),
        ([_row(0.0), _row(0.03, "nan", 59)], r"demo\.csv:3: sensor 'f5p9': reading is 'nan'"),
        (
            [_row(0.0), _row(0.03), _row(0.06, "111", 12)],
            r"demo\.csv:4: frame 2 \(t=0\.06 s\), sensor 'f1p2': reading 111 N is above the saturation 110 N",
        ),
        ([_row(0.0, "-9", 0)], r"demo\.csv:2: frame 0 \(t=0 s\), sensor 'f0p0': reading -9 N is negative"),
    ],
)
def test_import_csv_row_errors(tmp_path, prism_json, capsys, rows, expected):
    p = _csv(tmp_path, rows)
    msg = _fail(capsys, ["import", "csv", p, "--layout", prism_json, "-o", tmp_path / "out.h5"])
    assert re.search(expected, msg), msg
    assert not (tmp_path / "out.h5").exists()


def test_import_csv_column_and_file_errors(tmp_path, prism_json, capsys):
    names = list(matsuo_prism().names)
    p = _csv(tmp_path, ["0," + ",".join(["1"] * 60)], header="time," + ",".join([*names[:-2], "f9p9", "thumb"]))
    msg = _fail(capsys, ["import", "csv", p, "--layout", prism_json, "-o", tmp_path / "o.h5"])
    assert "demo.csv:1: columns do not match layout 'matsuo-prism'" in msg
    assert "missing sensor column(s) f5p8, f5p9" in msg and "unknown column(s) f9p9, thumb" in msg
    msg = _fail(capsys, ["import", "csv", tmp_path / "nope.csv", "--layout", prism_json, "-o", tmp_path / "o.h5"])
    assert msg.endswith("nope.csv: no such file")
    bad = tmp_path / "bad.json"
    bad.write_text('{"name": "x",\n "sensors": [}\n')
    good = _csv(tmp_path, [_row(0.0)])
    msg = _fail(capsys, ["import", "csv", good, "--layout", bad, "-o", tmp_path / "o.h5"])
    assert "bad.json:2: not valid JSON" in msg
    d = matsuo_prism().to_dict()
    d["sensors"][3]["normal"] = [0.0, 0.0, 0.5]
    bad.write_text(json.dumps(d))
    msg = _fail(capsys, ["import", "csv", good, "--layout", bad, "-o", tmp_path / "o.h5"])
    assert "bad.json: layout 'matsuo-prism': sensor 'f0p3' normal [0.0, 0.0, 0.5] has length 0.5" in msg


def test_outputs_refused(tmp_path, prism_json, capsys):
    p = _csv(tmp_path, [_row(0.0), _row(0.03)])
    out = tmp_path / "out.h5"
    assert main(["import", "csv", str(p), "--layout", str(prism_json), "-o", str(out)]) == 0
    capsys.readouterr()
    msg = _fail(capsys, ["import", "csv", p, "--layout", prism_json, "-o", out])
    assert "out.h5: output exists already; pass --force" in msg
    assert main(["import", "csv", str(p), "--layout", str(prism_json), "-o", str(out), "--force"]) == 0
    before = p.read_bytes()
    msg = _fail(capsys, ["import", "csv", p, "--layout", prism_json, "-o", p, "--force"])
    assert "demo.csv: is the input CSV" in msg and "an input is never overwritten" in msg
    assert p.read_bytes() == before
    msg = _fail(capsys, ["layout", "prism", "-o", prism_json])
    assert "prism.json: output exists already" in msg


def test_import_tekscan_errors_and_truncation(tmp_path, capsys):
    lines = ISCAN.read_text().splitlines()
    starts = [i + 1 for i, ln in enumerate(lines) if ln.startswith("Frame")]
    cut = tmp_path / "cut.csv"
    cut.write_text("\n".join(lines[: starts[10] + 5]))  # frames 1..10 and 5 rows of frame 11
    msg = _fail(capsys, ["import", "tekscan", cut, "-o", tmp_path / "t.h5"])
    assert msg.startswith(f"{cut}:{starts[10] + 5}: file ends inside frame 11 (line {starts[10]}) after 5 of 28 rows")
    out = tmp_path / "t.h5"
    assert main(["import", "tekscan", str(cut), "-o", str(out), "--allow-truncated"]) == 0
    captured = capsys.readouterr()
    assert "dropped 299 frame(s); kept 10" in captured.out
    assert "pbd: warning:" in captured.err and "dropped 299" in captured.err
    assert load(out).meta["frames_dropped"] == 299
    bad = list(lines)
    bad[starts[2] - 1] = bad[starts[2] - 1].replace("Raw Sum=,,308", "Raw Sum=,,309")
    (tmp_path / "sum.csv").write_text("\n".join(bad))
    msg = _fail(capsys, ["import", "tekscan", tmp_path / "sum.csv", "-o", tmp_path / "s.h5"])
    assert f"sum.csv:{starts[2]}: frame 3: Raw Sum on the frame line is 309 but its cells sum to 308" in msg
    bad = list(lines)
    cells = bad[starts[7] + 2].split(",")
    cells[2] = "-"  # frame 8, grid row 2, column 2 (inside the map)
    bad[starts[7] + 2] = ",".join(cells)
    (tmp_path / "cell.csv").write_text("\n".join(bad))
    msg = _fail(capsys, ["import", "tekscan", tmp_path / "cell.csv", "-o", tmp_path / "c.h5"])
    assert f"cell.csv:{starts[7] + 3}: frame 8, row 2, column 2: cell '-' is not a number or B" in msg
    msg = _fail(capsys, ["import", "tekscan", tmp_path / "t.h5", "-o", tmp_path / "x.h5"])
    assert "t.h5" in msg and "not a Tekscan ASCII" in msg


def test_info_errors(tmp_path, capsys):
    msg = _fail(capsys, ["info", tmp_path / "none.h5"])
    assert msg.endswith("none.h5: no such file")
    txt = tmp_path / "log.h5"
    txt.write_text("not hdf5")
    assert "log.h5: not an HDF5 file" in _fail(capsys, ["info", txt])
    other = tmp_path / "other.h5"
    with h5py.File(other, "w") as f:
        f.attrs["schema"] = "something/2"
    assert "other.h5: schema 'something/2' is not supported; expected 'pbd.demo/1'" in _fail(capsys, ["info", other])
    with h5py.File(other, "w") as f:
        f.attrs["schema"] = "pbd.demo/1"
        f["time"] = np.arange(3.0)
    assert "missing dataset(s) /readings, /layout, /meta" in _fail(capsys, ["info", other])
    # a valid file, then one reading corrupted
    good = tmp_path / "good.h5"
    p = _csv(tmp_path, [_row(0.0), _row(0.03), _row(0.06)])
    prism = tmp_path / "p.json"
    matsuo_prism().save_json(prism)
    assert main(["import", "csv", str(p), "--layout", str(prism), "-o", str(good)]) == 0
    capsys.readouterr()
    with h5py.File(good, "r+") as f:
        r = f["readings"][()]
        del f["readings"]
        r[1, 33] = np.inf
        f["readings"] = r
    msg = _fail(capsys, ["info", good])
    assert "good.h5: frame 1 (t=0.03 s), sensor 'f3p3': reading is inf" in msg


def test_layout_command(tmp_path, capsys):
    assert main(["layout", "prism"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["schema"] == "pbd.layout/1" and len(d["sensors"]) == 60
    msg = _fail(capsys, ["layout", "hexapod"])
    assert "unknown layout 'hexapod'; valid: prism, glove (or a layout .json file or a .h5 log)" in msg
    out = tmp_path / "copy.json"
    assert main(["layout", "prism", "-o", str(out)]) == 0
    assert "r = 95.9 mm" in capsys.readouterr().out
    assert main(["layout", str(out)]) == 0  # a user's JSON is validated and echoed
    assert json.loads(capsys.readouterr().out)["name"] == "matsuo-prism"


def test_layout_glove_reference(tmp_path, capsys):
    pytest.importorskip("pbd.sensing.glove")
    out = tmp_path / "glove.json"
    assert main(["layout", "glove", "-o", str(out)]) == 0
    assert "360 sensors (raw)" in capsys.readouterr().out
    d = json.loads(out.read_text())
    assert len(d["sensors"]) == 360 and d["saturation"] == 255.0


def test_console_entry_point_prints_one_line(tmp_path):
    """The real process: exit status 2, one `pbd: error:` line, no traceback."""
    bad = tmp_path / "demo.csv"
    bad.write_text("time,f0p0\n0,1\n")
    proc = subprocess.run(
        [sys.executable, "-m", "pbd.cli", "info", str(bad)], capture_output=True, text=True, timeout=120
    )
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        f"pbd: error: {bad}: not an HDF5 file; expected a pbd.demo/1 log "
        "(import CSV or Tekscan exports with `pbd import`)"
    ]
    assert "Traceback" not in proc.stderr


def test_qa_binary_layout_decimal_comma_folder_output_one_frame(tmp_path, prism_json, capsys):
    """QA regressions: a PNG / .h5 as --layout (was a UnicodeDecodeError traceback), a decimal-comma
    CSV (hint), an existing folder as -o without --force (was "pass --force"), a one-frame import
    (printed "at nan Hz")."""
    png = tmp_path / "img.png"
    png.write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(range(256)))
    good = _csv(tmp_path, [_row(0.0), _row(0.03)])
    msg = _fail(capsys, ["import", "csv", good, "--layout", png, "-o", tmp_path / "o.h5"])
    assert msg.startswith(f"{png}: not a JSON text file (byte 0x89 at offset 0 is not UTF-8)") and "pbd.layout/1" in msg
    msg = _fail(capsys, ["layout", png])
    assert "img.png: not a JSON text file" in msg
    names = matsuo_prism().names
    comma = tmp_path / "comma.csv"
    comma.write_text("time;" + ";".join(names) + "\n0,03;" + ";".join(["1,5"] * 60) + "\n")
    msg = _fail(capsys, ["import", "csv", comma, "--layout", prism_json, "-o", tmp_path / "o.h5"])
    assert "comma.csv:2: column 'time': '0,03' is not a number (decimal comma?" in msg
    folder = tmp_path / "out_dir"
    folder.mkdir()
    msg = _fail(capsys, ["import", "csv", good, "--layout", prism_json, "-o", folder])
    assert msg == f"{folder}: is a directory; give a file path"
    one = _csv(tmp_path, [_row(0.0)], name="one.csv")
    assert main(["import", "csv", str(one), "--layout", str(prism_json), "-o", str(tmp_path / "one.h5")]) == 0
    out = capsys.readouterr().out
    assert "1 frame x 60 sensors" in out and "no frame rate" in out and "nan" not in out


def test_closed_stdout_pipe_is_not_a_traceback(tmp_path, prism_json, capfd, monkeypatch):
    """QA regression: `pbd info log.h5 | head -1` ended in a BrokenPipeError traceback."""
    import pbd.logs.info as info  # the handler imports summarize from here when it runs (lazy CLI)

    p = _csv(tmp_path, [_row(0.0), _row(0.03)])
    out = tmp_path / "out.h5"
    assert main(["import", "csv", str(p), "--layout", str(prism_json), "-o", str(out)]) == 0

    def reader_went_away(log):
        raise BrokenPipeError(32, "Broken pipe")

    monkeypatch.setattr(info, "summarize", reader_went_away)
    redirected = []  # main() points stdout at /dev/null so that the exit flush cannot fail again
    monkeypatch.setattr("pbd.cli.os.dup2", lambda fd, fd2: redirected.append(fd2))
    assert main(["info", str(out)]) == 141
    assert redirected == [sys.stdout.fileno()]
    assert "Traceback" not in capfd.readouterr().err


def test_import_csv_layout_may_be_a_reference_device_name(tmp_path, capsys):
    """QA finding: `--layout prism` (the name `pbd layout prism` takes) was 'cannot read layout file'."""
    p = _csv(tmp_path, [_row(0.0), _row(0.03)])
    out = tmp_path / "out.h5"
    assert main(["import", "csv", str(p), "--layout", "prism", "-o", str(out)]) == 0
    assert load(out).layout == matsuo_prism()
    capsys.readouterr()
    msg = _fail(capsys, ["import", "csv", p, "--layout", "prsm", "-o", tmp_path / "o.h5"])
    assert "unknown layout 'prsm'; valid: prism, glove (or a layout .json file or a .h5 log)" in msg


@pytest.mark.parametrize(
    ("error", "expected"),
    [
        (PermissionError(13, "Permission denied", "/data/out.h5"), "pbd: error: '/data/out.h5': Permission denied"),
        (OSError(28, "No space left on device"), "pbd: error: No space left on device"),
    ],
)
def test_os_error_is_one_line(monkeypatch, capsys, error, expected):
    """An OSError the library did not turn into a PbdError (the system refused a file operation) is one line, exit 2."""
    import pbd.cli

    def refuse(argv):
        raise error

    monkeypatch.setattr(pbd.cli, "_chosen_command", refuse)
    assert main(["info", "x.h5"]) == 2
    err = capsys.readouterr().err
    assert err == expected + "\n"


def test_a_defect_is_not_hidden(monkeypatch):
    """Any other exception is a defect of pbd, not a user error: it propagates (a traceback for the report)."""
    import pbd.cli

    def broken(argv):
        raise ZeroDivisionError("a bug")

    monkeypatch.setattr(pbd.cli, "_chosen_command", broken)
    with pytest.raises(ZeroDivisionError, match="a bug"):
        main(["info", "x.h5"])
