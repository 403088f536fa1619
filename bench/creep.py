"""Object creep during holds and wall time, with and without MuJoCo's noslip iterations.

For each case (embedded demo x robot) the demo is segmented and mapped to force targets as
``pbd run`` does (screw: CFI segmentation, hinge fixture; mug demos: the tactile classifier
trained on ``demos/glove-training.h5``, glove targets, free object), then executed once per
``noslip_iterations`` value with everything else of the scene unchanged. Printed per case and
setting (``name=value``):

* ``creep_<case>_ns<N>_mm_s`` / ``_deg_s``: worst object creep speed over the holds
  (:func:`pbd.evaluation.object_creep`, least-squares slope of the pose);
* ``..._mean_mm_s`` / ``_mean_deg_s``: mean over the holds;
* ``..._wall_s``: wall time of the execution loop, ``..._cpu_s`` its process CPU time (less
  sensitive to other jobs on a shared machine); ``..._rtf``: real-time factor (wall);
* ``..._force_rms_rel_target``: worst steady measured-vs-target force error (context: noslip must
  not cost force tracking);
* ``..._fallbacks``.

Last line: ``cpu_ratio_median=<median over cases of cpu(noslip) / cpu(0)>``.

Usage: ``python bench/creep.py [--noslip 0 10] [--cases screw:allegro_right held_out.h5:trifinger ...]``
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import dataclasses  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

CASES = (
    "screw:allegro_right",
    "screw:trifinger",
    "mug-displacement:allegro_right",
    "mug-displacement:trifinger",
    "mug-reorientation:allegro_right",
    "mug-reorientation:trifinger",
)


def _prepare(demo_name: str, robot: str, tactile_model: object) -> tuple:
    from pbd import logs
    from pbd.execution import HINGE_DAMPING, TransitionTiming
    from pbd.pipeline import FIXTURE
    from pbd.resources import demos_dir
    from pbd.robot import load_hand
    from pbd.robot.mug import is_glove_layout
    from pbd.segmentation import segment
    from pbd.targets import make_targets
    from pbd.targets.glove import glove_fixture, glove_params, glove_targets, glove_timing

    path = Path(demo_name) if demo_name.endswith(".h5") else demos_dir() / f"{demo_name}.h5"
    demo = logs.load(path)
    hand = load_hand(robot)
    if is_glove_layout(demo.layout):
        seq, _ = segment(demo, method="tactile", model=tactile_model, random_state=0)
        targets = glove_targets(seq, hand, **glove_params(None))
        fixture, timing = glove_fixture(FIXTURE, FIXTURE), TransitionTiming(**glove_timing())
    else:
        seq, _ = segment(demo, method="cfi", k=2, random_state=0)
        targets = make_targets(seq, hand, fixture=FIXTURE)
        fixture, timing = FIXTURE, None
    return demo, hand, seq, targets, fixture, timing, HINGE_DAMPING


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--noslip", type=int, nargs="+", default=[0, 10], help="noslip_iterations values")
    ap.add_argument(
        "--cases", nargs="+", default=list(CASES), help="DEMO:ROBOT (an embedded demo's name or a .h5 path)"
    )
    args = ap.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})

    from pbd import logs
    from pbd.evaluation import force_tracking, object_creep
    from pbd.execution import execute
    from pbd.resources import demos_dir
    from pbd.robot.scene import CONTACT_SETTINGS, build_scene
    from pbd.segmentation.tactile import TactilePrimitiveClassifier

    tactile = None
    ratios = []
    print(f"default_noslip_iterations={CONTACT_SETTINGS.noslip_iterations}")
    for case in args.cases:
        demo_name, _, robot = case.rpartition(":")
        if tactile is None and "mug" in Path(demo_name).name:
            tactile = TactilePrimitiveClassifier().fit([logs.load(demos_dir() / "glove-training.h5")])
        demo, hand, seq, targets, fixture, timing, damping = _prepare(demo_name, robot, tactile)
        walls = {}
        for ns in args.noslip:
            settings = dataclasses.replace(CONTACT_SETTINGS, noslip_iterations=ns)
            scene = build_scene(hand, demo.layout, fixture=fixture, hinge_damping=damping, settings=settings)
            t0, c0 = time.perf_counter(), time.process_time()
            log = execute(seq, targets, scene, progress=False, timing=timing)
            wall, cpu = time.perf_counter() - t0, time.process_time() - c0
            walls[ns] = cpu
            cr = object_creep(log)
            tr = force_tracking(log)
            name = f"creep_{Path(demo_name).stem}_{robot}_ns{ns}"
            print(f"{name}_mm_s={1e3 * cr['speed_m_s']:.4f}")
            print(f"{name}_deg_s={57.29577951308232 * cr['rate_rad_s']:.4f}")
            print(f"{name}_mean_mm_s={1e3 * cr['speed_mean_m_s']:.4f}")
            print(f"{name}_mean_deg_s={57.29577951308232 * cr['rate_mean_rad_s']:.4f}")
            print(f"{name}_wall_s={wall:.2f}")
            print(f"{name}_cpu_s={cpu:.2f}")
            print(f"{name}_rtf={log.meta['sim_time_s'] / wall:.2f}")
            print(f"{name}_force_rms_rel_target={tr['force_rms_rel_target']:.4f}")
            print(f"{name}_fallbacks={log.meta['n_fallbacks']}", flush=True)
        base = walls.get(0)
        if base:
            ratios += [w / base for ns, w in walls.items() if ns != 0]
    if ratios:
        print(f"cpu_ratio_median={statistics.median(ratios):.3f}")


if __name__ == "__main__":
    main()
