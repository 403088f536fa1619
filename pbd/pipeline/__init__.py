"""The whole pipeline as one library call: demo -> segment -> targets -> execute -> evaluate.

:func:`run_pipeline` (:mod:`pbd.pipeline.run`) writes everything into one folder; ``pbd run``
(:mod:`pbd.pipeline.commands`) is its command line. The names below are the package's public
ones, importable as ``from pbd.pipeline import run_pipeline, HINGE_DAMPING, ...``.
"""

from __future__ import annotations

from pbd.execution.checks import check_execution_args, check_execution_length
from pbd.execution.params import HINGE_DAMPING
from pbd.pipeline.run import FIXTURE, OUTPUT_FILES, default_demo, run_pipeline

__all__ = [
    "FIXTURE",
    "HINGE_DAMPING",
    "OUTPUT_FILES",
    "check_execution_args",
    "check_execution_length",
    "default_demo",
    "run_pipeline",
]
