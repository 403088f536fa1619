"""Benchmark: segment a 1-hour prism log at 33 Hz (~119k frames) end to end (target < 2 s).

Run: ``python bench/segmentation.py [--hours 1] [--k 2] [--smoothing hmm] [--temporal none|rate] [--repeat 3]``

``python bench/segmentation.py --reproduce [--family tune,heldout] [--first-seed 100,400] [--seeds 8]``
instead prints the reproduction table of Matsuo 2009 Sec. IV (docs/segmentation.md) over that many
synthetic subjects per generator-settings family, side by side: the ``tune`` family (where the
methods were chosen) and the disjoint ``heldout`` family (other seeds and other settings: the
figures that measure transfer), with the defaults, the ``temporal="rate"`` option and the full
covariances of before issue 14. ``--family default`` is the embedded demos' settings.

The log is synthetic screw demonstrations of several subjects (``pbd.synth.TASKS["screw"]``)
concatenated on one time base up to the requested duration, written to HDF5 once. Each timed
run is what ``pbd segment LOG.h5 --k 2 -o primitives.json`` does: load the HDF5 log, CFI of every
frame, EM fit, sticky-HMM Viterbi decoding, per-primitive description, JSON written. The last
line reads ``segment_1h_s=<median seconds> frames=<T> accuracy=<matched accuracy>``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from pbd.features import log_cfi
from pbd.logs import DemoLog, load, save
from pbd.segmentation import EMSegmenter, evaluate_segmentation
from pbd.synth import TASKS


def hour_log(hours: float) -> DemoLog:
    target = hours * 3600.0
    parts, t_end, seed = [], 0.0, 0
    while t_end < target:
        lg = TASKS["screw"](seed=seed)
        parts.append(lg)
        t_end += lg.duration + 1.0 / lg.rate
        seed += 1
    rate = parts[0].rate
    readings = np.concatenate([p.readings for p in parts])
    labels = np.concatenate([p.labels for p in parts])
    n = round(target * rate)
    return DemoLog(
        time=np.arange(n) / rate,
        readings=readings[:n],
        layout=parts[0].layout,
        labels=labels[:n],
        meta={
            "device": "matsuo-prism",
            "task": "screw",
            "subject": f"seeds 0-{seed - 1}",
            "source": "bench/segmentation.py",
            "rate": rate,
        },
    )


ROT = {"clockwise": "rotation", "counterclockwise": "rotation"}
TRANS = ("approach", "release")
PAPER = {"scaling": "none", "smoothing": "none", "covariance_type": "full"}
TEMPORAL = {"temporal": "rate"}  # the speed-of-change feature (docs/segmentation.md), window 0.2 s
FULL = {"covariance_type": "full"}  # "full cov": the K >= 3 default before issue 14 (now diagonal)


def reproduce(seeds: list[int], auto: bool, family: str | None = None) -> tuple[str, dict[str, str]]:
    """Matsuo 2009 Sec. IV on synthetic subjects ``seeds``: (column header, {claim: figure}).

    ``family``: the logs' generator settings are drawn per seed from that family of
    :data:`pbd.synth.settings.FAMILIES` (``tune`` for choosing methods, ``heldout`` / ``wide``
    for reporting); None: the embedded demos' settings.
    """
    from pbd.segmentation import evaluate_labels

    def acc(m: EMSegmenter, log: DemoLog, **kw: object) -> dict:
        return evaluate_labels(m.labels_, log.labels, log.time, **kw)  # type: ignore[arg-type]

    rows: dict[str, list[float]] = {}
    third_ok: dict[str, int] = {}
    autos: dict[str, list[int]] = {"screw": [], "writing": []}
    fam = {} if family is None else {"family": family}
    rates: list[float] = []
    for seed in seeds:
        log = TASKS["screw"](seed=seed, **fam)
        rates.append(log.rate)
        m2 = EMSegmenter(2).fit_log(log)
        r = acc(m2, log, label_map=ROT, ignore=TRANS)
        rows.setdefault("screw K=2 cfi, transitions left out: accuracy", []).append(r["accuracy"])
        rows.setdefault("screw K=2 cfi, transitions left out: boundary F1 (0.5 s)", []).append(r["boundary_f1"])
        rows.setdefault("screw K=2 cfi, transitions left out: edit score", []).append(r["edit"])
        all_rot = {**ROT, "approach": "rotation", "release": "rotation"}
        rows.setdefault("screw K=2 cfi, transitions as rotation: accuracy", []).append(
            acc(m2, log, label_map=all_rot)["accuracy"]
        )
        for tag, kw in (("", {}), (" temporal=rate", TEMPORAL), (" full cov", FULL)):
            if tag == " temporal=rate":
                mt = EMSegmenter(2, **kw).fit_log(log)
                rows.setdefault(f"screw K=2 cfi{tag}, transitions left out: accuracy", []).append(
                    acc(mt, log, label_map=ROT, ignore=TRANS)["accuracy"]
                )
                rows.setdefault(f"screw K=2 cfi{tag}, transitions as rotation: accuracy", []).append(
                    acc(mt, log, label_map=all_rot)["accuracy"]
                )
            m3 = EMSegmenter(3, **kw).fit_log(log)
            r3 = acc(m3, log, label_map={**ROT, "approach": "approach/release", "release": "approach/release"})
            third_ok[tag] = third_ok.get(tag, 0) + (
                sorted(r3["mapping"].values()) == ["approach/release", "noncontact", "rotation"]
            )
            third = {v: int(k) for k, v in r3["mapping"].items()}.get("approach/release", -1)
            trans = np.isin(log.labels, TRANS)
            rows.setdefault(f"screw K=3{tag}: share of approach/release frames in the third primitive", []).append(
                float(np.mean(m3.labels_[trans] == third))
            )
            rows.setdefault(f"screw K=3{tag}: share of the third primitive that is approach/release", []).append(
                float(np.mean(trans[m3.labels_ == third])) if np.any(m3.labels_ == third) else 0.0
            )
            rows.setdefault(f"screw K=3 cfi{tag} (noncontact / rotation / approach-release): accuracy", []).append(
                r3["accuracy"]
            )
        for feats in ("cfi", "raw"):
            mp = EMSegmenter(2, features=feats, **PAPER).fit_log(log)
            rows.setdefault(f"screw K=2 {feats}, paper's EM (no scaling/smoothing): accuracy", []).append(
                acc(mp, log, label_map=ROT, ignore=TRANS)["accuracy"]
            )
        mr = EMSegmenter(2, features="raw").fit_log(log)
        rows.setdefault("screw K=2 raw, our defaults (log, HMM, diag): accuracy", []).append(
            acc(mr, log, label_map=ROT, ignore=TRANS)["accuracy"]
        )
        wlog = TASKS["writing"](seed=seed, **fam)
        w8 = EMSegmenter(8).fit_log(wlog)
        rw = acc(w8, wlog)
        rows.setdefault("writing K=8 cfi (groups I-VIII): accuracy", []).append(rw["accuracy"])
        rows.setdefault("writing K=8 cfi: ARI", []).append(rw["ari"])
        rows.setdefault("writing K=8 cfi temporal=rate: accuracy", []).append(
            acc(EMSegmenter(8, **TEMPORAL).fit_log(wlog), wlog)["accuracy"]
        )
        rows.setdefault("writing K=8 cfi full cov: accuracy", []).append(
            acc(EMSegmenter(8, **FULL).fit_log(wlog), wlog)["accuracy"]
        )
        wn = EMSegmenter(8, smoothing="none").fit_log(wlog)
        rows.setdefault("writing K=8 cfi, no smoothing: accuracy", []).append(acc(wn, wlog)["accuracy"])
        if auto:
            autos["screw"].append(EMSegmenter("auto").fit_log(log).n_primitives_)
            autos["writing"].append(EMSegmenter("auto").fit_log(wlog).n_primitives_)
    header = f"{family or 'default'} {seeds[0]}-{seeds[-1]} ({min(rates):.0f}-{max(rates):.0f} Hz)"
    out = {name: _stat(vals) for name, vals in rows.items()}
    for tag, n in third_ok.items():
        out[f"screw K=3{tag}: a primitive matched (Hungarian) to approach/release"] = f"{n}/{len(seeds)} subjects"
    if auto:
        for task, ks in autos.items():
            hist = ", ".join(f"{k}: {ks.count(k)}" for k in sorted(set(ks)))
            out[f"{task} K=auto: chosen K (K: subjects)"] = hist
    return header, out


def print_side_by_side(columns: list[tuple[str, dict[str, str]]]) -> None:
    """One line per claim, one column per settings family (the first family's claims, in order)."""
    width = 2 + max(max(len(h) for h, _ in columns), max(len(v) for _, col in columns for v in col.values()))
    left = 2 + max(len(name) for name in columns[0][1])
    print(f"{'figure':<{left}}" + "".join(f"{h:<{width}}" for h, _ in columns).rstrip())
    for name in columns[0][1]:
        print(f"{name:<{left}}" + "".join(f"{col.get(name, '-'):<{width}}" for _, col in columns).rstrip())


def _stat(values: list[float]) -> str:
    return f"mean {np.mean(values):.3f} (min {np.min(values):.3f})"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hours", type=float, default=1.0)
    ap.add_argument("--k", default="2")
    ap.add_argument("--smoothing", default="hmm", choices=("hmm", "none"))
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--temporal", default="none", choices=("none", "rate"), help="EMSegmenter temporal option")
    ap.add_argument("--reproduce", action="store_true", help="print the Matsuo 2009 reproduction table instead")
    ap.add_argument("--seeds", type=int, default=8, help="--reproduce: subjects per settings family (default 8)")
    ap.add_argument(
        "--first-seed",
        default="100,400",
        help="--reproduce: first seed of each family, comma-separated in the order of --family (default 100,400)",
    )
    ap.add_argument("--no-auto", action="store_true", help="--reproduce without the (slower) K=auto rows")
    ap.add_argument(
        "--family",
        default="tune,heldout",
        help="--reproduce: generator-settings families side by side, comma-separated, of tune, heldout, wide "
        "and default (the embedded demos' settings); default tune,heldout",
    )
    args = ap.parse_args()
    if args.reproduce:
        families = [f.strip() for f in args.family.split(",") if f.strip()]
        firsts = [int(x) for x in str(args.first_seed).split(",")]
        if len(firsts) == 1:
            firsts = firsts * len(families)
        if len(firsts) != len(families) or any(f not in ("tune", "heldout", "wide", "default") for f in families):
            ap.error("--family: names of tune, heldout, wide, default, one --first-seed each (or one for all)")
        columns = []
        for family, first in zip(families, firsts, strict=True):
            seeds = list(range(first, first + args.seeds))
            columns.append(reproduce(seeds, auto=not args.no_auto, family=None if family == "default" else family))
        print_side_by_side(columns)
        return
    k = args.k if args.k == "auto" else int(args.k)
    log = hour_log(args.hours)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "hour.h5"
        save(log, path)
        out = Path(tmp) / "primitives.json"
        times, stages = [], []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            lg = load(path)
            t1 = time.perf_counter()
            cfi = log_cfi(lg)
            t2 = time.perf_counter()
            model = EMSegmenter(n_primitives=k, smoothing=args.smoothing, temporal=args.temporal).fit(cfi, rate=lg.rate)
            t3 = time.perf_counter()
            seq = model.sequence(lg, model.labels_, source=str(path), cfi=cfi)
            seq.save(out, overwrite=True)
            t4 = time.perf_counter()
            times.append(t4 - t0)
            stages.append((t1 - t0, t2 - t1, t3 - t2, t4 - t3))
        med = statistics.median(times)
        st = np.median(np.array(stages), axis=0)
        res = evaluate_segmentation(
            seq,
            log,
            label_map={"clockwise": "rotation", "counterclockwise": "rotation"},
            ignore=("approach", "release"),
        )
    print(
        f"log: {log.n_frames} frames x {log.n_sensors} pads, {log.duration / 3600:.2f} h at {log.rate:g} Hz "
        f"(cpu count {os.cpu_count()})"
    )
    print(
        f"stages (median of {args.repeat}): load {st[0]:.3f} s, cfi {st[1]:.3f} s, EM+HMM fit/decode {st[2]:.3f} s, "
        f"describe+save {st[3]:.3f} s"
    )
    print(f"K={model.n_primitives_} smoothing={args.smoothing} temporal={args.temporal}: {len(seq.segments)} segments")
    print(f"segment_1h_s={med:.3f} frames={log.n_frames} accuracy={res['accuracy']:.4f}")


if __name__ == "__main__":
    main()
