"""Figure of a segmentation like Matsuo's Fig. 8 / 13: time on x, primitives as coloured bands.

Rows: the CFI over time [N] (context), the primitive of every frame as coloured bands, every
segment labelled with its primitive id (inside the band, or just above it with a leader when the
band is too narrow), and — when the log has labels — the ground-truth groups beneath, each
segment with its full label, drawn in the colour of the primitive that covers most of the group's
frames so that agreement reads as matching colours. The legend (right, outside the data) names
each primitive: ``"<id>: noncontact"`` or ``"<id>: contact (<demo labels it covers>)"``.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pbd._io import atomic_path
from pbd.errors import ConfigError
from pbd.features.cfi import log_cfi
from pbd.segmentation.metrics import contingency

__all__ = ["check_plot_path", "plot_segmentation", "primitive_names"]

_GREYS = ("#bdbdbd", "#969696", "#d9d9d9", "#737373")
_MAX_LEVELS = 3
"""Levels of labels above a band row (for bands too narrow for their label)."""


def _runs(labels: NDArray[Any], time: NDArray[np.float64]) -> list[tuple[Any, float, float]]:
    """(label, t_start, t_end) with band edges halfway between frames."""
    t = np.asarray(time, dtype=np.float64)
    dt = np.median(np.diff(t)) if t.size > 1 else 1.0
    edges = np.concatenate(([t[0] - dt / 2], 0.5 * (t[1:] + t[:-1]), [t[-1] + dt / 2]))
    change = np.flatnonzero(labels[1:] != labels[:-1]) + 1
    starts = np.concatenate(([0], change))
    ends = np.concatenate((change, [labels.size]))
    return [(labels[s], float(edges[s]), float(edges[e])) for s, e in zip(starts, ends, strict=True)]


def _band_row(ax: Any, runs: list[tuple[Any, float, float]], colour: dict[Any, Any], text: dict[Any, str]) -> int:
    """Draw coloured bands, each labelled with its own ``text[label]``.

    The label goes inside the band when it fits (text widths are measured), else just above that
    band with a short leader, on the lowest level free of other labels. Returns the number of
    levels used above the row.
    """
    ax.set_yticks([])
    ax.set_ylim(0, 1)
    fig = ax.figure
    renderer = fig.canvas.get_renderer()
    inv = ax.transData.inverted()

    def width(artist: Any) -> float:
        bb = artist.get_window_extent(renderer)
        return float(inv.transform((bb.x1, 0))[0] - inv.transform((bb.x0, 0))[0])

    placed: list[tuple[float, float, int]] = []  # (x0, x1, level) of labels above the row
    for lab, a, b in runs:
        ax.axvspan(a, b, color=colour[lab], lw=0)
        mid = 0.5 * (a + b)
        fits = False
        for size in (8.0, 7.0, 6.0):
            txt = ax.text(mid, 0.5, text[lab], ha="center", va="center", fontsize=size)
            if width(txt) * 1.08 < (b - a):
                txt.set_bbox({"boxstyle": "round,pad=0.12", "fc": "white", "ec": "none", "alpha": 0.7})
                fits = True
                break
            txt.remove()
        if fits:
            continue
        small = ax.text(mid, 1.0, text[lab], ha="center", va="bottom", fontsize=7)
        w = width(small)
        small.remove()
        x0, x1 = mid - 0.6 * w, mid + 0.6 * w
        level = 0
        while level < _MAX_LEVELS - 1 and any(lv == level and not (x1 < p0 or x0 > p1) for p0, p1, lv in placed):
            level += 1
        placed.append((x0, x1, level))
        ax.annotate(
            text[lab],
            (mid, 1.0),
            xytext=(0, 3 + 9 * level),
            textcoords="offset points",
            ha="center",
            va="bottom",
            fontsize=7,
            annotation_clip=False,
            arrowprops={"arrowstyle": "-", "lw": 0.5, "color": "0.35", "shrinkA": 0, "shrinkB": 0},
        )
    return 1 + max((lv for _, _, lv in placed), default=-1)


def primitive_names(sequence: Any) -> dict[int, str]:
    """Legend name of each primitive: ``"<id>: <kind>"`` (noncontact / contact), plus labels.

    A contact primitive also lists the demo labels that cover at least a quarter of its frames
    (or its label).
    """
    out = {}
    for p in sequence.primitives:
        counts = p.extra.get("labels") if isinstance(p.extra, dict) else None
        tag = ""
        if p.kind != "noncontact":
            if counts:
                total = sum(counts.values())
                tag = "+".join(str(k) for k, v in counts.items() if v >= 0.25 * total)
            tag = tag or (str(p.label) if p.label not in (None, "", p.kind) else "")
        out[p.id] = f"{p.id}: {p.kind}" + (f" ({tag})" if tag else "")
    return out


def _wrap(name: str, width: int = 30) -> str:
    import textwrap

    return "\n".join(textwrap.wrap(name.replace("+", " + "), width=width, subsequent_indent="   ")) or name


def check_plot_path(path: str | os.PathLike[str]) -> str:
    """The figure format of ``path`` from its suffix (``png`` if none).

    Raises
    ------
    ConfigError
        If matplotlib cannot write that format (e.g. ``seg.json``).
    """
    from matplotlib.backend_bases import FigureCanvasBase

    fmt = Path(path).suffix.lstrip(".").lower() or "png"
    formats = FigureCanvasBase.get_supported_filetypes()
    if fmt not in formats:
        raise ConfigError(
            f"{path}: cannot write a figure as {fmt!r}; give a path ending in one of "
            + ", ".join(f".{f}" for f in sorted(formats))
        )
    return fmt


def plot_segmentation(
    sequence: Any,
    log: Any,
    path: str | os.PathLike[str] | None = None,
    *,
    overwrite: bool = False,
    title: str | None = None,
    cfi: NDArray[np.float64] | None = None,
) -> Any:
    """Draw (and optionally save as PNG/PDF/SVG) the segmentation of ``log``; returns the Figure."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    fmt = check_plot_path(path) if path is not None else "png"
    t = np.asarray(log.time, dtype=np.float64)
    pred = sequence.frame_labels(t)
    truth = getattr(log, "labels", None)
    cmap = plt.get_cmap("tab10")
    ids = [p.id for p in sequence.primitives]
    colour = {pid: cmap(i % 10) for i, pid in enumerate(ids)}
    names = primitive_names(sequence)
    rows = 3 if truth is not None else 2
    fig, axes = plt.subplots(
        rows,
        1,
        figsize=(12, 2.3 + 1.0 * rows),
        sharex=True,
        gridspec_kw={"height_ratios": [2.2] + [0.7] * (rows - 1)},
    )
    fig.subplots_adjust(left=0.09, right=0.8, top=0.88, bottom=0.1, hspace=0.9)
    axes[-1].set_xlim(t[0], t[-1])  # before the band rows: their labels are measured in data units
    ax = axes[0]
    if cfi is None and sequence.method != "tactile":
        cfi = log_cfi(log)
    if cfi is not None:
        for j, (nm, ls) in enumerate((("σ_f1", "-"), ("σ_f2", "-"), ("σ_t1", "--"), ("σ_t2", "--"))):
            col = j if j < 2 else j - 2
            ax.plot(t, cfi[:, [0, 1, 3, 4][j]], ls, lw=0.9, color=("k", "tab:gray")[col], label=nm)
        ax.set_ylabel("CFI [N]")
        ax.legend(loc="lower right", bbox_to_anchor=(1.0, 1.0), ncol=4, fontsize=8, frameon=False)
    else:
        ax.plot(t, log.readings.mean(axis=1), "k-", lw=0.9)
        ax.set_ylabel(f"mean reading [{log.layout.reading_units}]")
    for pid, a, b in _runs(pred, t):
        ax.axvspan(a, b, color=colour[pid], alpha=0.12, lw=0)
    _band_row(axes[1], _runs(pred, t), colour, {pid: str(pid) for pid in ids})
    axes[1].set_ylabel(
        f"primitives\n({sequence.method}, K={len(ids)})", rotation=0, ha="right", va="center", fontsize=9
    )
    if truth is not None:
        truth = np.asarray(truth).astype(str)
        table, pu, gu = contingency(pred, truth)
        tcol: dict[Any, Any] = {}
        for j, g in enumerate(gu):  # each group in the colour of the primitive covering most of it
            pid = pu[int(np.argmax(table[:, j]))]
            tcol[g] = colour.get(pid, _GREYS[j % len(_GREYS)])
        _band_row(axes[2], _runs(truth, t), tcol, {g: g for g in tcol})
        axes[2].set_ylabel("ground\ntruth", rotation=0, ha="right", va="center", fontsize=9)
    axes[-1].set_xlabel("time [s]")
    from matplotlib.patches import Patch

    handles = [Patch(color=colour[pid], label=_wrap(names[pid])) for pid in ids]
    fig.legend(
        handles=handles,
        loc="center left",
        bbox_to_anchor=(0.81, 0.5),
        fontsize=8,
        frameon=False,
        title="primitives",
        title_fontsize=8,
    )
    meta = log.meta if isinstance(log.meta, dict) else {}
    # the task, else the recording's file name (an imported CSV often has no task)
    task = meta.get("task") or (Path(str(meta["source"])).name if meta.get("source") else "") or "segmentation"
    fig.suptitle(title or f"{task} — {len(sequence.segments)} segments, {len(ids)} primitives", fontsize=10)
    if path is not None:
        out = Path(path)
        with atomic_path(out, overwrite=overwrite) as tmp:
            fig.savefig(tmp, dpi=120, format=fmt)
        plt.close(fig)
    return fig
