"""Batch runs and sweeps of the pipeline over many demonstrations: local process pool or Ray."""

from pbd.batch.run import BatchResult, run_batch
from pbd.batch.runners import known_runners, register_runner
from pbd.batch.spec import BatchItem, BatchSpec, load_spec
from pbd.batch.summary import HEADLINE, TIMING_COLUMNS

__all__ = [
    "HEADLINE",
    "TIMING_COLUMNS",
    "BatchItem",
    "BatchResult",
    "BatchSpec",
    "known_runners",
    "load_spec",
    "register_runner",
    "run_batch",
]
