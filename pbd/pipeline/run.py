"""The whole pipeline as one library call: demo -> segment -> targets -> execute -> evaluate.

:func:`run_pipeline` writes everything into ``out_dir`` (and nothing elsewhere)::

    out_dir/
      primitives.json      the demo's primitive sequence, force targets embedded (pbd.primitives/1)
      model.json           the segmenter fitted on the demo (its own schema)
      targets.json         the force targets alone (pbd.targets/1)
      exec.h5              the execution log (pbd.demo/1, same layout and rate as the demo)
      report/report.json   evaluation (pbd.report/2) + report.md + figures
      exec.mp4             with video=True
      exec.rrd             with rrd=True: rerun recording of the execution (pbd.viz, extra pbd[viz])

It is also the unit of work of the batch engine: a pure function of its arguments (``seed`` fixes
the segmenter's initialisation), returning the report's summary with the paths written.

The run goes in steps, one helper each: check every argument before any work
(:func:`_check_run`), plan (:func:`_plan`: segment, load the hand, map to force targets), save the
plan, execute (:func:`_execute`), record the extras (video, rerun recording) and evaluate
(:func:`_report`).
"""

from __future__ import annotations

import os
import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from pbd.errors import ConfigError, LogFormatError, OutputExistsError
from pbd.execution.checks import check_execution_args, check_execution_length
from pbd.execution.params import HINGE_DAMPING

if TYPE_CHECKING:
    from pbd.control.params import ControllerParams
    from pbd.logs import DemoLog
    from pbd.params import Params
    from pbd.primitives import PrimitiveSequence
    from pbd.robot.hand_model import HandModel
    from pbd.robot.scene import Scene
    from pbd.targets import ForceTargets
    from pbd.targets.demo_setup import DemoSetup

__all__ = ["FIXTURE", "OUTPUT_FILES", "default_demo", "run_pipeline"]

OUTPUT_FILES = ("primitives.json", "model.json", "targets.json", "exec.h5", "report/report.json", "report/report.md")
"""Files :func:`run_pipeline` writes (plus figures under report/ and exec.mp4 with video)."""

FIXTURE = "hinge"
"""Default object fixture: the prism turns on a damped hinge about its axis (a screwdriver in a
screw), so a net axial torque from force-tracking errors shows up as rotation; gravity is taken
by the hinge."""


def default_demo() -> Path:
    """The embedded screw demo (``demos/screw.h5``).

    Raises
    ------
    LogFormatError
        If the demo is missing (with the command that makes it).
    """
    from pbd.resources import demos_dir

    path = demos_dir() / "screw.h5"
    if not path.exists():
        raise LogFormatError(
            f"{path}: the embedded screw demo is missing (make it with `pbd synth screw -o {path}` or give a DEMO)"
        )
    return path


@dataclass(frozen=True)
class _Plan:
    """What the run decided before executing: the demo's primitives, the hand and its force targets."""

    demo_file: Path
    demo: DemoLog
    setup: DemoSetup
    sequence: PrimitiveSequence
    fitted: Any  # the fitted segmenter (EM on the CFI / raw pads, or the tactile classifier)
    hand: HandModel
    fixture: str
    targets: ForceTargets


def _check_outputs(out: Path, overwrite: bool, video: bool, rrd: bool = False) -> None:
    """Refuse, before any work, an ``out`` that is a file or holds outputs (without ``overwrite``)."""
    from pbd._io import check_output_path

    if out.exists() and not out.is_dir():
        raise OutputExistsError(f"{out}: exists and is not a folder; give a folder for the outputs")
    names = list(OUTPUT_FILES) + (["exec.mp4"] if video else []) + (["exec.rrd"] if rrd else [])
    for name in names:
        check_output_path(out / name, overwrite=overwrite)


def _controller_overrides(controller_params: ControllerParams | Mapping[str, Any] | None) -> dict[str, Any] | None:
    """The controller keywords the execution gets, validated against :class:`~pbd.control.params.ControllerParams`.

    A mapping gives the parameters it names (the execution keeps its own choices for the others:
    the targets' friction, the schedule's posture); a :class:`ControllerParams` gives all of them.

    Raises
    ------
    ConfigError
        An unknown key (the message lists the valid ones) or a bad value (naming the field).
    """
    from pbd.control.params import ControllerParams

    if controller_params is None:
        return None
    params = ControllerParams.from_mapping(controller_params, where="controller_params")
    if isinstance(controller_params, ControllerParams):
        return params.as_dict()
    return {name: getattr(params, name) for name in controller_params}


def _targets_options(targets_params: Params | Mapping[str, Any] | None) -> Any:
    """The target options as :meth:`DemoSetup.make_targets` takes them (a mapping is copied)."""
    if targets_params is None or not isinstance(targets_params, Mapping):
        return targets_params
    return dict(targets_params)


def _check_run(
    out: Path, *, overwrite: bool, video: bool, rrd: bool, time_scale: float, control_rate: float, hinge_damping: float
) -> None:
    """Every check that needs no input file: execution settings, outputs, the rerun extra."""
    check_execution_args(time_scale=time_scale, control_rate=control_rate, hinge_damping=hinge_damping)
    _check_outputs(out, overwrite, video, rrd)
    if rrd:  # the extra's error before the run, not after it
        from pbd.viz._rerun import import_rerun

        import_rerun()


def _plan(
    demo_file: Path,
    demo: DemoLog,
    *,
    robot: str,
    method: str,
    k: int | str,
    model: Any,
    seed: int,
    fixture: str,
    held_object: str | None,
    targets_params: Any,
) -> _Plan:
    """Segment the demo, load the hand and map the primitives to its force targets (embedded in the sequence)."""
    from pbd.robot import load_hand
    from pbd.segmentation import segment
    from pbd.targets.demo_setup import DemoSetup

    setup = DemoSetup.of(demo.layout, held=held_object)  # where the sensors were, what was held
    sequence, fitted = segment(demo, method=method, k=k, model=model, random_state=seed)
    if not sequence.source:
        sequence.source = str(demo_file)
    hand = load_hand(robot)
    fixture = setup.fixture(fixture, FIXTURE)
    targets = setup.make_targets(sequence, hand, fixture=fixture, params=targets_params)
    sequence.targets = targets.to_dict()
    return _Plan(demo_file, demo, setup, sequence, fitted, hand, fixture, targets)


def _save_plan(plan: _Plan, out: Path, overwrite: bool) -> dict[str, Path]:
    """Write ``primitives.json``, ``model.json`` and ``targets.json``; their paths by name."""
    out.mkdir(parents=True, exist_ok=True)
    paths: dict[str, Path] = {}
    paths["primitives"] = plan.sequence.save(out / "primitives.json", overwrite=overwrite)
    paths["model"] = Path(plan.fitted.save(out / "model.json", overwrite=overwrite) or out / "model.json")
    paths["targets"] = plan.targets.save(out / "targets.json", overwrite=overwrite)
    return paths


def _execute(
    plan: _Plan,
    out: Path,
    *,
    hinge_damping: float,
    time_scale: float,
    control_rate: float,
    progress: bool,
    controller: dict[str, Any] | None,
    overwrite: bool,
) -> tuple[Scene, DemoLog]:
    """Build the scene, execute the plan and write ``exec.h5`` (also when interrupted, then re-raise)."""
    from pbd import logs
    from pbd.execution import execute
    from pbd.robot.scene import build_scene

    scene = build_scene(
        plan.hand, plan.demo.layout, fixture=plan.fixture, hinge_damping=hinge_damping, shape=plan.setup.scene_shape()
    )
    exec_log = execute(
        plan.sequence,
        plan.targets,
        scene,
        time_scale=time_scale,
        control_rate=control_rate,
        progress=progress,
        controller_params=controller,
        timing=plan.setup.timing(),
    )
    interrupted = bool(exec_log.meta.get("interrupted"))
    exec_log.meta["demo"] = str(plan.demo_file)
    logs.save(exec_log, out / "exec.h5", overwrite=overwrite)
    if interrupted:
        raise KeyboardInterrupt(f"execution interrupted; what was recorded is in {out / 'exec.h5'}")
    return scene, exec_log


def _write_extras(
    plan: _Plan, scene: Scene, exec_log: DemoLog, out: Path, *, video: bool, rrd: bool, overwrite: bool, progress: bool
) -> tuple[dict[str, Path], dict[str, str]]:
    """The optional outputs: ``exec.mp4`` and ``exec.rrd``; (paths by name, figures the report links)."""
    paths: dict[str, Path] = {}
    extra_figures: dict[str, str] = {}
    if video:
        from pbd.execution.video import render_log_video

        paths["video"] = render_log_video(
            exec_log, out / "exec.mp4", scene=scene, overwrite=overwrite, progress=progress
        )
        extra_figures["video"] = "../exec.mp4"
    if rrd:
        from pbd.viz import write_recording

        paths["rrd"] = write_recording(
            exec_log, out / "exec.rrd", primitives=plan.sequence, overwrite=overwrite, source=str(out / "exec.h5")
        ).path
    return paths, extra_figures


def _report(
    plan: _Plan,
    exec_log: DemoLog,
    out: Path,
    paths: dict[str, Path],
    *,
    inputs: dict[str, Any],
    overwrite: bool,
    extra_figures: dict[str, str],
    wall0: float,
) -> dict[str, Any]:
    """Evaluate the execution and write ``report/`` (report.json, report.md, figures); the report dict."""
    from pbd.evaluation import evaluate, write_report

    report = evaluate(
        exec_log,
        plan.sequence,
        model=plan.fitted,
        targets=plan.targets,
        demo_log=plan.demo,
        inputs={
            "demo": str(plan.demo_file),
            "primitives": str(paths["primitives"]),
            "execution": str(paths["execution"]),
            "robot": plan.hand.name,
            "fixture": plan.fixture,
            **inputs,
        },
        wall_time_s=None,
    )
    written = write_report(
        report,
        out / "report",
        exec_log=exec_log,
        overwrite=overwrite,
        extra_figures=extra_figures,
        wall_clock_start=wall0,
    )
    paths.update({f"report_{name}" if not name.startswith("report") else name: p for name, p in written.items()})
    return report


def _summary(report: dict[str, Any], paths: dict[str, Path]) -> dict[str, Any]:
    """The report's ``summary`` plus ``passed``, ``checks`` and ``paths`` (name -> path written, as text)."""
    summary = dict(report["summary"])
    summary["passed"] = report["passed"]
    summary["checks"] = report["checks"]
    summary["paths"] = {name: str(p) for name, p in paths.items()}
    return summary


def run_pipeline(
    demo_path: str | os.PathLike[str] | None = None,
    *,
    robot: str = "allegro_right",
    method: str = "cfi",
    k: int | str = 2,
    model: Any = None,
    out_dir: str | os.PathLike[str],
    video: bool = False,
    controller_params: ControllerParams | Mapping[str, Any] | None = None,
    seed: int = 0,
    progress: bool = True,
    overwrite: bool = False,
    fixture: str = FIXTURE,
    hinge_damping: float = HINGE_DAMPING,
    time_scale: float = 1.0,
    control_rate: float = 1000.0,
    targets_params: Params | Mapping[str, Any] | None = None,
    rrd: bool = False,
    held_object: str | None = None,
) -> dict[str, Any]:
    """Segment a demo, map its primitives to force targets, execute them, evaluate; write all to ``out_dir``.

    Parameters
    ----------
    demo_path : path, optional
        Demo log (HDF5 ``pbd.demo/1``); default the embedded screw demo.
    robot : str
        Robot name or TOML path.
    method : {"cfi", "raw", "tactile"}
        Segmentation method.
    k : int or "auto"
        Number of primitives.
    model : path or fitted segmenter, optional
        Use this model instead of fitting one (required for "tactile").
    out_dir : path
        Output folder (created).
    video : bool
        Also render ``exec.mp4`` offscreen.
    controller_params : ControllerParams or mapping, optional
        Parameters of the grasp-force controller (:class:`pbd.control.params.ControllerParams`;
        a mapping names some of them). Checked before any work: an unknown key or a bad value is a
        :class:`~pbd.errors.ConfigError`.
    seed : int
        Random state of the segmenter.
    progress : bool
        Show the execution's progress bar.
    overwrite : bool
        Replace existing outputs (``--force``).
    fixture : {"hinge", "free", "fixed"}
        How the object is held in the simulation (default :data:`FIXTURE`).
    hinge_damping : float
        [N m s/rad] of the hinge fixture (default :data:`HINGE_DAMPING`).
    time_scale, control_rate : float
        See :func:`pbd.execution.execute`.
    targets_params : TargetParams or mapping, optional
        Options of the force targets (:func:`pbd.targets.make_targets`), passed on to
        :meth:`pbd.targets.demo_setup.DemoSetup.make_targets`.
    rrd : bool
        Also write ``exec.rrd``, a rerun recording of the execution (:func:`pbd.viz.write_recording`).
    held_object : str, optional
        What a glove demo's hand held (hand-mounted sensors; default the layout's ``object.held``,
        else "mug"); see :class:`pbd.targets.demo_setup.DemoSetup`.

    Returns
    -------
    dict
        The report's ``summary`` plus ``passed``, ``checks`` and ``paths`` (name -> path written).

    Raises
    ------
    PbdError
        A bad argument or input (before any output is written), or an infeasible plan.
    KeyboardInterrupt
        The execution was interrupted (``exec.h5`` holds what was recorded).
    """
    from pbd import logs

    wall0 = time.perf_counter()
    out = Path(out_dir)
    controller = _controller_overrides(controller_params)
    _check_run(
        out,
        overwrite=overwrite,
        video=video,
        rrd=rrd,
        time_scale=time_scale,
        control_rate=control_rate,
        hinge_damping=hinge_damping,
    )
    demo_file = Path(demo_path) if demo_path is not None else default_demo()
    demo = logs.load(demo_file)
    check_execution_length(demo.duration, time_scale=time_scale, control_rate=control_rate, where=str(demo_file))
    if method == "tactile" and model is None:
        raise ConfigError("method 'tactile' needs a trained classifier: pass model=<path> (--model)")

    plan = _plan(
        demo_file,
        demo,
        robot=robot,
        method=method,
        k=k,
        model=model,
        seed=seed,
        fixture=fixture,
        held_object=held_object,
        targets_params=_targets_options(targets_params),
    )
    paths = _save_plan(plan, out, overwrite)
    scene, exec_log = _execute(
        plan,
        out,
        hinge_damping=hinge_damping,
        time_scale=time_scale,
        control_rate=control_rate,
        progress=progress,
        controller=controller,
        overwrite=overwrite,
    )
    paths["execution"] = out / "exec.h5"
    extra_paths, extra_figures = _write_extras(
        plan, scene, exec_log, out, video=video, rrd=rrd, overwrite=overwrite, progress=progress
    )
    paths.update(extra_paths)
    inputs = {"hinge_damping": hinge_damping, **plan.setup.describe(), "method": method, "k": k, "seed": seed}
    report = _report(
        plan, exec_log, out, paths, inputs=inputs, overwrite=overwrite, extra_figures=extra_figures, wall0=wall0
    )
    return _summary(report, paths)
