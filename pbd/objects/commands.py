"""``pbd object LAYOUT.json|DEMO.h5 [-o OBJECT.json] [--force]``: the object of a sensor layout.

Prints where the sensors are (on the object or on the hand), the object (its explicit ``object``
entry or the one inferred from the pads: kind, size, mass, axis, centre) and how many pads lie on
each face; ``-o`` writes the layout with that ``object`` entry filled in (a user can then edit it).
"""

from __future__ import annotations

import argparse
from collections import Counter
from typing import Any

from pbd._command_io import command_io

__all__ = ["register"]


def register(subparsers: Any) -> None:
    """Add the ``object`` subcommand."""
    p = subparsers.add_parser(
        "object",
        help="show the object of a sensor layout (explicit, or inferred from the pads' positions and normals)",
        description="Show which object a layout's pads lie on: its 'object' entry, or the prism / box / "
        "cylinder / convex hull inferred from the pads (docs/devices.md). Pads on no surface are named.",
    )
    p.add_argument("source", metavar="LAYOUT.json|DEMO.h5", help="a pbd.layout/1 JSON file or a demo log")
    p.add_argument("-o", "--output", metavar="OUT.json", help="write the layout with its object entry filled in")
    p.add_argument("--force", action="store_true", help="overwrite an existing output")
    p.set_defaults(func=command_io(run, inputs=("source",), outputs=("output",), positional=("source",)))


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from pbd._io import check_output_path
    from pbd.objects import object_of_layout, sensor_mount
    from pbd.sensing import SensorLayout

    src = Path(args.source)
    if args.output:
        check_output_path(args.output, overwrite=args.force, inputs=[src])
    if src.suffix.lower() in (".h5", ".hdf5"):
        from pbd import logs

        layout = logs.load(src).layout
    else:
        layout = SensorLayout.load_json(src)
    mount = sensor_mount(layout)
    print(f"{src}: layout {layout.name!r}, {layout.n_sensors} sensors on the {mount}")
    if mount == "hand":
        obj = layout.object or {}
        print(f"  a glove: regions {list(layout.region_names)}; held object {obj.get('held', 'mug')!r}")
        return 0
    shape = object_of_layout(layout)
    explicit = (layout.object or {}).get("kind") is not None
    size = " x ".join(f"{1000 * s:.1f}" for s in shape.size)
    print(f"  object ({'explicit' if explicit else 'inferred'}): {shape.kind}, {size} mm, {1000 * shape.mass_kg:.0f} g")
    print(f"  centre {[round(float(c), 5) for c in shape.centre]} m, axis {[round(float(a), 4) for a in shape.axis]}")
    counts = Counter(shape.pads.values())
    print("  pads per surface: " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())))
    if args.output:
        d = layout.to_dict()
        d["object"] = {**(layout.object or {}), **shape.to_dict()}
        SensorLayout.from_dict(d).save_json(args.output, overwrite=args.force)
        print(f"wrote {args.output}")
    return 0
