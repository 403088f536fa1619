"""Cost of the object from the layout: inference and the scene replica, on generated layouts.

    python bench/objects.py [--repeats 20]

Prints ``infer_ms_median`` (``pbd.objects.infer_object`` over a family of prisms, boxes and
cylinders of 40-80 pads), ``hexprism_infer_ms`` (Matsuo's 60 pads without their object entry) and
``replica_build_ms_median`` (``add_object_replica`` + compile, no hand).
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

from pbd.objects import infer_object
from pbd.sensing import SensorLayout, matsuo_prism


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=20)
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    layouts = []
    for i in range(args.repeats):
        kw = {"rng": rng, "rot": random_rotation(rng), "pos_noise": 0.0003, "angle_noise": math.radians(1.0)}
        n = int(rng.integers(40, 81))
        if i % 3 == 0:
            layouts.append(prism_layout(int(rng.choice([4, 6, 8])), 0.018, n, **kw))
        elif i % 3 == 1:
            layouts.append(box_layout([0.04, 0.06, 0.15], n, **kw))
        else:
            layouts.append(cylinder_layout(0.02, 0.15, n, columns=12, **kw))
    infer_object(layouts[0])  # warm-up: the first call imports scipy's Qhull and NNLS
    times = []
    for lay in layouts:
        t0 = time.perf_counter()
        infer_object(lay)
        times.append(1000 * (time.perf_counter() - t0))
    bare = SensorLayout.from_dict({k: v for k, v in matsuo_prism().to_dict().items() if k != "object"})
    hex_t = []
    for _ in range(5):
        t0 = time.perf_counter()
        infer_object(bare)
        hex_t.append(1000 * (time.perf_counter() - t0))
    import mujoco

    from pbd.robot.objects import add_object_replica

    build = []
    for lay in layouts[:6]:
        t0 = time.perf_counter()
        spec = mujoco.MjSpec()
        add_object_replica(spec, lay, pos=np.zeros(3), quat=np.array([1.0, 0, 0, 0]), fixture="free")
        spec.compile()
        build.append(1000 * (time.perf_counter() - t0))
    print(
        f"layouts={len(times)} infer_ms_median={np.median(times):.1f} infer_ms_max={max(times):.1f} "
        f"hexprism_infer_ms={np.median(hex_t):.1f} replica_build_ms_median={np.median(build):.1f}"
    )


if __name__ == "__main__":
    main()
