"""`pbd render` and `pbd robots` through the CLI entry point."""

from __future__ import annotations

import pytest

from pbd.cli import main


def test_render_robot_scene(tmp_path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "tri.png"
    assert (
        main(["render", "trifinger", "--posture", "grasp", "--out", str(out), "--width", "160", "--height", "120"]) == 0
    )
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "wrote" in capsys.readouterr().out
    # refuses to overwrite without --force
    assert main(["render", "trifinger", "--out", str(out), "--width", "160", "--height", "120"]) == 2
    assert "output exists" in capsys.readouterr().err
    assert main(["render", "trifinger", "--out", str(out), "--width", "160", "--height", "120", "--force"]) == 0


def test_render_errors(tmp_path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["render", "no_such_robot", "--out", str(tmp_path / "x.png")]) == 2
    assert "unknown robot 'no_such_robot'; valid: allegro_left, allegro_right" in capsys.readouterr().err
    assert main(["render", "trifinger", "--posture", "fist", "--out", str(tmp_path / "x.png")]) == 2
    assert "postures" in capsys.readouterr().err


def test_robots_listing(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["robots"]) == 0
    names = capsys.readouterr().out.split()
    assert {"allegro_left", "allegro_right", "trifinger"} <= set(names)
    assert main(["robots", "trifinger"]) == 0
    text = capsys.readouterr().out
    assert "finger0->f0p5" in text and "finger0_upper_joint" in text
