"""Figures of the evaluation report (matplotlib, Agg backend, PNG).

* :func:`plot_force_tracking` — per fingertip: measured, commanded and target force magnitude [N]
  over time, hold (steady) windows shaded;
* :func:`plot_cfi_comparison` — per contact primitive: the six CFI components of the human,
  the target, the robot's fingertips and the robot's pads;
* :func:`plot_segmentation_strips` — demo and execution primitive labels, one strip above the
  other, on the demo's time axis.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Patch
from numpy.typing import NDArray

from pbd._io import atomic_path
from pbd.evaluation.windows import hold_windows
from pbd.features import CFI_NAMES

if TYPE_CHECKING:
    from pbd.logs import DemoLog


__all__ = ["plot_cfi_comparison", "plot_force_tracking", "plot_segmentation_strips"]

_MAX_POINTS = 6000


def _save(fig: Any, path: str | os.PathLike[str], overwrite: bool) -> Path:
    with atomic_path(path, overwrite=overwrite) as tmp:
        fig.savefig(tmp, format="png", dpi=110)
    plt.close(fig)
    return Path(path)


def _decimate(n: int) -> slice:
    return slice(None, None, max(1, n // _MAX_POINTS))


def _worst_by_contact(tracking: dict[str, Any], pair: str) -> dict[str, float]:
    """Worst steady relative RMS per contact over primitives, of one pair of a force-tracking dict."""
    out: dict[str, float] = {}
    for p in (tracking.get("pairs", {}).get(pair) or {}).get("steady", {}).values():
        for name, st in p.get("contacts", {}).items():
            v = st.get("rms_rel")
            if v is not None and np.isfinite(v):
                out[name] = max(out.get(name, 0.0), float(v))
    return out


def plot_force_tracking(
    log: DemoLog,
    path: str | os.PathLike[str],
    *,
    overwrite: bool = False,
    tracking: dict[str, Any] | None = None,
) -> Path:
    """Force magnitudes [N] per contact, named by finger: target, commanded and measured vs time.

    One panel per contact (the robot config's ``fingers``), steady windows shaded, the legend
    above the panels (outside the data); each panel's title gives its worst steady error of the
    three pairs (``tracking``: a :func:`~pbd.evaluation.force_tracking` dict, computed if not given).
    """
    from pbd.evaluation.tracking import contact_names, force_tracking

    t = log.channel_times("force_cmd")
    s = _decimate(t.size)
    f_cmd = np.linalg.norm(log.channels["force_cmd"], axis=-1)
    f_meas = np.linalg.norm(log.channels["force_meas"], axis=-1)
    f_tgt = np.linalg.norm(log.channels["force_target"], axis=-1) if "force_target" in log.channels else None
    m = f_cmd.shape[1]
    names = contact_names(log, m)
    if tracking is None:
        tracking = force_tracking(log)
    worst = {pair: _worst_by_contact(tracking, pair) for pair in tracking.get("pairs", {})}
    fig, axes = plt.subplots(m, 1, figsize=(10, 1.75 * m + 1.3), sharex=True, squeeze=False)
    holds = hold_windows(log)
    for j in range(m):
        ax = axes[j, 0]
        for w in holds:
            ax.axvspan(w.start, w.end, color="0.93", lw=0)
        if f_tgt is not None:
            ax.plot(t[s], f_tgt[s, j], color="k", lw=1.1, ls=(0, (4, 2)), label="target", zorder=3)
        ax.plot(t[s], f_cmd[s, j], color="C0", lw=2.6, alpha=0.55, label="commanded", zorder=2)
        ax.plot(t[s], f_meas[s, j], color="C3", lw=0.8, label="measured", zorder=4)
        ax.set_ylabel("|f| [N]", fontsize=8)
        ax.tick_params(labelsize=8)
        ax.set_ylim(bottom=0.0)
        parts = []
        for pair, text in (
            ("measured_vs_target", "measured vs target"),
            ("commanded_vs_target", "commanded vs target"),
            ("measured_vs_commanded", "measured vs commanded"),
        ):
            v = worst.get(pair, {}).get(names[j])
            if v is not None:
                parts.append(f"{text} {100 * v:.1f} %")
        title = names[j] + ("   —   steady RMS error (worst primitive): " + ", ".join(parts) if parts else "")
        ax.set_title(title, fontsize=8.5, loc="left")
    axes[-1, 0].set_xlabel("execution time [s]   (grey: steady-state windows)", fontsize=9)
    handles, _ = axes[0, 0].get_legend_handles_labels()
    handles.append(Patch(color="0.93", label="steady window"))
    fig.legend(handles=handles, loc="upper right", ncol=4, fontsize=8, frameon=False, bbox_to_anchor=(0.99, 0.995))
    fig.suptitle(f"Force tracking per finger — {log.meta.get('robot', '')}", fontsize=10, x=0.01, ha="left")
    fig.tight_layout(rect=(0.0, 0.0, 1.0, 1.0 - 0.25 / fig.get_figheight()))
    return _save(fig, path, overwrite)


def _grid(n: int, max_cols: int = 4) -> tuple[int, int]:
    """(rows, cols) of a grid for ``n`` panels: at most ``max_cols`` columns, rows filled evenly."""
    n = max(int(n), 1)
    rows = -(-n // max_cols)
    return rows, -(-n // rows)


def plot_cfi_comparison(cfi: dict[str, Any], path: str | os.PathLike[str], *, overwrite: bool = False) -> Path:
    """Grouped bars of the CFI (6 components) per contact primitive: human, target, robot tips, robot pads.

    One panel per primitive on a grid of at most four columns (any number of primitives stays
    readable), one shared legend below the grid.
    """
    per = cfi.get("per_primitive", {})
    pids = list(per)
    rows, cols = _grid(len(pids))
    n_leg = min(4, 2 * cols)  # legend columns; rows of legend below the grid
    leg_rows = -(-4 // n_leg)
    fig, axes = plt.subplots(
        rows, cols, figsize=(max(3.6 * cols + 0.6, 4.8), 2.7 * rows + 0.85 + 0.25 * leg_rows), squeeze=False
    )
    series = [
        ("cfi_human", "human", "0.55"),
        ("cfi_target", "target", "C0"),
        ("cfi_fingertips", "robot (fingertips)", "C3"),
        ("cfi_pads", "robot (pads)", "C2"),
    ]
    x = np.arange(6)
    shown: dict[str, Any] = {}
    for a, pid in enumerate(pids):
        ax = axes[a // cols, a % cols]
        entry = per[pid]
        present = [s for s in series if s[0] in entry]
        width = 0.8 / max(len(present), 1)
        for i, (key, label, color) in enumerate(present):
            bars = ax.bar(x + (i - (len(present) - 1) / 2) * width, entry[key], width, label=label, color=color)
            shown.setdefault(label, bars)
        ax.set_xticks(x, [n.replace("sigma_", "σ") for n in CFI_NAMES], fontsize=8)
        err = entry.get("rel_error_fingertips_vs_target")
        title = f"primitive {pid}"
        if err is not None and np.isfinite(err):
            title += f": tips vs target {100 * err:.1f} %"
        ax.set_title(title, fontsize=9)
        if a % cols == 0:
            ax.set_ylabel("[N]", fontsize=8)
        ax.tick_params(labelsize=8)
    for a in range(len(pids), rows * cols):
        axes[a // cols, a % cols].set_visible(False)
    if shown:
        fig.legend(list(shown.values()), list(shown), loc="lower center", ncol=n_leg, fontsize=8, frameon=False)
    fig.suptitle("Contact force index per primitive: human vs robot", fontsize=10)
    fig.tight_layout(rect=(0.0, (0.1 + 0.25 * leg_rows) / fig.get_figheight(), 1.0, 1.0))
    return _save(fig, path, overwrite)


def _strip(ax: Any, t: NDArray[np.float64], labels: NDArray[np.int64], n_colors: int, title: str) -> None:
    cmap = plt.get_cmap("tab10")
    lab = np.asarray(labels)
    if t.size == 0:
        return
    edges = np.concatenate(([t[0]], 0.5 * (t[1:] + t[:-1]), [t[-1]]))
    change = np.flatnonzero(np.concatenate(([True], lab[1:] != lab[:-1])))
    for i, start in enumerate(change):
        stop = change[i + 1] if i + 1 < change.size else lab.size
        ax.axvspan(edges[start], edges[stop], color=cmap(int(lab[start]) % 10), lw=0)
    ax.set_yticks([])
    ax.set_ylabel(title, rotation=0, ha="right", va="center", fontsize=9)
    ax.set_xlim(edges[0], edges[-1])


def plot_segmentation_strips(
    demo_time: NDArray[np.float64],
    demo_labels: NDArray[np.int64],
    exec_demo_time: NDArray[np.float64],
    exec_labels: NDArray[np.int64],
    path: str | os.PathLike[str],
    *,
    overwrite: bool = False,
    agreement: float | None = None,
    names: dict[int, str] | None = None,
) -> Path:
    """Demo labels (top) and the execution's re-segmentation (bottom) on the demo's time axis.

    ``names``: legend text per primitive id (default ``"primitive <id>"``).
    """
    fig, axes = plt.subplots(2, 1, figsize=(10, 2.2), sharex=True)
    k = int(max(np.max(demo_labels, initial=0), np.max(exec_labels, initial=0))) + 1
    _strip(axes[0], np.asarray(demo_time), np.asarray(demo_labels), k, "demo")
    _strip(axes[1], np.asarray(exec_demo_time), np.asarray(exec_labels), k, "execution")
    axes[1].set_xlabel("demo time [s]", fontsize=9)
    cmap = plt.get_cmap("tab10")
    names = names or {}
    import textwrap

    def label(i: int) -> str:
        text = names.get(i, f"primitive {i}").replace("+", " + ")
        return "\n".join(textwrap.wrap(text, width=22, subsequent_indent="   ")) or text

    handles = [Patch(color=cmap(i % 10), label=label(i)) for i in range(k)]
    title = "Segmentation: demo vs execution (re-segmented with the demo's model)"
    if agreement is not None:
        title += f" — frame agreement {100 * agreement:.1f} %"
    axes[0].set_title(title, fontsize=9)
    fig.tight_layout(rect=(0.0, 0.0, 0.8, 1.0))
    fig.legend(handles=handles, loc="center right", fontsize=8, frameon=False)
    return _save(fig, path, overwrite)
