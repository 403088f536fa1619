"""Benchmark: a 1-hour Tekscan-glove log (500 Hz, 1.8 M frames x 360 elements) windowed and classified.

Target (issue 3): < 10 s for windowing (500 ms) and classifying with Faria's Bayesian model.

The hour is assembled from synthetic mug-task logs of several subjects (pbd.synth.glove_tasks),
kept as 8-bit counts (uint8: 648 MB; as float64 it would be 5.2 GB), and classified by a model
trained on another subject's training runs. Region means are computed in chunks of 65536 frames
(float32 matrix product with the 360 x 15 averaging matrix), so memory stays near the uint8 data.
Generation is not timed. Prints the median of ``--repeat`` runs, the frame-rate HMM variant once,
the accuracy against the ground truth and the peak memory; the last line is machine-readable::

    tactile_frames=1800000 window_classify_s=<median> hmm_s=<s> target_s=10 window_acc=<a> hmm_frame_acc=<a>

Run: ``python bench/tactile.py`` (``--hours 0.1`` for a quick look).
"""

from __future__ import annotations

import argparse
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from pbd.features.tactile import window_means
from pbd.logs import load
from pbd.segmentation.tactile import TactilePrimitiveClassifier
from pbd.sensing.glove import GLOVE_RATE_HZ
from pbd.synth.glove_tasks import glove_training, mug_displacement, mug_reorientation


def build_hour(hours: float, n_subjects: int = 4) -> tuple[np.ndarray, np.ndarray, np.ndarray, object]:
    """uint8 readings (T, 360), times (T,) [s], labels (T,) by cycling synthetic mug logs of subjects 1..n."""
    pool = [fn(seed=s) for s in range(1, n_subjects + 1) for fn in (mug_reorientation, mug_displacement)]
    layout = pool[0].layout
    n = round(hours * 3600 * GLOVE_RATE_HZ)
    readings = np.empty((n, layout.n_sensors), dtype=np.uint8)
    labels = np.empty(n, dtype="<U2")
    pos, k = 0, 0
    while pos < n:
        log = pool[k % len(pool)]
        m = min(log.n_frames, n - pos)
        readings[pos : pos + m] = log.readings[:m]
        labels[pos : pos + m] = log.labels[:m]
        pos += m
        k += 1
    return readings, np.arange(n) / GLOVE_RATE_HZ, labels, layout


def _window_truth(clf: TactilePrimitiveClassifier, log) -> tuple[np.ndarray, np.ndarray]:
    lv, starts, fw, _ = clf.window_levels(log.readings, log.time, log.layout)
    truth = []
    for w in range(starts.size):
        vals, counts = np.unique(log.labels[fw == w], return_counts=True)
        truth.append(vals[np.argmax(counts)])
    return clf.predict(lv), np.array(truth)


def _orders(clf: TactilePrimitiveClassifier, seq, log) -> tuple[list[str], list[str]]:
    """Decoded segment labels, and the same without single-window segments that disagree with the
    ground truth of their frames (repeats merged)."""
    raw = [str(clf.classes_[s.primitive]) for s in seq.segments]
    clean: list[str] = []
    for s in seq.segments:
        lab = str(clf.classes_[s.primitive])
        frames = log.labels[(log.time >= s.start) & (log.time <= s.end)]
        vals, counts = np.unique(frames, return_counts=True)
        if vals[np.argmax(counts)] != lab and s.duration < clf.window:
            continue
        if not clean or clean[-1] != lab:
            clean.append(lab)
    return raw, clean


def _via_csv(log, tmp: Path, name: str):
    """The log as an independent user would bring it: a CSV file with time, one column per element
    (by name) and a label column, its layout as pbd.layout/1 JSON, then ``pbd import csv``."""
    lay = tmp / f"{name}.layout.json"
    log.layout.save_json(lay, overwrite=True)
    csv = tmp / f"{name}.csv"
    with open(csv, "w", encoding="utf-8") as fh:
        fh.write("time," + ",".join(log.layout.names) + ",label\n")
        for t, row, lab in zip(log.time, log.readings.astype(np.int64), log.labels, strict=True):
            fh.write(f"{t:.6f}," + ",".join(map(str, row.tolist())) + f",{lab}\n")
    out = tmp / f"{name}.h5"
    subprocess.run(
        ["pbd", "import", "csv", str(csv), "--layout", str(lay), "-o", str(out), "--force"],
        check=True,
        capture_output=True,
    )
    return load(out)


def _generator_labels(log, raw_meta: dict) -> np.ndarray:
    """Per-frame labels at the generator's own switches (``meta["phases"]``), not the annotator's."""
    out = np.array(log.labels, dtype=object)
    for ph in raw_meta.get("phases", []):
        out[(log.time >= ph["start"] - 1e-9) & (log.time <= ph["end"] + 1e-9)] = ph["label"]
    return out.astype(str)


_COLLAR = 0.25
"""Half-width [s] of the forgiveness collar around reference boundaries (as in diarization scoring)."""


def _outside_collar(labels: np.ndarray, t: np.ndarray, collar: float) -> np.ndarray:
    """Frames (T,) of bool farther than ``collar`` [s] from every switch of ``labels``."""
    change = t[np.flatnonzero(labels[1:] != labels[:-1]) + 1]
    if change.size == 0:
        return np.ones(t.size, dtype=bool)
    pos = np.searchsorted(change, t)
    near = np.minimum(
        np.abs(t - change[np.clip(pos - 1, 0, None)]), np.abs(change[np.clip(pos, None, change.size - 1)] - t)
    )
    return near > collar


def reproduce(train_seed: int, test_seeds: range, family: str | None = None, csv: bool = False) -> None:
    """Faria 5.7.3: decode other subjects' mug tasks with a model trained on one subject.

    ``family``: training and test logs drawn from that settings family (pbd.synth.settings, per
    seed: rate, onset, annotator, glove make); ``csv``: every test log goes through CSV and
    ``pbd import csv`` first, as an independent recording would.
    """
    kw = {} if family is None else {"family": family}
    train = glove_training(seed=train_seed, **kw)
    clf = TactilePrimitiveClassifier(smoothing="none").fit(train)
    hmm = TactilePrimitiveClassifier().fit(train)  # default: frame-rate HMM
    tmp_dir = tempfile.TemporaryDirectory() if csv else None
    print(
        f"family {family or 'default'}; training log at {train.rate:g} Hz, "
        f"layout {train.layout.name} ({train.n_sensors} elements)"
    )
    lv, lab = clf.training_windows(train)
    print(
        f"trained on glove-training seed {train_seed}: {lab.size} windows, "
        f"training window accuracy {np.mean(clf.predict(lv) == lab):.3f}"
    )
    cross = []
    for s in test_seeds:
        lv_s, lab_s = clf.training_windows(glove_training(seed=s, **kw))
        cross.append(np.mean(clf.predict(lv_s) == lab_s))
    print(
        f"glove-training of seeds {test_seeds.start}..{test_seeds.stop - 1} (other subjects, all 7 primitives): "
        f"window accuracy mean {np.mean(cross):.3f} min {np.min(cross):.3f}"
    )
    tasks = (
        ("mug-reorientation", mug_reorientation, ["P7"] + ["P1", "P5", "P7"] * 3),
        ("mug-displacement", mug_displacement, ["P7", "P3", "P5"]),
    )
    for name, fn, want in tasks:
        win, frame_h, frame_g, ceiling, collar, exact, clean_ok, exact_h = [], [], [], [], [], 0, 0, 0
        levels: dict[str, list[str]] = {}
        rates = []
        for s in test_seeds:
            log = fn(seed=s, **kw)
            generator = _generator_labels(log, log.meta)
            if tmp_dir is not None:
                log = _via_csv(log, Path(tmp_dir.name), f"{name}-{s}")
            rates.append(log.rate)
            pred, truth = _window_truth(clf, log)
            win.append(np.mean(pred == truth))
            seq = clf.sequence(log)
            raw, clean = _orders(clf, seq, log)
            exact += raw == want
            clean_ok += clean == want
            for p in seq.primitives:
                for r, v in (p.region_levels or {}).items():
                    if v != "NotActive":
                        levels.setdefault(str(p.label), []).append(r)
            seq_h = hmm.sequence(log)
            exact_h += [str(hmm.classes_[x.primitive]) for x in seq_h.segments] == want
            decoded = hmm.classes_[hmm.predict_log(log)]
            frame_h.append(np.mean(decoded == log.labels))
            frame_g.append(np.mean(decoded == generator))
            ceiling.append(np.mean(generator == log.labels))
            away = _outside_collar(log.labels, log.time, _COLLAR)
            collar.append(np.mean(decoded[away] == log.labels[away]))
        n = len(test_seeds)
        print(
            f"{name} (truth {' '.join(want)}), test seeds {test_seeds.start}..{test_seeds.stop - 1}"
            f"{' via pbd import csv' if csv else ''}, rates {min(rates):.0f}-{max(rates):.0f} Hz:"
        )
        print(
            f"  window MAP: window accuracy mean {np.mean(win):.3f} min {np.min(win):.3f}; "
            f"order exact {exact}/{n}, exact apart from single-window blips {clean_ok}/{n}"
        )
        print(
            f"  frame-rate HMM (default): frame accuracy mean {np.mean(frame_h):.3f} min {np.min(frame_h):.3f}; "
            f"order exact {exact_h}/{n}; against the generator's own switches (no annotator): "
            f"mean {np.mean(frame_g):.3f} min {np.min(frame_g):.3f}"
        )
        print(
            f"  annotator ceiling (the generator's own switches scored against the annotator's labels, what a "
            f"decoder without the annotator's errors gets): mean {np.mean(ceiling):.3f} min {np.min(ceiling):.3f}"
        )
        print(
            f"  frame-rate HMM outside a +-{_COLLAR:g} s collar of the annotator's boundaries: "
            f"mean {np.mean(collar):.3f} min {np.min(collar):.3f}"
        )
        print(
            f"tactile_{family or 'default'}_{name}_hmm_frame_acc_min={np.min(frame_h):.3f} exact={exact_h}/{n} "
            f"generator_acc_min={np.min(frame_g):.3f} annotator_ceiling_min={np.min(ceiling):.3f}"
        )
        for lab_name in sorted(levels):
            regs, counts = np.unique(levels[lab_name], return_counts=True)
            often = [f"{r} ({c}/{n})" for r, c in zip(regs, counts, strict=True) if c >= 0.8 * n]
            print(f"  decoded {lab_name}: regions Low/HighActive in >= 80% of the logs: {', '.join(often) or 'none'}")


def ablation(train_seed: int, test_seeds: range, family: str | None = None) -> None:
    """Frame-rate HMM variants: frame smoothing [s] x evidence span [windows] x boundary search [s]."""
    from pbd.segmentation import tactile as module

    kw = {} if family is None else {"family": family}
    train = glove_training(seed=train_seed, **kw)
    logs = [
        (fn(seed=s, **kw), want)
        for s in test_seeds
        for fn, want in (
            (mug_reorientation, ["P7"] + ["P1", "P5", "P7"] * 3),
            (mug_displacement, ["P7", "P3", "P5"]),
        )
    ]
    names = ("_FRAME_SMOOTHING", "_EVIDENCE_SPAN", "_BOUNDARY_SEARCH")
    default = tuple(getattr(module, n) for n in names)
    variants = (
        (0.05, 0.5, 0.25),
        (0.05, 0.5, 0.0),
        (0.05, 1.0, 0.25),
        (0.5, 0.5, 0.25),
        (0.002, 0.5, 0.25),
        (0.05, 0.5, 0.1),
    )
    print(
        f"family {family or 'default'}, trained on seed {train_seed}, "
        f"{len(logs)} mug logs of seeds {test_seeds.start}..{test_seeds.stop - 1}"
    )
    try:
        for variant in variants:
            for n, v in zip(names, variant, strict=True):
                setattr(module, n, v)
            hmm = TactilePrimitiveClassifier(smoothing="hmm").fit(train)
            acc, acc_g, exact = [], [], 0
            for log, want in logs:
                decoded = hmm.classes_[hmm.predict_log(log)]
                acc.append(np.mean(decoded == log.labels))
                acc_g.append(np.mean(decoded == _generator_labels(log, log.meta)))
                exact += [str(hmm.classes_[x.primitive]) for x in hmm.sequence(log).segments] == want
            smooth, span, search = variant
            tag = " (default)" if variant == default else ""
            print(
                f"frame smoothing {smooth * 1e3:g} ms, evidence span {span:g} window, boundary search "
                f"{search * 1e3:g} ms{tag}: frame accuracy mean {np.mean(acc):.3f} min {np.min(acc):.3f} "
                f"[generator's switches {np.mean(acc_g):.3f} min {np.min(acc_g):.3f}]; order exact {exact}/{len(logs)}"
            )
    finally:
        for n, v in zip(names, default, strict=True):
            setattr(module, n, v)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hours", type=float, default=1.0)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--no-hmm", action="store_true", help="skip the frame-rate HMM variant")
    ap.add_argument("--reproduce", action="store_true", help="print the Faria 5.7.3 reproduction figures instead")
    ap.add_argument("--train-seed", type=int, default=0)
    ap.add_argument("--test-seeds", type=int, default=10, help="decode mug tasks of seeds 1..N")
    ap.add_argument("--ablation", action="store_true", help="compare frame-rate HMM variants instead")
    ap.add_argument(
        "--family",
        choices=("tune", "heldout", "wide"),
        default=None,
        help="--reproduce / --ablation on logs of this generator-settings family (pbd.synth.settings)",
    )
    ap.add_argument("--csv", action="store_true", help="--reproduce: bring every test log in through pbd import csv")
    args = ap.parse_args(argv)
    if args.ablation:
        ablation(args.train_seed, range(1, args.test_seeds + 1), args.family)
        return 0
    if args.reproduce:
        reproduce(args.train_seed, range(1, args.test_seeds + 1), args.family, args.csv)
        return 0

    t0 = time.perf_counter()
    readings, t, labels, layout = build_hour(args.hours)
    clf = TactilePrimitiveClassifier(smoothing="none").fit(glove_training(seed=0))
    print(
        f"built {readings.shape[0]} frames x {readings.shape[1]} elements ({readings.nbytes / 1e6:.0f} MB uint8) "
        f"in {time.perf_counter() - t0:.1f} s (not timed)"
    )

    times = []
    for _ in range(max(1, args.repeat)):
        t1 = time.perf_counter()
        ids = clf.predict_readings(readings, t, layout, rate=GLOVE_RATE_HZ)
        times.append(time.perf_counter() - t1)
    med = float(np.median(times))
    _, _, fw = window_means(np.zeros(t.size), t, clf.window)
    n_windows = int(fw[-1]) + 1
    # window accuracy against the majority ground truth of each window
    codes = np.searchsorted(clf.classes_, labels)
    counts = np.zeros((n_windows, clf.classes_.size), dtype=np.int64)
    np.add.at(counts, (fw, codes), 1)
    truth_w = np.argmax(counts, axis=1)
    pred_w = ids[np.searchsorted(fw, np.arange(n_windows))]
    window_acc = float(np.mean(pred_w == truth_w))
    print(
        f"window MAP (Faria): {n_windows} windows of {clf.window:g} s; times {', '.join(f'{x:.2f}' for x in times)} s; "
        f"median {med:.2f} s = {t.size / med / 1e6:.2f} M frames/s; window accuracy {window_acc:.3f}"
    )

    hmm_s, hmm_acc = float("nan"), float("nan")
    if not args.no_hmm:
        hmm = TactilePrimitiveClassifier(smoothing="hmm").fit(glove_training(seed=0))
        t1 = time.perf_counter()
        ids_h = hmm.predict_readings(readings, t, layout, rate=GLOVE_RATE_HZ)
        hmm_s = time.perf_counter() - t1
        hmm_acc = float(np.mean(ids_h == codes))
        print(f"frame-rate HMM: {hmm_s:.2f} s; frame accuracy {hmm_acc:.3f}")
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6  # kB -> GB on Linux
    print(f"peak resident memory {peak:.2f} GB")
    print(
        f"tactile_frames={t.size} window_classify_s={med:.3f} hmm_s={hmm_s:.3f} target_s=10 "
        f"window_acc={window_acc:.3f} hmm_frame_acc={hmm_acc:.3f}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
