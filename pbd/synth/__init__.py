"""Synthetic demonstrator: the papers' protocols with ground-truth labels (no recordings exist).

``TASKS`` maps a task name to a callable ``(seed=0, **kw) -> DemoLog``:

* ``screw`` — Matsuo 2009 IV-A (:func:`pbd.synth.screw.screw_task`), options ``duration_scale``, ``repeats``;
* ``writing`` — Matsuo 2009 IV-B (:func:`pbd.synth.writing.writing_task`), option ``duration_scale``;
* every task also takes ``settings`` (:class:`DemoSettings`), ``family`` (a name of :data:`FAMILIES`)
  and ``rate`` [Hz] (:mod:`pbd.synth.settings`);
* ``glove-training``, ``mug-reorientation``, ``mug-displacement`` — Faria's glove tasks
  (:mod:`pbd.synth.glove_tasks`, imported when first called).

:func:`synthesize` is the same with a task name and a clear error for an unknown one.
"""

from __future__ import annotations

import importlib
import inspect
import math
import numbers
from collections.abc import Callable
from typing import Any

from pbd.errors import ConfigError, unknown_choice
from pbd.logs.demo_log import DemoLog
from pbd.synth.grasps import Contact, Grasp, footprint
from pbd.synth.screw import SCREW_LABEL_GROUPS, SCREW_LABELS, screw_task
from pbd.synth.sensor_model import FlexiForceModel, PadErrors
from pbd.synth.settings import FAMILIES, DemoSettings, SettingsFamily
from pbd.synth.subject import Subject
from pbd.synth.writing import WRITING_GROUPS, WRITING_STEPS, writing_task

__all__ = [
    "FAMILIES",
    "SCREW_LABELS",
    "SCREW_LABEL_GROUPS",
    "TASKS",
    "TASK_DESCRIPTIONS",
    "WRITING_GROUPS",
    "WRITING_STEPS",
    "Contact",
    "DemoSettings",
    "FlexiForceModel",
    "Grasp",
    "PadErrors",
    "SettingsFamily",
    "Subject",
    "footprint",
    "screw_task",
    "synthesize",
    "writing_task",
]


def _glove(function: str) -> Callable[..., DemoLog]:
    """A lazy entry for a task of :mod:`pbd.synth.glove_tasks` (imported on first call)."""

    def run(seed: int = 0, **kw: Any) -> DemoLog:
        try:
            module = importlib.import_module("pbd.synth.glove_tasks")
        except ImportError as exc:  # pragma: no cover - only while the glove tasks are missing
            raise ConfigError(f"synth task needs pbd.synth.glove_tasks, which cannot be imported: {exc}") from exc
        result: DemoLog = getattr(module, function)(seed=seed, **kw)
        return result

    run.__name__ = function
    run.__doc__ = f"pbd.synth.glove_tasks.{function} (imported lazily)."
    return run


TASKS: dict[str, Callable[..., DemoLog]] = {
    "screw": screw_task,
    "writing": writing_task,
    "glove-training": _glove("glove_training"),
    "mug-reorientation": _glove("mug_reorientation"),
    "mug-displacement": _glove("mug_displacement"),
}
"""Task name -> ``callable(seed=0, **kw) -> DemoLog``."""

TASK_DESCRIPTIONS: dict[str, str] = {
    "screw": "Matsuo 2009 IV-A: prism turned like a screwdriver, 3 clockwise + 3 counterclockwise regrasps",
    "writing": "Matsuo 2009 IV-B: prism used as a pen, 16 steps in 8 groups I-VIII",
    "glove-training": "Faria 5.7: 5 training runs of each of the 7 glove grasp primitives",
    "mug-reorientation": "Faria 5.7: P7, then cycles of P1 / P5 / P7",
    "mug-displacement": "Faria 5.7: P7, then P3 and P5",
}


MAX_DURATION_SCALE = 100.0
"""Largest ``duration_scale`` of a synthetic demo (the work and the file grow with it)."""
MAX_REPEATS = 1000
"""Largest ``repeats`` / ``n_cycles`` of a synthetic demo."""


def synthesize(task: str, seed: int = 0, **kw: Any) -> DemoLog:
    """Run task ``task`` of :data:`TASKS` for subject ``seed``; unknown names raise ConfigError."""
    if task not in TASKS:
        raise ConfigError(unknown_choice("synth task", task, TASKS))
    if not isinstance(seed, numbers.Integral) or isinstance(seed, bool) or seed < 0:
        raise ConfigError(f"synth task {task!r}: seed must be an integer >= 0 (a subject number), got {seed!r}")
    scale = kw.get("duration_scale")
    if scale is not None and not (isinstance(scale, numbers.Real) and math.isfinite(scale) and scale > 0):
        raise ConfigError(f"synth task {task!r}: duration_scale must be a finite number > 0, got {scale!r}")
    if scale is not None and scale > MAX_DURATION_SCALE:
        raise ConfigError(f"synth task {task!r}: duration_scale must be at most {MAX_DURATION_SCALE:g}, got {scale!r}")
    for key in ("repeats", "n_cycles"):
        value = kw.get(key)
        if value is not None and not (
            isinstance(value, numbers.Integral) and not isinstance(value, bool) and 1 <= value <= MAX_REPEATS
        ):
            raise ConfigError(f"synth task {task!r}: {key} must be a whole number in 1..{MAX_REPEATS}, got {value!r}")
    function = TASKS[task]
    params = inspect.signature(function).parameters
    if not any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values()):
        valid = [name for name, p in params.items() if p.kind is inspect.Parameter.KEYWORD_ONLY]
        unknown = sorted(set(kw) - set(valid))
        if unknown:
            raise ConfigError(unknown_choice("option", unknown, valid, where=f"synth task {task!r}"))
    return function(seed=seed, **kw)
