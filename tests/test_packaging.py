"""A wheel carries robots/ and demos/; pbd.resources finds them installed, in a checkout, or by env var."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from pbd.cli import main
from pbd.resources import demos_dir, project_root, robots_dir

ROOT = Path(__file__).resolve().parent.parent


def _resource_files(name: str) -> dict[str, bytes]:
    folder = ROOT / name
    return {
        p.relative_to(folder).as_posix(): p.read_bytes()
        for p in folder.rglob("*")
        if p.is_file() and "__pycache__" not in p.parts
    }


def _copy_source(dest: Path) -> Path:
    """Copy the source files (tracked and new, not ignored) so a stale build/ cannot leak in."""
    try:
        listed = subprocess.run(
            ["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
            cwd=ROOT,
            check=True,
            capture_output=True,
        ).stdout.decode()
        files = [f for f in listed.split("\0") if f and (ROOT / f).is_file()]
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout")
    for rel in files:
        target = dest / rel
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(ROOT / rel, target)
    return dest


def test_checkout_resources_are_the_top_level_folders(monkeypatch):
    monkeypatch.delenv("PBD_ROBOTS_PATH", raising=False)
    monkeypatch.delenv("PBD_DEMOS_PATH", raising=False)
    assert project_root() == ROOT
    assert robots_dir() == ROOT / "robots"
    assert demos_dir() == ROOT / "demos"


def test_env_vars_replace_the_shipped_folders(tmp_path, monkeypatch, capsys):
    shutil.copytree(ROOT / "robots" / "trifinger", tmp_path / "mine" / "trifinger")
    monkeypatch.setenv("PBD_ROBOTS_PATH", str(tmp_path / "mine"))
    monkeypatch.setenv("PBD_DEMOS_PATH", str(tmp_path / "demos"))
    assert robots_dir() == tmp_path / "mine"
    assert demos_dir() == tmp_path / "demos"
    assert main(["robots"]) == 0
    assert capsys.readouterr().out.split() == ["trifinger"]


@pytest.mark.parametrize("make", ["missing", "empty", "no-toml"])
def test_pbd_robots_without_any_robot_is_an_error(tmp_path, monkeypatch, capsys, make):
    folder = tmp_path / "robots"
    if make != "missing":
        folder.mkdir()
    if make == "no-toml":
        (folder / "README.md").write_text("not a robot\n")
    monkeypatch.setenv("PBD_ROBOTS_PATH", str(folder))
    assert main(["robots"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("pbd: error: no robot found: ")
    assert str(folder) in err and "PBD_ROBOTS_PATH" in err
    # a pipeline that needs a robot says the same, not "known robots: []"
    assert main(["robots", "allegro_right"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("pbd: error: unknown robot 'allegro_right': no robot found: ")


def test_missing_demo_names_the_demos_folder(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("PBD_DEMOS_PATH", str(tmp_path / "nodemos"))
    assert main(["run", "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(tmp_path / "nodemos" / "screw.h5") in err
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
def test_wheel_ships_robots_and_demos_and_finds_them_installed(tmp_path):
    """Build the wheel (pip, isolated build), check its contents, install it with --target and use it."""
    src = _copy_source(tmp_path / "src")
    dist = tmp_path / "dist"
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(dist), str(src)],
        check=True,
        capture_output=True,
    )
    (wheel,) = dist.glob("pbd-*.whl")
    with zipfile.ZipFile(wheel) as z:
        names = set(z.namelist())
        for name in ("robots", "demos"):
            expected = _resource_files(name)
            assert expected, name
            for rel, data in expected.items():
                assert z.read(f"pbd/_resources/{name}/{rel}") == data, rel
    assert "pbd/cli.py" in names and "pbd/resources.py" in names
    assert not any(n.startswith(("tests/", "robots/", "demos/", "bench/")) for n in names)

    site = tmp_path / "site"
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", str(site), str(wheel)],
        check=True,
        capture_output=True,
    )
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PBD_ROBOTS_PATH", "PBD_DEMOS_PATH")}
    env["PYTHONPATH"] = str(site)
    code = (
        "import pbd, pbd.resources as r, sys; "
        "print(pbd.__file__); print(r.robots_dir()); print(r.demos_dir()); "
        "from pbd.cli import main; sys.exit(main(['robots']))"
    )
    proc = subprocess.run([sys.executable, "-c", code], cwd=elsewhere, env=env, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    installed = (site / "pbd").resolve()
    assert Path(lines[0]).resolve() == installed / "__init__.py"
    assert Path(lines[1]).resolve() == installed / "_resources" / "robots"
    assert Path(lines[2]).resolve() == installed / "_resources" / "demos"
    assert sorted(lines[3:]) == ["allegro_left", "allegro_right", "trifinger"]
