"""Watch pbd logs in rerun (extra ``pbd[viz]``): demo and execution logs as .rrd recordings.

:func:`write_recording` converts one log; :func:`read_recording` reads a recording back with
rerun's own reader (what the tests check). ``pbd view`` is the CLI (:mod:`pbd.viz.commands`).
Importing this package does not import rerun; the functions do, and raise
:class:`pbd.errors.OptionalDependencyError` naming the extra when it is missing.
"""

from pbd.viz.readback import RecordingContents, blueprint_views, read_recording
from pbd.viz.recording import APPLICATION_ID, RecordingSummary, write_recording

__all__ = [
    "APPLICATION_ID",
    "RecordingContents",
    "RecordingSummary",
    "blueprint_views",
    "read_recording",
    "write_recording",
]
