"""Pool workers that die with their coordinator (no orphans after a ``kill -9`` of ``pbd batch``).

A worker process of the local engine calls :func:`exit_with_parent` when it starts. On Linux
it asks the kernel for SIGKILL when its parent dies (``prctl(PR_SET_PDEATHSIG)``, see
prctl(2)); everywhere, a daemon thread also checks once a second that its parent is still the
coordinator (``os.getppid()`` changes to 1 or a subreaper when the parent dies) and exits the
process if not. Either way, a worker never outlives the coordinator by more than a second.
"""

from __future__ import annotations

import os
import signal
import sys
import threading

__all__ = ["POLL_S", "exit_with_parent"]

POLL_S = 1.0
"""How often the watchdog thread checks the parent [s]."""

_PR_SET_PDEATHSIG = 1  # linux/prctl.h


def _pdeathsig() -> bool:
    if not sys.platform.startswith("linux"):
        return False
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        return libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def _watch(parent: int) -> None:
    import time

    while True:
        if os.getppid() != parent:
            os._exit(1)
        time.sleep(POLL_S)


def exit_with_parent(parent: int) -> None:
    """Make this process exit when process ``parent`` (its coordinator) is gone.

    Parameters
    ----------
    parent : int
        The coordinator's pid (``os.getpid()`` in the process that starts the pool).
    """
    if os.getppid() != parent:  # already orphaned before we got here
        os._exit(1)
    _pdeathsig()
    if os.getppid() != parent:  # the parent died between the check and prctl
        os._exit(1)
    threading.Thread(target=_watch, args=(parent,), name="pbd-exit-with-parent", daemon=True).start()
