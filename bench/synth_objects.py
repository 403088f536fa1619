"""The synthetic demonstrator on a family of generated objects (not the reference prism).

For each object (square / hexagonal / octagonal prisms of 12-25 mm apothem, boxes, cylinders;
40-80 pads named ``s01``.., rotated and translated, 33-100 Hz) and subject, a screw demo and a
writing demo; prints medians and minima over the family::

    python bench/synth_objects.py [--objects 12] [--seed 900]

``screw_k2_accuracy``: EM K = 2 (the existing segmenter, defaults), noncontact vs rotation,
approach/release frames left out (as tests/test_segmentation_papers.py scores the reference);
``screw_grip_ratio``: mean σ_f1 during rotation / during approach; ``writing_k8_accuracy``: EM K = 8
against the 8 groups. Seeds >= 900 are held out from every choice made in pbd/synth/surface.py.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from object_layouts import box_layout, cylinder_layout, prism_layout, random_rotation

from pbd.features.cfi import log_cfi
from pbd.segmentation import EMSegmenter, evaluate_labels
from pbd.synth import screw_task, writing_task

ROT = {"clockwise": "rotation", "counterclockwise": "rotation"}


def family(n: int, seed: int):
    rng = np.random.default_rng(seed)
    for i in range(n):
        kind = ("square", "hexagon", "octagon", "box", "cylinder")[i % 5]
        rot, shift = random_rotation(rng), rng.uniform(-0.05, 0.05, 3)
        pads = int(rng.integers(40, 81))
        noise = {"pos_noise": 0.0003, "angle_noise": math.radians(1.0)}
        if kind in ("square", "hexagon", "octagon"):
            nf = {"square": 4, "hexagon": 6, "octagon": 8}[kind]
            lay = prism_layout(
                nf,
                float(rng.uniform(0.012, 0.025)),
                pads,
                rng=rng,
                pitch=float(rng.uniform(0.012, 0.02)),
                rot=rot,
                shift=shift,
                name=f"{kind}{i}",
                **noise,
            )
        elif kind == "box":
            dims = np.array([rng.uniform(0.025, 0.05), rng.uniform(0.035, 0.06), rng.uniform(0.12, 0.2)])
            lay = box_layout(dims, pads, rng=rng, rot=rot, shift=shift, name=f"box{i}", **noise)
        else:
            lay = cylinder_layout(
                float(rng.uniform(0.012, 0.025)),
                float(rng.uniform(0.12, 0.2)),
                pads,
                rng=rng,
                columns=int(rng.choice([6, 8, 12])),
                rot=rot,
                shift=shift,
                name=f"cyl{i}",
                **noise,
            )
        yield lay, float(rng.choice([33.0, 50.0, 100.0]))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--objects", type=int, default=10)
    ap.add_argument("--seed", type=int, default=900)
    args = ap.parse_args()
    acc2, grip, acc8, t0 = [], [], [], time.perf_counter()
    for i, (lay, rate) in enumerate(family(args.objects, args.seed)):
        subject = args.seed + i
        log = screw_task(subject, layout=lay, rate=rate)
        m = EMSegmenter(n_primitives=2).fit_log(log)
        acc2.append(
            evaluate_labels(m.labels_, log.labels, log.time, label_map=ROT, ignore=("approach", "release"))["accuracy"]
        )
        sig = log_cfi(log)[:, 0]
        lab = np.asarray(log.labels)
        rot = np.isin(lab, ["clockwise", "counterclockwise"])
        grip.append(float(sig[rot].mean() / sig[lab == "approach"].mean()))
        w = writing_task(subject, layout=lay, rate=rate)
        m8 = EMSegmenter(n_primitives=8).fit_log(w)
        acc8.append(evaluate_labels(m8.labels_, w.labels, w.time)["accuracy"])
        print(f"# {lay.name} {lay.n_sensors} pads {rate:g} Hz: k2={acc2[-1]:.3f} grip={grip[-1]:.2f} k8={acc8[-1]:.3f}")
    print(
        f"objects={len(acc2)} screw_k2_accuracy_median={np.median(acc2):.3f} screw_k2_accuracy_min={min(acc2):.3f} "
        f"screw_grip_ratio_min={min(grip):.2f} writing_k8_accuracy_median={np.median(acc8):.3f} "
        f"writing_k8_accuracy_min={min(acc8):.3f} seconds={time.perf_counter() - t0:.1f}"
    )


if __name__ == "__main__":
    main()
