"""The one input/output guard of every command (pbd._command_io): clashes refused, failures rolled back."""

from __future__ import annotations

import argparse
import os

import pytest

from pbd._command_io import Arg, OutDir, check_io, command_io, same_file
from pbd._robot_input import ROBOT
from pbd.errors import ConfigError, OutputExistsError, PbdError


def _ns(**kw):
    return argparse.Namespace(**kw)


def test_same_file_sees_symlinks_hard_links_and_dot_dot(tmp_path):
    a = tmp_path / "a.json"
    a.write_text("{}")
    os.link(a, tmp_path / "hard.json")
    os.symlink(a, tmp_path / "sym.json")
    (tmp_path / "sub").mkdir()
    assert same_file(a, tmp_path / "hard.json")
    assert same_file(a, tmp_path / "sym.json")
    assert same_file(a, tmp_path / "sub" / ".." / "a.json")
    assert not same_file(a, tmp_path / "b.json")
    (tmp_path / "b.json").write_text("{}")  # same bytes, another file
    assert not same_file(a, tmp_path / "b.json")


def test_check_io_refuses_inputs_as_outputs_and_shared_outputs(tmp_path):
    src = tmp_path / "in.h5"
    src.write_bytes(b"x")
    with pytest.raises(OutputExistsError, match=r"--out .*: is the input LOG"):
        check_io([("LOG", src)], [("--out", src)])
    with pytest.raises(OutputExistsError, match="-o and --embed are the same file"):
        check_io([], [("-o", tmp_path / "x.json"), ("--embed", tmp_path / "x.json")])
    folder = tmp_path / "run"
    folder.mkdir()
    (folder / "exec.h5").write_bytes(b"demo")
    with pytest.raises(OutputExistsError, match=r"writes exec\.h5 there"):
        check_io([("DEMO", folder / "exec.h5")], [], [("--out", folder, ("exec.h5",))])
    # an input in the output folder that the command does not write is fine
    check_io([("DEMO", folder / "exec.h5")], [], [("--out", folder, ("report/*.png",))])
    with pytest.raises(OutputExistsError, match="is one of the files --out"):
        check_io([], [("-o", folder / "report" / "a.png")], [("--out", folder, ("report/*.png",))])


def test_a_failing_command_leaves_the_file_system_as_it_was(tmp_path):
    old = tmp_path / "old.json"
    old.write_text("previous result")
    calls = []

    def handler(args):
        calls.append(1)
        (tmp_path / "new.json").write_text("half of the work")
        old.write_text("replaced")  # as --force would
        (tmp_path / "out" / "sub").mkdir(parents=True)
        (tmp_path / "out" / "sub" / "f.png").write_bytes(b"png")
        raise ConfigError("late failure")

    guarded = command_io(handler, outputs=("a", "b"), out_dirs=(OutDir("d", ("sub/*.png",)),))
    args = _ns(a=str(tmp_path / "new.json"), b=str(old), d=str(tmp_path / "out"))
    with pytest.raises(PbdError, match="late failure"):
        guarded(args)
    assert calls == [1]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["old.json"]
    assert old.read_text() == "previous result"


def test_a_successful_command_keeps_its_outputs_and_no_backup(tmp_path):
    old = tmp_path / "old.json"
    old.write_text("previous result")

    def handler(args):
        old.write_text("new result")
        return 0

    assert command_io(handler, outputs=("o",))(_ns(o=str(old))) == 0
    assert old.read_text() == "new result"
    assert [p.name for p in tmp_path.iterdir()] == ["old.json"]


def test_the_guard_runs_before_the_command(tmp_path):
    src = tmp_path / "p.json"
    src.write_text("{}")
    ran = []
    guarded = command_io(lambda a: ran.append(1), inputs=("primitives",), outputs=("output",))
    with pytest.raises(OutputExistsError, match="never overwritten"):
        guarded(_ns(primitives=str(src), output=str(tmp_path / "." / "p.json")))
    with pytest.raises(ConfigError, match="cannot write in /proc"):
        guarded(_ns(primitives=str(src), output="/proc/pbd-test/x.json"))
    assert ran == []


def test_a_robot_name_stands_for_its_toml_and_urdf():
    files = ROBOT.paths(_ns(robot="allegro_right"))
    assert [p.suffix for p in files] == [".toml", ".urdf"]
    assert all(p.is_file() for p in files)
    assert ROBOT.paths(_ns(robot="no_such_robot")) == []
    assert Arg("x").paths(_ns(x=["a", "b"])) == [type(files[0])("a"), type(files[0])("b")]
