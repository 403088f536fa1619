"""The ``pbd`` command line itself: lazy start-up, one-line usage errors for every subcommand, exit codes."""

from __future__ import annotations

import argparse
import importlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from pbd import cli
from pbd.cli import COMMANDS, EXIT_FAILED, EXIT_INTERRUPTED, EXIT_USAGE, build_parser, main
from pbd.cli_args import OptionType

ROOT = Path(__file__).resolve().parent.parent
HEAVY = ("numpy", "h5py", "mujoco", "pinocchio", "matplotlib", "scipy", "sklearn", "pyarrow", "rerun", "hmmlearn")
LONG = "7" * 20_000 + "x"  # a 20,000-character cell: not a number, cut in the message


def _subparsers(parser: argparse.ArgumentParser) -> argparse._SubParsersAction | None:
    return next((a for a in parser._actions if isinstance(a, argparse._SubParsersAction)), None)


def _all_commands() -> list[tuple[list[str], argparse.ArgumentParser]]:
    """Every (sub)command of the full parser as (words after ``pbd``, parser), nested ones included."""
    out = []

    def walk(parser: argparse.ArgumentParser, words: list[str]) -> None:
        action = _subparsers(parser)
        if action is None:
            return
        for name, sub in action.choices.items():
            out.append(([*words, name], sub))
            walk(sub, [*words, name])

    walk(build_parser(), [])
    return out


ALL = _all_commands()
LEAVES = [(words, p) for words, p in ALL if _subparsers(p) is None]


def _one_error_line(capsys, argv: list[str]) -> str:
    rc = main(argv)
    captured = capsys.readouterr()
    assert rc == EXIT_USAGE, (argv, captured)
    assert "Traceback" not in captured.err
    lines = captured.err.splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith("pbd: error: ")
    assert captured.out == ""
    return lines[0]


# --- the table of commands ------------------------------------------------------------------------------------


def _choices(parser: argparse.ArgumentParser) -> list[tuple[str, str]]:
    action = _subparsers(parser)
    return [(a.dest, a.help) for a in action._choices_actions]


def test_table_matches_what_the_modules_register():
    """COMMANDS (name, help, order) is what the modules add: the lazy `pbd --help` equals the full one."""
    full = _choices(build_parser())
    assert full == [(name, help_) for name, (_, help_) in COMMANDS.items()]
    for name, (module, _) in COMMANDS.items():
        sub = argparse.ArgumentParser(prog="x").add_subparsers()
        importlib.import_module(module).register(sub)
        assert name in sub.choices, f"{module}.register does not add {name!r}"
    assert build_parser([]).format_help() == build_parser().format_help()


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_building_one_command_gives_its_full_parser(name):
    lazy = _subparsers(build_parser([name])).choices[name]
    full = _subparsers(build_parser()).choices[name]
    assert lazy.format_help() == full.format_help()


def _imported_after(code: str) -> set[str]:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.run(
        [sys.executable, "-c", code + "\nimport sys, json; print(json.dumps(sorted(sys.modules)))"],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        check=True,
    )
    return set(json.loads(proc.stdout.splitlines()[-1]))


def test_root_help_imports_no_command_module_and_nothing_heavy():
    mods = _imported_after(
        "import contextlib, io\nfrom pbd.cli import main\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        "    try:\n        main(['--help'])\n    except SystemExit:\n        pass"
    )
    assert not {m for _, (m, _) in COMMANDS.items()} & mods
    assert not set(HEAVY) & mods


def test_info_imports_only_the_logs_commands():
    mods = _imported_after(
        "import contextlib, io\nfrom pbd.cli import main\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n    assert main(['info', 'demos/screw.h5']) == 0"
    )
    assert "pbd.logs.commands" in mods
    # pbd.lerobot.commands registers `import lerobot` under `import` (light: pyarrow loads in its handler)
    logs_side = {"pbd.logs.commands", "pbd.lerobot.commands"}
    assert not {m for _, (m, _) in COMMANDS.items() if m not in logs_side} & mods
    assert not {"mujoco", "pinocchio", "matplotlib", "scipy", "sklearn", "hmmlearn"} & mods


# --- one-line usage errors, every subcommand -------------------------------------------------------------------


def _minimal_argv(parser: argparse.ArgumentParser) -> list[str]:
    """Placeholder values for the required arguments of a leaf command (parsing stops before any handler)."""
    argv: list[str] = []
    for a in parser._actions:
        if a.option_strings and a.required:
            argv += [a.option_strings[-1], "x"]
        elif not a.option_strings and a.nargs not in ("?", "*"):
            argv.append("x")
    return argv


@pytest.mark.parametrize("words", [w for w, _ in LEAVES], ids=" ".join)
def test_unknown_option_is_one_line_naming_the_command(capsys, words):
    parser = dict((tuple(w), p) for w, p in LEAVES)[tuple(words)]
    line = _one_error_line(capsys, [*words, *_minimal_argv(parser), "--no-such-option"])
    cmd = " ".join(words)
    assert line.startswith(f"pbd: error: {cmd}: ")
    assert "unrecognized arguments: --no-such-option" in line
    assert line.endswith(f"(see 'pbd {cmd} --help')")


@pytest.mark.parametrize("words", [w for w, _ in ALL], ids=" ".join)
def test_help_of_every_command_still_works(capsys, words):
    with pytest.raises(SystemExit) as exc:
        main([*words, "--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith(f"usage: pbd {' '.join(words)}")


def _required(parser: argparse.ArgumentParser) -> list[argparse.Action]:
    return [a for a in parser._actions if a.required or (not a.option_strings and a.nargs not in ("?", "*"))]


@pytest.mark.parametrize("words", [w for w, p in ALL if _required(p)], ids=" ".join)
def test_missing_arguments_are_one_line(capsys, words):
    line = _one_error_line(capsys, words)
    assert "the following arguments are required" in line
    assert line.endswith(f"(see 'pbd {' '.join(words)} --help')")


def _typed_options() -> list[tuple[list[str], str, int]]:
    """(command words, option string, nargs) of every option parsed by a pbd.cli_args type."""
    out = []
    for words, parser in LEAVES:
        for action in parser._actions:
            kind = getattr(action.type, "__name__", "")
            if action.option_strings and kind in ("number", "integer", "seed", "number_list", "_k"):
                out.append((words, action.option_strings[-1], action.nargs if isinstance(action.nargs, int) else 1))
    return out


TYPED = _typed_options()


def test_every_numeric_option_is_checked():
    """No subcommand parses a number with bare float/int (which accept nan, inf, negative counts)."""
    bare = [
        (" ".join(words), a.option_strings[-1])
        for words, p in LEAVES
        for a in p._actions
        if a.option_strings and a.type in (float, int)
    ]
    assert bare == []
    assert len(TYPED) >= 30


@pytest.mark.parametrize("bad", ["nan", "x", LONG, "1e999"], ids=["nan", "x", "long", "1e999"])
@pytest.mark.parametrize(("words", "option", "nargs"), TYPED, ids=[f"{' '.join(w)} {o}" for w, o, _ in TYPED])
def test_bad_option_value_names_the_option_and_the_text_given(capsys, tmp_path, words, option, nargs, bad):
    if bad == "1e999" and option == "--f-max":
        pytest.skip("--f-max takes inf: no upper limit")
    line = _one_error_line(capsys, [*words, option, *([bad] * nargs)])
    assert f"argument {option}: expected " in line
    if len(bad) < 80:
        assert f"got '{bad}'" in line
    else:
        assert "got '777" in line and "…" in line
    assert len(line) < 400
    assert not list(tmp_path.iterdir())


def _decimal(x: float) -> str:
    """``x`` as plain decimal text (argparse takes ``-0.000001000`` for a negative number, not ``-1e-06``)."""
    return f"{x:.9f}" if abs(x) < 1e6 else f"{x:.1f}"


def _bound_cases() -> list[tuple[list[str], str, int, str, bool]]:
    """(command words, option, nargs, text, accepted) at each bound of every option typed by pbd.cli_args.

    A closed bound is accepted and the value just outside it refused; an open bound is refused and
    the value just inside it accepted (whole numbers: the bound and one past it).
    """
    cases = []
    for words, parser in LEAVES:
        for action in parser._actions:
            bounds = getattr(action.type, "bounds", None)
            if not (action.option_strings and isinstance(action.type, OptionType) and bounds is not None):
                continue
            nargs = action.nargs if isinstance(action.nargs, int) else 1
            for bound, is_open, side in ((bounds.low, bounds.low_open, -1), (bounds.high, bounds.high_open, 1)):
                if bound is None:
                    continue
                if bounds.integer:
                    pairs = [(str(int(bound)), True), (str(int(bound) + side), False)]
                else:
                    step = 1e-6 * max(1.0, abs(bound))
                    at, past = (
                        (f"{bound:g}", not is_open),
                        (_decimal(bound + (-side if is_open else side) * step), is_open),
                    )
                    pairs = [at, past]
                cases += [(words, action.option_strings[-1], nargs, text, ok) for text, ok in pairs]
    return cases


BOUNDS = _bound_cases()


def _with_required(words: list[str], parser: argparse.ArgumentParser, option: str, nargs: int, text: str) -> list[str]:
    """``pbd WORDS`` with a placeholder for every required argument, then ``OPTION TEXT`` (``nargs`` times)."""
    positionals: list[str] = []
    required: list[str] = []
    for action in parser._actions:
        placeholder = str(next(iter(action.choices))) if action.choices else "x"
        if not action.option_strings and action.nargs not in ("?", "*"):
            positionals += [placeholder] * (action.nargs if isinstance(action.nargs, int) else 1)
        elif action.option_strings and action.required and option not in action.option_strings:
            required += [action.option_strings[-1], placeholder]
    return [*words, *positionals, *required, option, *([text] * nargs)]


def test_every_bounded_option_is_probed_at_its_bounds():
    """The bound cases are generated from the parsers: each option typed by pbd.cli_args with bounds is in them."""
    probed = {(" ".join(w), o) for w, o, *_ in BOUNDS}
    assert len(probed) >= 30
    assert {("run", "--k"), ("run", "--time-scale"), ("batch", "--workers"), ("synth", "--seed")} <= probed
    assert {("segment", "--k"), ("targets", "--human-force-scale")} <= probed  # once typed by hand, now cli_args


@pytest.mark.parametrize(
    ("words", "option", "nargs", "text", "accepted"),
    BOUNDS,
    ids=[f"{' '.join(w)} {o}={t}" + ("" if ok else " refused") for w, o, _, t, ok in BOUNDS],
)
def test_numeric_option_at_its_bounds(capsys, tmp_path, words, option, nargs, text, accepted):
    """Issue 16: one test per numeric option at its bounds (parse only; no command runs)."""
    parser = build_parser([words[0]])
    sub = dict((tuple(w), p) for w, p in LEAVES)[tuple(words)]
    argv = _with_required(words, sub, option, nargs, text)
    if accepted:
        args = parser.parse_args(argv)
        action = next(a for a in sub._actions if option in a.option_strings)
        value = getattr(args, action.dest)
        expected = action.type(text)
        assert value == ([expected] * nargs if nargs > 1 else expected)
    else:
        line = _one_error_line(capsys, argv)
        assert f"argument {option}: expected " in line and f"got '{text}'" in line
        assert not list(tmp_path.iterdir())


@pytest.mark.parametrize(
    ("argv", "expected"),
    [
        (["targets", "p.json", "--robot", "r", "--mu", "-1"], "argument --mu: expected a finite number > 0, got '-1'"),
        (["grasp-forces", "r", "--mu", "-1"], "argument --mu: expected a finite number > 0, got '-1'"),
        (["targets", "p.json", "--robot", "r", "--friction-margin", "1.5"], "> 0 and <= 1, got '1.5'"),
        (["targets", "p.json", "--robot", "r", "--wrench", "1,2"], "6 comma-separated finite numbers"),
        (
            ["targets", "p.json", "--robot", "r", "--human-force-scale", "0"],
            "argument --human-force-scale: expected a finite number > 0 and <= 1 or 'auto', got '0'",
        ),
        (["run", "--k", "0"], "argument --k: expected a whole number >= 1 or 'auto', got '0'"),
        (
            ["segment", "l.h5", "-o", "p.json", "--k", "-3"],
            "argument --k: expected a whole number >= 1 or 'auto', got '-3'",
        ),
        (["synth", "screw", "--seed", "-1"], "argument --seed: expected a whole number >= 0 and <= 4294967295"),
        (["synth", "screw", "--seed", str(2**32)], "got '4294967296'"),
        (
            ["execute", "p.json", "-o", "e.h5", "--time-scale", "0"],
            "argument --time-scale: expected a finite number > 0",
        ),
        (["grasp-forces", "r", "--facets", "2"], "argument --facets: expected a whole number >= 3, got '2'"),
        (["batch", "s.toml", "--out", "o", "--workers", "0"], "argument --workers: expected a whole number >= 1"),
        (["render", "r", "--out", "x.png", "--width", "0"], "argument --width: expected a whole number >= 1"),
        (["bogus"], "argument COMMAND: invalid choice: 'bogus'"),
        ([], "no command given; choose one of import, info"),
        (["import"], "import: the following arguments are required: FORMAT (see 'pbd import --help')"),
    ],
)
def test_messages_name_the_option_and_the_value(capsys, argv, expected):
    assert expected in _one_error_line(capsys, argv)


def test_grasp_forces_accepts_inf_as_no_upper_limit():
    args = build_parser(["grasp-forces"]).parse_args(["grasp-forces", "r", "--f-max", "inf", "--f-min", "0"])
    assert args.f_max == float("inf") and args.f_min == 0.0


def test_train_tactile_thresholds_order(capsys, tmp_path):
    line = _one_error_line(
        capsys, ["train-tactile", "a.h5", "-o", str(tmp_path / "m.json"), "--thresholds", "190", "10"]
    )
    assert "--thresholds 190 10: expected NOT < LOW" in line
    assert not list(tmp_path.iterdir())


def test_usage_error_from_a_real_process():
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.run(
        [sys.executable, "-m", "pbd.cli", "run", "--k", "x"], cwd=ROOT, env=env, capture_output=True, text=True
    )
    assert proc.returncode == EXIT_USAGE
    assert (
        proc.stderr == "pbd: error: run: argument --k: expected a whole number >= 1 or 'auto', got 'x' "
        "(see 'pbd run --help')\n"
    )


# --- exit codes ----------------------------------------------------------------------------------------------------


def _fake_summary(passed: bool, checks: dict[str, bool]) -> dict:
    return {
        "robot": "allegro_right",
        "fixture": "hinge",
        "force_rms_rel_steady": 0.01,
        "cfi_rel_error_max": 0.05,
        "roundtrip_agreement": 0.99,
        "same_order": True,
        "fallbacks": 0,
        "nonfinite_torques": 0,
        "wall_time_s": 1.0,
        "execution_wall_time_s": 0.5,
        "realtime_factor": 2.0,
        "passed": passed,
        "checks": checks,
        "paths": {"report_md": "out/report/report.md"},
    }


@pytest.mark.parametrize(
    ("checks", "rc"),
    [
        ({"force_rms_rel_steady": True, "same_order": True}, 0),
        ({"force_rms_rel_steady": False, "same_order": True}, 1),
        ({"force_rms_rel_steady": False, "same_order": False}, 1),
    ],
)
def test_run_exit_status_follows_the_report(monkeypatch, capsys, tmp_path, checks, rc):
    """The CLI's mapping of the pipeline's verdict to the exit status (the pipeline is measured in test_pipeline)."""
    import pbd.pipeline

    passed = all(checks.values())
    monkeypatch.setattr(pbd.pipeline, "run_pipeline", lambda *a, **kw: _fake_summary(passed, checks))
    assert main(["run", "--out", str(tmp_path / "o")]) == rc
    captured = capsys.readouterr()
    if rc:
        failed = ", ".join(k for k, v in checks.items() if not v)
        assert captured.err == f"pbd: run: FAIL: {failed} (see out/report/report.md)\n"
        assert f"FAIL: {failed}" in captured.out
    else:
        assert captured.err == "" and "PASS" in captured.out


def test_interrupted_run_exits_130(monkeypatch, capsys, tmp_path):
    import pbd.pipeline

    def interrupted(*a, **kw):
        raise KeyboardInterrupt

    monkeypatch.setattr(pbd.pipeline, "run_pipeline", interrupted)
    assert main(["run", "--out", str(tmp_path / "o")]) == EXIT_INTERRUPTED


def _spec(tmp_path: Path, body: str, n_logs: int = 3) -> Path:
    data = tmp_path / "logs"
    data.mkdir()
    for i in range(n_logs):
        (data / f"d{i}.h5").write_bytes(b"x" * (10 + i))
    spec = tmp_path / "spec.toml"
    spec.write_text(f'inputs = "logs/*.h5"\nrunner = "batch_runners:echo"\n{body}')
    return spec


@pytest.fixture
def runners_on_path(monkeypatch):
    here = str(Path(__file__).resolve().parent)
    monkeypatch.syspath_prepend(here)
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([here, str(ROOT), os.environ.get("PYTHONPATH", "")]))
    monkeypatch.setenv("PBD_BATCH_RUNNERS", "echo=batch_runners:echo")  # a spec names registered runners only


def test_batch_exit_1_with_the_first_failure_on_stderr(tmp_path, capsys, runners_on_path):
    spec = _spec(tmp_path, '[sweep]\nrobot = ["a"]\nk = [2, 99]\n')
    out = tmp_path / "out"
    assert main(["batch", str(spec), "--out", str(out), "--workers", "2", "--quiet"]) == EXIT_FAILED
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1
    assert err[0].startswith("pbd: batch: 3 of 6 item(s) failed; first ")
    assert "k=99 is not a valid number of primitives" in err[0] and "status.json" in err[0]
    first = err[0].split("first ", 1)[1].split(":", 1)[0]
    status = json.loads((out / "items" / first / "status.json").read_text())
    assert status["status"] == "failed" and status["params"]["k"] == 99


def test_batch_exit_0_when_every_item_passed(tmp_path, capsys, runners_on_path):
    spec = _spec(tmp_path, '[sweep]\nrobot = ["a"]\nk = [2]\n')
    assert main(["batch", str(spec), "--out", str(tmp_path / "out"), "--workers", "2", "--quiet"]) == 0
    assert capsys.readouterr().err == ""


def test_batch_item_whose_evaluation_failed_counts_as_failed():
    from pbd.batch.commands import item_failure

    assert item_failure({"status": "done", "summary": {"passed": True, "checks": {"a": True}}}) is None
    assert item_failure({"status": "done", "summary": {"status": "pass"}}) is None
    assert (
        item_failure({"status": "done", "summary": {"passed": False, "checks": {"a": True, "b": False}}}) == "FAIL: b"
    )
    assert item_failure({"status": "failed", "error": "boom"}) == "boom"


def test_batch_interrupted_by_sigint_exits_130(tmp_path, runners_on_path):
    spec = _spec(tmp_path, '[sweep]\nrobot = ["a"]\n[sweep.controller]\nsleep = [3.0]\n', n_logs=4)
    cmd = [sys.executable, "-m", "pbd.cli", "batch", str(spec), "--out", str(tmp_path / "out"), "--workers", "2"]
    cmd.append("--quiet")
    proc = subprocess.Popen(cmd, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 60
    calls = tmp_path / "out" / "items"
    while time.time() < deadline and not (calls.is_dir() and any(calls.iterdir())):
        time.sleep(0.05)
    time.sleep(0.5)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == EXIT_INTERRUPTED, (proc.returncode, err)
    assert "Traceback" not in err


def test_exit_codes_are_documented():
    text = build_parser([]).format_help()
    for code in ("0 ", "1 ", "2 ", "130"):
        assert f"\n  {code}" in text
    assert cli.EXIT_OK == 0 and EXIT_FAILED == 1 and EXIT_USAGE == 2 and EXIT_INTERRUPTED == 130
    assert "PBD_ROBOTS_PATH" in text and "PBD_DEMOS_PATH" in text
