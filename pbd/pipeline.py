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
"""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Any

from pbd._io import check_output_path
from pbd.errors import ConfigError, LogFormatError, OutputExistsError
from pbd.execution.checks import check_execution_args, check_execution_length
from pbd.execution.params import HINGE_DAMPING

__all__ = ["OUTPUT_FILES", "check_execution_args", "check_execution_length", "default_demo", "run_pipeline"]

OUTPUT_FILES = ("primitives.json", "model.json", "targets.json", "exec.h5", "report/report.json", "report/report.md")
"""Files :func:`run_pipeline` writes (plus figures under report/ and exec.mp4 with video)."""

FIXTURE = "hinge"
"""Default object fixture: the prism turns on a damped hinge about its axis (a screwdriver in a
screw), so a net axial torque from force-tracking errors shows up as rotation; gravity is taken
by the hinge."""


def default_demo() -> Path:
    """The embedded screw demo (``demos/screw.h5``)."""
    from pbd.resources import demos_dir

    path = demos_dir() / "screw.h5"
    if not path.exists():
        raise LogFormatError(
            f"{path}: the embedded screw demo is missing (make it with `pbd synth screw -o {path}` or give a DEMO)"
        )
    return path


def _check_outputs(out: Path, overwrite: bool, video: bool, rrd: bool = False) -> None:
    names = list(OUTPUT_FILES) + (["exec.mp4"] if video else []) + (["exec.rrd"] if rrd else [])
    for name in names:
        check_output_path(out / name, overwrite=overwrite)


def run_pipeline(
    demo_path: str | os.PathLike[str] | None = None,
    *,
    robot: str = "allegro_right",
    method: str = "cfi",
    k: int | str = 2,
    model: Any = None,
    out_dir: str | os.PathLike[str],
    video: bool = False,
    controller_params: dict[str, Any] | None = None,
    seed: int = 0,
    progress: bool = True,
    overwrite: bool = False,
    fixture: str = FIXTURE,
    hinge_damping: float = HINGE_DAMPING,
    time_scale: float = 1.0,
    control_rate: float = 1000.0,
    targets_params: dict[str, Any] | None = None,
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
    controller_params : dict, optional
        Keyword arguments of :class:`pbd.control.GraspForceController`.
    seed : int
        Random state of the segmenter.
    overwrite : bool
        Replace existing outputs (``--force``).
    fixture : {"hinge", "free", "fixed"}
        How the object is held in the simulation (default :data:`FIXTURE`).
    hinge_damping : float
        [N m s/rad] of the hinge fixture (default :data:`HINGE_DAMPING`).
    time_scale, control_rate : see :func:`pbd.execution.execute`.
    targets_params : dict, optional
        Keyword arguments of :func:`pbd.targets.make_targets`.
    rrd : bool
        Also write ``exec.rrd``, a rerun recording of the execution (:func:`pbd.viz.write_recording`).
    held_object : str, optional
        What a glove demo's hand held (hand-mounted sensors; default the layout's ``object.held``,
        else "mug"); see :class:`pbd.targets.demo_setup.DemoSetup`.

    Returns
    -------
    dict
        The report's ``summary`` plus ``passed``, ``checks`` and ``paths`` (name -> path written).
    """
    from pbd import logs
    from pbd.evaluation import evaluate, write_report
    from pbd.execution import execute
    from pbd.execution.schedule import TransitionTiming
    from pbd.robot import load_hand
    from pbd.robot.scene import build_scene
    from pbd.segmentation import segment
    from pbd.targets.demo_setup import DemoSetup

    wall0 = time.perf_counter()
    check_execution_args(time_scale=time_scale, control_rate=control_rate, hinge_damping=hinge_damping)
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise OutputExistsError(f"{out}: exists and is not a folder; give a folder for the outputs")
    _check_outputs(out, overwrite, video, rrd)
    if rrd:  # the extra's error before the run, not after it
        from pbd.viz._rerun import import_rerun

        import_rerun()
    demo_file = Path(demo_path) if demo_path is not None else default_demo()
    demo = logs.load(demo_file)
    check_execution_length(demo.duration, time_scale=time_scale, control_rate=control_rate, where=str(demo_file))
    if method == "tactile" and model is None:
        raise ConfigError("method 'tactile' needs a trained classifier: pass model=<path> (--model)")

    setup = DemoSetup.of(demo.layout, held=held_object)  # where the sensors were, what was held
    sequence, fitted = segment(demo, method=method, k=k, model=model, random_state=seed)
    if not sequence.source:
        sequence.source = str(demo_file)
    hand = load_hand(robot)
    fixture = setup.fixture(fixture, FIXTURE)
    targets = setup.make_targets(sequence, hand, fixture=fixture, params=targets_params)
    sequence.targets = targets.to_dict()

    out.mkdir(parents=True, exist_ok=True)
    paths: dict[str, Path] = {}
    paths["primitives"] = sequence.save(out / "primitives.json", overwrite=overwrite)
    paths["model"] = Path(fitted.save(out / "model.json", overwrite=overwrite) or out / "model.json")
    paths["targets"] = targets.save(out / "targets.json", overwrite=overwrite)

    scene = build_scene(hand, demo.layout, fixture=fixture, hinge_damping=hinge_damping, shape=setup.scene_shape())
    exec_log = execute(
        sequence,
        targets,
        scene,
        time_scale=time_scale,
        control_rate=control_rate,
        progress=progress,
        controller_params=controller_params,
        timing=None if (overrides := setup.timing()) is None else TransitionTiming(**overrides),
    )
    interrupted = bool(exec_log.meta.get("interrupted"))
    exec_log.meta["demo"] = str(demo_file)
    logs.save(exec_log, out / "exec.h5", overwrite=overwrite)
    paths["execution"] = out / "exec.h5"
    if interrupted:
        raise KeyboardInterrupt(f"execution interrupted; what was recorded is in {paths['execution']}")

    extra_figures = {}
    if video:
        from pbd.execution.video import render_log_video

        paths["video"] = render_log_video(
            exec_log, out / "exec.mp4", scene=scene, overwrite=overwrite, progress=progress
        )
        extra_figures["video"] = "../exec.mp4"
    if rrd:
        from pbd.viz import write_recording

        paths["rrd"] = write_recording(
            exec_log, out / "exec.rrd", primitives=sequence, overwrite=overwrite, source=str(paths["execution"])
        ).path
    report = evaluate(
        exec_log,
        sequence,
        model=fitted,
        targets=targets,
        demo_log=demo,
        inputs={
            "demo": str(demo_file),
            "primitives": str(paths["primitives"]),
            "execution": str(paths["execution"]),
            "robot": hand.name,
            "fixture": fixture,
            "hinge_damping": hinge_damping,
            **setup.describe(),
            "method": method,
            "k": k,
            "seed": seed,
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
    paths.update({f"report_{k_}" if not k_.startswith("report") else k_: v for k_, v in written.items()})
    summary = dict(report["summary"])
    summary["passed"] = report["passed"]
    summary["checks"] = report["checks"]
    summary["paths"] = {name: str(p) for name, p in paths.items()}
    return summary
