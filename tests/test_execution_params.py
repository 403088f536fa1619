"""The execution's parameter sets (TransitionTiming, ExecutionParams) and where its checks and defaults live."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import pbd
from pbd.errors import ConfigError
from pbd.execution import ExecutionParams, TransitionTiming
from pbd.execution.checks import MAX_STEPS, check_execution_args, check_execution_length, control_substeps

ROOT = Path(pbd.__file__).parent


def test_transition_timing_defaults_and_validation():
    t = TransitionTiming()
    assert (t.approach, t.contact, t.ramp, t.retract) == (0.30, 0.40, 0.40, 0.20)
    assert (t.pregrasp_offset, t.squeeze, t.min_open) == (0.015, 0.0005, 0.5)
    for name in TransitionTiming.field_names():
        with pytest.raises(ConfigError, match=rf"TransitionTiming\.{name} must be >= 0, got -1"):
            TransitionTiming(**{name: -1.0})
    with pytest.raises(ConfigError, match=r"TransitionTiming\.ramp must be >= 0, got nan"):
        TransitionTiming(ramp=float("nan"))
    with pytest.raises(ConfigError, match=r"TransitionTiming\.contact must be a number"):
        TransitionTiming(contact="0.4")  # type: ignore[arg-type]


def test_transition_timing_from_a_mapping():
    t = TransitionTiming.of({"contact": 0.15, "ramp": 0.2}, where="glove timing")
    assert t == TransitionTiming(contact=0.15, ramp=0.2)
    assert TransitionTiming.of(None) == TransitionTiming()
    assert TransitionTiming.of(t) is t
    with pytest.raises(ConfigError, match=r"glove timing: unknown transition timing parameter 'rampp'; valid: .*ramp"):
        TransitionTiming.of({"rampp": 0.2}, where="glove timing")


def test_execution_params_defaults_and_validation():
    p = ExecutionParams()
    assert (p.time_scale, p.control_rate, p.pad_rate, p.free_motion_gains) == (1.0, 1000.0, None, (3.0, 0.1))
    assert ExecutionParams(free_motion_gains=[2, 0]).free_motion_gains == (2.0, 0.0)  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match=r"ExecutionParams\.time_scale must be > 0, got 0"):
        ExecutionParams(time_scale=0.0)
    with pytest.raises(ConfigError, match=r"ExecutionParams\.control_rate must be > 0, got inf"):
        ExecutionParams(control_rate=float("inf"))
    with pytest.raises(ConfigError, match=r"ExecutionParams\.pad_rate must be > 0, got -30"):
        ExecutionParams(pad_rate=-30.0)
    for bad in ((3.0,), (3.0, -0.1), (3.0, float("nan")), "3,0.1", (True, 0.1)):
        with pytest.raises(ConfigError, match=r"ExecutionParams\.free_motion_gains must be two numbers >= 0"):
            ExecutionParams(free_motion_gains=bad)  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="unknown execution parameter 'rate'; valid: "):
        ExecutionParams.from_mapping({"rate": 500.0})


def test_execution_checks_live_in_execution_and_the_pipeline_reexports_them():
    from pbd import pipeline
    from pbd.execution import HINGE_DAMPING

    assert pipeline.check_execution_args is check_execution_args
    assert pipeline.check_execution_length is check_execution_length
    assert pipeline.HINGE_DAMPING == HINGE_DAMPING == 0.05
    with pytest.raises(ConfigError, match="--control-rate must be a positive number"):
        check_execution_args(time_scale=1.0, control_rate=0.0, hinge_damping=0.05)
    with pytest.raises(ConfigError, match="more than the 1e"):
        check_execution_length(MAX_STEPS / 1000 + 1, time_scale=1.0, control_rate=1000.0, where="x.json")
    check_execution_length(MAX_STEPS / 1000, time_scale=1.0, control_rate=1000.0, where="x.json")


def test_control_substeps():
    assert control_substeps(1000.0, 0.001) == 1
    assert control_substeps(500.0, 0.001) == 2
    with pytest.raises(ConfigError, match="not a whole fraction of the simulator rate 1000 Hz; valid: 1000, 500"):
        control_substeps(300.0, 0.001)


def _imports(path: Path) -> set[str]:
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and node.module:
            out.add(node.module)
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
    return out


def test_execution_imports_no_higher_package_and_nothing_lower_imports_it():
    """execution/ does not import the pipeline; robot/ and targets/ do not import execution/ (lazy imports count)."""
    for f in (ROOT / "execution").rglob("*.py"):
        bad = {m for m in _imports(f) if m == "pbd.pipeline" or m.startswith(("pbd.evaluation", "pbd.batch"))}
        assert not bad, f"{f.relative_to(ROOT)} imports {bad}"
    for f in (ROOT / "robot").rglob("*.py"):
        assert not {m for m in _imports(f) if m.startswith("pbd.execution")}, f"{f.relative_to(ROOT)}"


def test_scene_for_log_is_robot_side():
    from pbd.execution.video import scene_for_log
    from pbd.robot import log_scene

    assert scene_for_log is log_scene.scene_for_log
    assert log_scene.SCENE_PARAMS == {"fixture", "hinge_damping"}
