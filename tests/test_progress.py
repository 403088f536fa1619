"""The one progress component (pbd.progress): clamped, complete at the end, line mode without a TTY."""

from __future__ import annotations

import io
import re

import pytest

from pbd.progress import Progress

PCT = re.compile(r"(\d+)%")
ETA = re.compile(r"<(-?[\d:]+|\?)")


def _lines(text: str) -> list[str]:
    return [ln for ln in text.split("\n") if ln]


@pytest.mark.parametrize("total", [48.61, 1e-3, 7.0, 1234.5])
def test_line_mode_without_a_tty_clamps_and_reaches_100(total):
    s = io.StringIO()
    bar = Progress(total, "execute ", stream=s, log_interval=0.0, tty=False)
    for done in (-1.0, 0.0, 0.3 * total, total, 1.7 * total):  # overshoot: never > 100 %, never a negative ETA
        bar.update(done)
    bar.close(total * 1.0001)
    out = s.getvalue()
    assert "\r" not in out
    lines = _lines(out)
    assert len(lines) == 6
    pcts = [int(PCT.search(ln).group(1)) for ln in lines]
    assert pcts == sorted(pcts) and pcts[0] == 0 and pcts[-1] == 100 and max(pcts) == 100
    assert all(not ETA.search(ln) or not ETA.search(ln).group(1).startswith("-") for ln in lines)
    assert lines[-1].startswith("execute 100%")


def test_line_mode_prints_at_most_every_log_interval():
    s = io.StringIO()
    bar = Progress(10.0, "x", stream=s, log_interval=3600.0, tty=False)
    for i in range(1000):
        bar.update(i / 100)
    assert s.getvalue() == ""  # nothing before the interval
    bar.close()
    (line,) = _lines(s.getvalue())
    assert "100%" in line and "10.00/10.00" in line


def test_interrupted_close_keeps_the_position_and_says_why():
    s = io.StringIO()
    bar = Progress(40.0, "execute", stream=s, log_interval=0.0, tty=False)
    bar.update(10.0)
    bar.close(10.0, note="interrupted")
    last = _lines(s.getvalue())[-1]
    assert "25%" in last and "10.00/40.00" in last and last.endswith("interrupted")


def test_terminal_mode_uses_tqdm_and_ends_on_one_line():
    s = io.StringIO()
    bar = Progress(5, "batch", stream=s, tty=True, unit="item", decimals=0)
    for k in range(1, 6):
        bar.update(k, note=f"{k} done, 0 failed")
    bar.close()
    out = s.getvalue()
    assert out.endswith("\n") and out.count("\n") == 1  # redrawn in place with \r
    assert "100%" in out.rsplit("\r", 1)[-1] and "5/5 item" in out


def test_disabled_prints_nothing():
    s = io.StringIO()
    bar = Progress(3.0, stream=s, enabled=False, tty=False, log_interval=0.0)
    bar.update(1.0)
    bar.close()
    assert s.getvalue() == ""


def test_zero_total_is_done():
    s = io.StringIO()
    bar = Progress(0.0, "video", stream=s, tty=False, log_interval=0.0)
    bar.update(0.0)
    bar.close()
    assert all("-" not in ln.split("|")[0] for ln in _lines(s.getvalue()))
