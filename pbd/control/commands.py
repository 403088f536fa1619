"""``pbd grasp-forces``: thin CLI over :func:`pbd.control.optimal_contact_forces`.

``pbd grasp-forces allegro_right [--mass 0.253] [--mu 0.5] [--facets 8] [--f-min 0.5] [--out f.json]``
computes the minimum-norm fingertip forces that hold the instrumented prism (the robot's default
prism contacts, object at its configured pose) against gravity, prints them per fingertip and
optionally writes them as JSON (schema ``pbd.contact_forces/1``).
"""

from __future__ import annotations

import argparse
import math
from typing import Any

from pbd._command_io import command_io
from pbd._robot_input import ROBOT
from pbd.cli_args import integer, number

__all__ = ["SCHEMA", "register"]

SCHEMA = "pbd.contact_forces/1"


def register(subparsers: Any) -> None:
    """Add ``grasp-forces`` to the ``pbd`` parser."""
    p = subparsers.add_parser(
        "grasp-forces",
        help="fingertip forces holding the prism against gravity (grasp-force QP)",
        description="Minimum-norm contact forces, inside inner friction pyramids, that hold the "
        "instrumented prism against gravity with a robot's default prism contacts.",
    )
    p.add_argument("robot", help="robot name (e.g. allegro_right) or robot .toml path")
    p.add_argument(
        "--mass",
        type=number(0, low_open=True, unit="kg"),
        default=None,
        help="object mass [kg] (default: the layout's object mass)",
    )
    p.add_argument("--mu", type=number(0, low_open=True), default=0.5, help="friction coefficient (default 0.5)")
    p.add_argument("--facets", type=integer(3), default=8, help="sides of the inner friction pyramid (default 8)")
    p.add_argument(
        "--f-min", type=number(0, unit="N"), default=0.0, help="minimum normal force per contact [N] (default 0)"
    )
    p.add_argument(
        "--f-max",
        type=number(0, low_open=True, allow_inf=True, unit="N"),
        default=math.inf,
        help="maximum normal force per contact [N]",
    )
    p.add_argument("--solver", default="daqp", help="qpsolvers solver name (default daqp)")
    p.add_argument("--out", default=None, help="write the forces as JSON to this path")
    p.add_argument("--force", action="store_true", help="overwrite --out if it exists")
    p.set_defaults(func=command_io(_cmd_grasp_forces, inputs=(ROBOT,), outputs=("out",), positional=("robot",)))


def _cmd_grasp_forces(args: argparse.Namespace) -> int:
    import numpy as np

    from pbd._io import atomic_write_json, check_output_path
    from pbd.control import cone_violation, optimal_contact_forces
    from pbd.errors import ConfigError
    from pbd.robot import load_hand
    from pbd.robot.grasp_posture import contact_targets, default_prism_contacts
    from pbd.sensing import matsuo_prism

    if args.out is not None:
        check_output_path(args.out, overwrite=args.force)
    hand = load_hand(args.robot)
    layout = matsuo_prism()
    mass = args.mass if args.mass is not None else float((layout.object or {}).get("mass", math.nan))
    if not (math.isfinite(mass) and mass > 0):  # --mass itself is checked by its type: this is the layout's
        raise ConfigError(f"layout {layout.name!r} gives no positive object mass ({mass:g}); give --mass KG")
    contacts = default_prism_contacts(hand, layout)
    fingers, points, outward, _ = contact_targets(hand, layout, contacts)
    normals = -outward
    origin = np.asarray(hand.config.object_pos, dtype=float)
    wrench = np.array([0.0, 0.0, mass * 9.81, 0.0, 0.0, 0.0])
    sol = optimal_contact_forces(
        points,
        normals,
        args.mu,
        wrench,
        f_min=args.f_min,
        f_max=args.f_max,
        facets=args.facets,
        solver=args.solver,
        origin=origin,
    )
    fn = np.einsum("ij,ij->i", sol.forces, normals)
    margin = cone_violation(sol.forces, normals, args.mu)
    print(f"{hand.name}: hold {mass:.3f} kg, mu={args.mu}, {args.facets}-sided inner pyramids, solver {sol.solver}")
    print(f"{'finger':<8} {'pad':<6} {'fx [N]':>8} {'fy [N]':>8} {'fz [N]':>8} {'f_n [N]':>8} {'|f_t|/f_n':>9}")
    for k, c in enumerate(contacts):
        f = sol.forces[k]
        ratio = f"{math.sqrt(max(float(f @ f - fn[k] ** 2), 0.0)) / fn[k]:9.3f}" if fn[k] > 1e-6 else f"{'-':>9}"
        print(f"{c.finger:<8} {c.pad:<6} {f[0]:8.3f} {f[1]:8.3f} {f[2]:8.3f} {fn[k]:8.3f} {ratio}")
    print(f"status={sol.status} residual={sol.residual:.2e} sum_f_n={fn.sum():.3f} N")
    if args.out is not None:
        atomic_write_json(
            args.out,
            {
                "schema": SCHEMA,
                "robot": hand.name,
                "fingers": [hand.fingers[int(i)] for i in fingers],
                "pads": [c.pad for c in contacts],
                "points": points,
                "normals": normals,
                "forces": sol.forces,
                "normal_forces": fn,
                "cone_margin": -margin,
                "wrench": wrench,
                "origin": origin,
                "mu": args.mu,
                "facets": args.facets,
                "status": sol.status,
                "residual": sol.residual,
                "solver": sol.solver,
            },
            overwrite=args.force,
        )
        print(f"wrote {args.out}")
    return 0
