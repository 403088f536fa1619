"""``pbd targets``: a primitive sequence -> per-primitive force targets for a robot (thin CLI)."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

from pbd._command_io import command_io
from pbd._robot_input import ROBOT
from pbd.cli_args import integer, number, number_list, seed
from pbd.errors import ConfigError

if TYPE_CHECKING:  # the parser stays light: the library loads in the handler
    from pbd.primitives import PrimitiveSequence
    from pbd.targets.force_targets import ForceTargets

__all__ = ["register", "run_targets"]


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``targets`` subcommand to ``sub`` (argparse subparsers)."""
    p = sub.add_parser(
        "targets",
        help="map primitives to contact-force targets for a robot hand",
        description="Map a primitive sequence (pbd.primitives/1 JSON) to per-primitive fingertip force targets "
        "(pbd.targets/1 JSON): CFI primitives by CFI matching on the object's pads (with contact selection), "
        "tactile primitives by the region map, the noncontact primitive by an open hand.",
    )
    p.add_argument("primitives", help="primitive sequence JSON (from `pbd segment`)")
    p.add_argument("--robot", required=True, help="robot name (e.g. allegro_right) or robot TOML path")
    p.add_argument("-o", "--output", help="write the targets JSON here")
    p.add_argument("--embed", metavar="PATH", help="also write a copy of the primitive sequence with the targets")
    p.add_argument(
        "--mu", type=number(0, low_open=True), default=0.8, help="fingertip friction coefficient (default 0.8)"
    )
    p.add_argument(
        "--fixture",
        default="hinge",
        choices=("hinge", "free", "fixed"),
        help="how the execution holds the object: the wrench components the fingers must apply (default hinge)",
    )
    p.add_argument(
        "--wrench",
        type=_WRENCH,
        default=None,
        help="'weight', 'zero' or 6 comma-separated numbers [N, N m] (default: 'weight' for the prism; 'zero' for a "
        "glove demo, whose mug stands on its support)",
    )
    p.add_argument(
        "--human-force-scale",
        type=_HUMAN_FORCE_SCALE,
        default="auto",
        help="glove demos: scale of the human's forces for the robot, in (0, 1], or 'auto' (largest scale within "
        "half the joint torque limits)",
    )
    p.add_argument("--match", default="singular_values", choices=("singular_values", "moments"), help="CFI distance")
    p.add_argument("--cone", default="inner", choices=("inner", "exact"), help="friction cone of the targets")
    p.add_argument(
        "--friction-margin",
        type=number(0, 1, low_open=True),
        default=0.8,
        help="share of the friction cone the targets may use (0.8)",
    )
    p.add_argument(
        "--f-min", type=number(0, unit="N"), default=1.0, help="smallest normal force of an active fingertip [N] (1)"
    )
    p.add_argument("--no-select", action="store_true", help="keep the robot's default contact set (no search)")
    p.add_argument("--no-posture", action="store_true", help="skip the grasp-posture reachability check")
    p.add_argument(
        "--shared-contacts", action="store_true", help="one contact set for all contact primitives (no regrasps)"
    )
    p.add_argument("--max-steps", type=integer(0), default=3, help="pad moves a fingertip may make from its default")
    p.add_argument("--seed", type=seed, default=0)
    p.add_argument("--force", action="store_true", help="overwrite existing outputs")
    p.set_defaults(
        func=command_io(
            run_targets, inputs=("primitives", ROBOT), outputs=("output", "embed"), positional=("primitives",)
        )
    )


_WRENCH = number_list(6, names="fx,fy,fz,tx,ty,tz in N and N m", words=("weight", "zero"))
"""``--wrench``: 'weight', 'zero' or 6 comma-separated finite numbers."""


def _wrench(value: str | list[float]) -> str | tuple[float, ...]:
    """The parsed ``--wrench`` (a word, or 6 numbers as a tuple), or a default word parsed the same way."""
    parsed = value if isinstance(value, list) else _WRENCH(value)
    return parsed if isinstance(parsed, str) else tuple(parsed)


_HUMAN_FORCE_SCALE = number(0, 1, low_open=True, words=("auto",))
"""``--human-force-scale``: 'auto' or a number in (0, 1]."""


def run_targets(args: argparse.Namespace) -> int:
    """``pbd targets``: targets of the sequence for the robot, printed and written (exit status)."""
    from pbd._io import check_output_path
    from pbd.primitives import PrimitiveSequence
    from pbd.robot import load_hand
    from pbd.robot.mug import is_glove_layout
    from pbd.targets.glove import GLOVE_FIXTURE, GLOVE_WRENCH, glove_targets
    from pbd.targets.mapping import make_targets
    from pbd.targets.params import TargetParams

    if not args.output and not args.embed:
        raise ConfigError("pbd targets: give -o/--output and/or --embed PATH (where to write the targets)")
    for out in (args.output, args.embed):
        if out:
            check_output_path(out, overwrite=args.force, inputs=[args.primitives])
    seq = PrimitiveSequence.load(args.primitives)
    hand = load_hand(args.robot)
    if seq.layout is not None and is_glove_layout(seq.layout):
        # the same targets as `pbd run` / `pbd execute` make for a glove demo (human forces scaled to the hand)
        glove = {"wrench": _wrench(args.wrench or GLOVE_WRENCH), "mu": args.mu, "force_scale": args.human_force_scale}
        targets = glove_targets(seq, hand, params=glove)
        _print_and_write(args, seq, targets, fixture=GLOVE_FIXTURE)
        return 0
    params = TargetParams(
        mu=args.mu,
        wrench=_wrench(args.wrench or "weight"),
        fixture=args.fixture,
        match=args.match,
        cone=args.cone,
        friction_margin=args.friction_margin,
        f_min=args.f_min,
        select=not args.no_select,
        check_posture=not args.no_posture,
        shared_contacts=args.shared_contacts,
        max_steps=args.max_steps,
        seed=args.seed,
    )
    targets = make_targets(seq, hand, params=params)
    _print_and_write(args, seq, targets, fixture=args.fixture)
    return 0


def _print_and_write(args: argparse.Namespace, seq: PrimitiveSequence, targets: ForceTargets, *, fixture: str) -> None:
    """Print the targets' table; write them (``-o``) and the sequence with them embedded (``--embed``)."""
    print(f"robot {targets.robot}, object {targets.object}, mu {targets.mu:g}, fixture {fixture}")
    print(f"{'id':>3} {'kind':<10} {'pads':<28} {'CFI target':<34} {'CFI achieved':<34} {'rel.err':>7}")
    for pid in targets.ids:
        t = targets.for_primitive(pid)
        pads = ",".join(s or "-" for s in t.sensors)
        fmt = " ".join(f"{v:5.2f}" for v in t.cfi_target)
        fma = " ".join(f"{v:5.2f}" for v in t.cfi_achieved)
        print(f"{pid:>3} {t.kind:<10} {pads:<28} {fmt:<34} {fma:<34} {t.cfi_rel_error:7.2%}")
    if args.output:
        targets.save(args.output, overwrite=args.force)
        print(f"wrote {args.output}")
    if args.embed:
        targets.embed(seq).save(args.embed, overwrite=args.force)
        print(f"wrote {args.embed}")
