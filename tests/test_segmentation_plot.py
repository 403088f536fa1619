"""The segmentation figure: every segment labelled with its own id, legend names, full ground-truth labels."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pytest

from pbd.logs import DemoLog
from pbd.primitives import Primitive, PrimitiveSequence, Segment
from pbd.segmentation.plot import plot_segmentation, primitive_names
from pbd.sensing import matsuo_prism

RATE = 33.0
TRUTH = ("noncontact", "approach", "clockwise", "release", "counterclockwise", "VIII")


def _case(seed: int, n_segments: int, k: int):
    """A random sequence of ``n_segments`` runs (1 to 300 frames, some a single frame) over ``k``
    primitives, and a log whose ground truth is split differently (its own random runs)."""
    rng = np.random.default_rng(seed)
    lengths = rng.choice([1, 2, 5, 30, 120, 300], size=n_segments)
    ids = [0]
    for _ in range(n_segments - 1):
        ids.append(int(rng.choice([i for i in range(k) if i != ids[-1]])))
    edges = np.concatenate(([0], np.cumsum(lengths)))
    n = int(edges[-1])
    t = np.arange(n) / RATE
    p = 0.25 / RATE
    segs = [
        Segment(pid, t[a] - p * (i > 0), t[b - 1] + p)
        for i, (pid, a, b) in enumerate(zip(ids, edges[:-1], edges[1:], strict=True))
    ]
    prims = [Primitive(0, "noncontact")] + [Primitive(i, "contact", label=f"L{i}") for i in range(1, k)]
    layout = matsuo_prism()
    truth = np.empty(n, dtype=object)
    cut = np.sort(rng.choice(np.arange(1, n), size=min(n - 1, rng.integers(1, 12)), replace=False))
    for j, (a, b) in enumerate(zip(np.concatenate(([0], cut)), np.concatenate((cut, [n])), strict=True)):
        truth[a:b] = TRUTH[(j + seed) % len(TRUTH)]
    log = DemoLog(
        time=t,
        readings=rng.uniform(0, 3, size=(n, layout.n_sensors)),
        layout=layout,
        labels=truth.astype(str),
        meta={"rate": RATE, "task": "t"},
    )
    seq = PrimitiveSequence(primitives=prims, segments=segs, rate=RATE, layout=layout, method="cfi")
    return seq, log, ids, edges


def _texts(ax):
    """(text, x) of every label of a band row: texts inside the bands and annotations above them."""
    out = []
    for a in ax.texts:
        x = a.xy[0] if hasattr(a, "xy") else a.get_position()[0]
        out.append((a.get_text(), float(x)))
    return out


@pytest.mark.parametrize(("seed", "n_segments", "k"), [(0, 3, 2), (1, 26, 8), (2, 60, 5), (3, 9, 10)])
def test_every_segment_keeps_its_id(seed, n_segments, k):
    seq, log, ids, edges = _case(seed, n_segments, k)
    fig = plot_segmentation(seq, log)
    try:
        band = fig.axes[1]
        labels = sorted(_texts(band), key=lambda tx: tx[1])
        # one label per segment (merged neighbours of the same id do not exist: ids alternate)
        assert len(labels) == n_segments
        t = log.time
        for (text, x), pid, a, b in zip(labels, ids, edges[:-1], edges[1:], strict=True):
            assert text == str(pid)
            assert t[a] - 1.0 / RATE <= x <= t[b - 1] + 1.0 / RATE  # on its own segment, not another's
        # the legend names every primitive by kind
        legend = fig.legends[0]
        names = [tx.get_text().replace("\n", " ") for tx in legend.get_texts()]
        assert names[0] == "0: noncontact"
        assert all(nm.startswith(f"{i}: contact") for i, nm in enumerate(names) if i > 0)
        assert len(names) == k
        # ground truth: full labels only, one per run
        truth_runs = 1 + int(np.count_nonzero(log.labels[1:] != log.labels[:-1]))
        truth_texts = [tx for tx, _ in _texts(fig.axes[2])]
        assert len(truth_texts) == truth_runs
        assert set(truth_texts) <= set(TRUTH)
    finally:
        plt.close(fig)


def test_primitive_names_say_noncontact_or_contact():
    prims = [
        Primitive(0, "noncontact", label="noncontact"),
        Primitive(1, "contact", label="clockwise", extra={"labels": {"clockwise": 60, "counterclockwise": 40, "x": 5}}),
        Primitive(2, "contact"),
    ]
    seq = PrimitiveSequence(primitives=prims, segments=[], rate=RATE)
    assert primitive_names(seq) == {0: "0: noncontact", 1: "1: contact (clockwise+counterclockwise)", 2: "2: contact"}
