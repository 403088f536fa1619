"""Benchmark: planning (placement + contacts + force targets) for the writing demo and a 1-minute screw demo.

Run: ``python bench/targets.py [--robot allegro_right] [--repeat 1]``

Each timed run is what ``pbd targets primitives.json --robot R`` does after segmentation:
:func:`pbd.targets.make_targets` on the demo's primitive sequence — the object's placement in the
hand (:func:`pbd.targets.placement.plan_placement`: candidate poses, workspace reachability, MuJoCo
verification), the contact selection, the grasp plan through the sequence (one grasp held where it
serves, planned regrasps) and the CFI matching of every primitive. The segmentation (CFI, EM, HMM)
is done once beforehand and not timed. Demos: the embedded writing demo (``demos/writing.h5``,
``--k 8``) and a synthetic screw demo of ~1 minute (``pbd synth screw --seed 0
--duration-scale 1.25``, ``--k 2``). Target: < 10 s each on the development machine.

Last lines: ``plan_writing_s=<median> regrasps=<n> worst_cfi=<targets' worst CFI error>`` and
``plan_screw_1min_s=<median> demo_s=<duration> worst_cfi=<...>``.
"""

from __future__ import annotations

import argparse
import statistics
import time

from pbd import logs
from pbd.resources import demos_dir
from pbd.robot import load_hand
from pbd.segmentation import segment
from pbd.synth import TASKS
from pbd.targets import make_targets


def _time(sequence, hand, repeat: int):
    times, targets = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        targets = make_targets(sequence, hand)
        times.append(time.perf_counter() - t0)
    return statistics.median(times), targets


def _worst(targets) -> float:
    return max((t.cfi_rel_error for t in targets.primitives.values() if t.kind == "contact"), default=0.0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robot", default="allegro_right")
    ap.add_argument("--repeat", type=int, default=1)
    args = ap.parse_args()
    hand = load_hand(args.robot)

    writing = logs.load(demos_dir() / "writing.h5")
    seq_w, _ = segment(writing, method="cfi", k=8, random_state=0)
    t_w, tg_w = _time(seq_w, hand, args.repeat)
    plan = tg_w.params.get("grasp_plan") or {}
    print(f"plan_writing_s={t_w:.2f} regrasps={plan.get('n_regrasps')} worst_cfi={_worst(tg_w):.4f}")

    screw = TASKS["screw"](seed=0, duration_scale=1.25)
    seq_s, _ = segment(screw, method="cfi", k=2, random_state=0)
    t_s, tg_s = _time(seq_s, hand, args.repeat)
    print(f"plan_screw_1min_s={t_s:.2f} demo_s={screw.duration:.1f} worst_cfi={_worst(tg_s):.4f}")


if __name__ == "__main__":
    main()
