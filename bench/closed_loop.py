"""Closed-loop real-time factor: the embedded screw demo executed on a simulated hand at 1 kHz, one core.

Segments the demo, maps it to force targets, then runs :func:`pbd.execution.execute` once with its
per-part timers and prints the breakdown per control step:

* MuJoCo: ``mj_step``;
* kinematics: the Pinocchio calls of one controller step (``computeJointJacobians`` +
  ``updateFramePlacements`` + ``computeGeneralizedGravity``), timed separately at the recorded
  joint angles (median) and subtracted from the controller's time;
* QP: the solve time the controller reports;
* controller, rest: QP build, torque law, ramps (controller time − kinematics − QP);
* contact reading: the fingertip contact forces after each step;
* Python overhead: the executor's own loop (schedule, integral force feedback, recording).

Real-time factor = simulated seconds / wall seconds of that run. Last line:
``realtime_factor=<rtf> mj_step_share=<fraction of wall time in mj_step>``.

Usage: ``python bench/closed_loop.py [--robot allegro_right] [--demo demos/screw.h5] [--seconds S]``
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robot", default="allegro_right")
    ap.add_argument("--demo", default=None, help="demo log (default the embedded screw demo)")
    ap.add_argument("--seconds", type=float, default=None, help="execute only the first S demo seconds")
    ap.add_argument("--fixture", default="hinge")
    args = ap.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})

    import pinocchio as pin

    from pbd import logs
    from pbd.execution import HINGE_DAMPING, execute
    from pbd.pipeline import default_demo
    from pbd.primitives import PrimitiveSequence
    from pbd.robot import load_hand
    from pbd.robot.scene import build_scene
    from pbd.segmentation import segment
    from pbd.targets import make_targets

    demo = logs.load(args.demo or default_demo())
    seq, _ = segment(demo, method="cfi", k=2, random_state=0)
    if args.seconds is not None:
        segs = [s for s in seq.segments if s.start < seq.segments[0].start + args.seconds]
        seq = PrimitiveSequence(
            seq.primitives,
            segs,
            source=seq.source,
            method=seq.method,
            params=seq.params,
            rate=seq.rate,
            layout=seq.layout,
        )
    hand = load_hand(args.robot)
    targets = make_targets(seq, hand)
    scene = build_scene(hand, demo.layout, fixture=args.fixture, hinge_damping=HINGE_DAMPING)

    timers: dict[str, float] = {}
    log = execute(seq, targets, scene, progress=False, timers=timers)
    steps = timers["steps"]
    sim = log.meta["sim_time_s"]
    wall = timers["loop"]

    # kinematics of one controller step, at the recorded joint angles
    model = hand.model
    data = model.createData()
    qs = log.channels["q"][:: max(1, int(steps) // 2000)]
    samples = []
    for q in qs:
        t0 = time.perf_counter()
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        pin.computeGeneralizedGravity(model, data, q)
        samples.append(time.perf_counter() - t0)
    kin = float(np.median(samples)) * steps

    us = 1e6 / steps
    parts = {
        "MuJoCo mj_step": timers["mj_step"],
        "kinematics (Pinocchio)": kin,
        "QP solve": timers["qp"],
        "controller, rest (QP build, torque law)": timers["controller"] - kin - timers["qp"],
        "contact reading": timers["contacts"],
        "Python overhead (executor loop, recording)": wall
        - timers["controller"]
        - timers["mj_step"]
        - timers["contacts"],
    }
    print(
        f"robot {hand.name}, fixture {args.fixture}, {int(steps)} control steps at "
        f"{log.meta['control_rate']:g} Hz ({sim:.2f} s simulated) in {wall:.2f} s wall, one core"
    )
    print(f"{'part':45s} {'us/step':>9s} {'share':>7s}")
    for name, value in parts.items():
        print(f"{name:45s} {value * us:9.1f} {value / wall:7.1%}")
    print(f"{'total':45s} {wall * us:9.1f} {1:7.0%}")
    print(f"fallbacks {log.meta['n_fallbacks']}, interrupted {log.meta['interrupted']}")
    print(f"realtime_factor={sim / wall:.2f} mj_step_share={timers['mj_step'] / wall:.3f}")


if __name__ == "__main__":
    main()
