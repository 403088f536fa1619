"""CLI start-up time: ``pbd --help`` and ``pbd info demos/screw.h5``, medians over repeated fresh processes.

Each figure is the median wall time of ``--repeat`` runs of a new Python process that does what the
``pbd`` console script does (``from pbd.cli import main; sys.exit(main())``), so it includes the
interpreter's own start-up, printed alone as ``python_s`` (``python -c pass``); ``*_cpu_s`` are the
medians of the child's user + system CPU time, less sensitive than wall time to a loaded machine. ``eager_help_s``
imports every command module before ``--help`` (what the CLI did before the lazy table, on this
code). ``--root`` times another checkout instead (e.g. the main branch, for the old figures)::

    python bench/cli_startup.py                   # this checkout
    python bench/cli_startup.py --root /work/main # another one (its pbd package and demos/)

Prints ``name=value`` figures (seconds), one line.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

CONSOLE = "import sys; from pbd.cli import main; sys.exit(main(sys.argv[1:]))"
EAGER = (
    "import importlib, sys; from pbd import cli; "
    "[importlib.import_module(m) for m in cli._modules()]; sys.exit(cli.main(sys.argv[1:]))"
)


def _median_times(cmd: list[str], *, env: dict[str, str], cwd: Path, repeat: int) -> tuple[float, float]:
    """Median wall time and median CPU time (user + system of the child) [s] of ``repeat`` runs."""
    walls, cpus = [], []
    for _ in range(repeat):
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, env=env, cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        walls.append(time.perf_counter() - t0)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpus.append((after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime))
        if proc.returncode != 0:
            raise SystemExit(f"{' '.join(cmd)} failed ({proc.returncode}): {proc.stderr.strip()}")
    return statistics.median(walls), statistics.median(cpus)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--root", type=Path, default=Path(__file__).resolve().parent.parent, help="checkout to time")
    ap.add_argument("--repeat", type=int, default=9, help="runs per figure (median)")
    args = ap.parse_args()
    root = args.root.resolve()
    env = {**os.environ, "PYTHONPATH": str(root), "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    demo = str(root / "demos" / "screw.h5")
    py = sys.executable
    cases = {
        "python": [py, "-c", "pass"],
        "help": [py, "-c", CONSOLE, "--help"],
        "info": [py, "-c", CONSOLE, "info", demo],
    }
    if "def _modules(" in (root / "pbd" / "cli.py").read_text(encoding="utf-8"):  # the lazy table exists
        cases["eager_help"] = [py, "-c", EAGER, "--help"]
    figures: dict[str, float] = {}
    for name, cmd in cases.items():
        figures[f"{name}_s"], figures[f"{name}_cpu_s"] = _median_times(cmd, env=env, cwd=root, repeat=args.repeat)
    figures["help_minus_python_s"] = figures["help_s"] - figures["python_s"]
    figures["info_minus_python_s"] = figures["info_s"] - figures["python_s"]
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"root={root} repeat={args.repeat} load1={load:.2f} " + " ".join(f"{k}={v:.3f}" for k, v in figures.items()))


if __name__ == "__main__":
    main()
