r"""Force targets of a glove (tactile) demonstration that the robot hand can produce.

The tactile targets (:func:`pbd.targets.make_targets` -> :func:`pbd.targets.tactile.tactile_targets`)
turn a primitive's region intensities into the *human's* fingertip forces through the glove's
calibration: 10–70 N per fingertip for Faria's primitives on a mug. A robot finger with 0.7 N m
joints (Allegro) produces a few newtons. So the human's forces are scaled by one factor
:math:`s \le 1` per demonstration, the **human force scale**: the targets are computed from the
primitives with region means :math:`s\,\bar h_r` (the same activation *pattern*, every region's
force times :math:`s`), balanced as usual against the task wrench (default zero: the mug's
support carries its weight, :data:`GLOVE_WRENCH`), and the virtual glove
(:mod:`pbd.execution.virtual_glove`) divides the robot's contact forces by :math:`s` before
converting them to raw counts, so its readings are again on the human's scale and the classifier
fitted on the human's demo can label them.

:math:`s` ("auto") is the largest value in ``(0, 1]`` for which every active finger of every
primitive needs at most ``torque_share`` of its joint torque limit at the primitive's grasp
posture, statically: :math:`\max_i |(J_j^\top f_j + g(q))_i| / \tau_{\lim,i} \le` ``torque_share``
(bisection; the weight term does not scale, so the dependence on :math:`s` is affine per joint).
The controller keeps the rest of the limit for transients. :math:`s` is stored in every tactile
primitive's ``extra["human_force_scale"]`` and in ``ForceTargets.params["human_force_scale"]``.

The grasp postures are then refined on the mug (:func:`pbd.robot.mug_posture.clearance_posture`:
distal phalanges pointing into the wall, the other links clear of it at the grasp and pre-grasp
postures); ``extra["torque_usage"]`` is the static torque share at the refined postures (the
bisection uses the targets' own postures).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from pbd.errors import InfeasibleTargetError
from pbd.primitives import PrimitiveSequence
from pbd.sensing.layout import SensorLayout
from pbd.targets.contact_selection import object_pose
from pbd.targets.force_targets import ForceTargets
from pbd.targets.mapping import make_targets
from pbd.targets.params import GLOVE_PREGRASP_OFFSET, GLOVE_WRENCH, GloveTargetParams, TargetParams

if TYPE_CHECKING:
    from pbd.objects.cylinder import Cylinder
    from pbd.robot.hand_model import HandModel

__all__ = [
    "GLOVE_FIXTURE",
    "GLOVE_PREGRASP_OFFSET",
    "GLOVE_TIMING",
    "GLOVE_WRENCH",
    "HUMAN_FORCE_SCALE_KEY",
    "GloveTargetParams",
    "glove_fixture",
    "glove_params",
    "glove_targets",
    "glove_timing",
    "scaled_sequence",
    "torque_usage",
]

HUMAN_FORCE_SCALE_KEY = "human_force_scale"

GLOVE_FIXTURE = "free"
"""The mug is free on its support (:mod:`pbd.robot.mug`): what the grasp does not hold, falls back."""

GLOVE_TIMING: Mapping[str, float] = {"pregrasp_offset": GLOVE_PREGRASP_OFFSET, "contact": 0.15, "ramp": 0.20}
"""The glove path's transition timing, as overrides of the execution's defaults
(``pbd.execution.schedule.TransitionTiming`` fields: pre-grasp offset [m], contact and force-ramp
durations [s]). Keeps the short 0.15 s contact / 0.2 s ramp phases: the longer defaults are for the
hinged prism (see ``TransitionTiming.contact``); on the free mug they lower the round trip without
improving the force error (measurements: docs/glove_execution.md, "Why the glove path's transition
timing"). The pre-grasp offset is :data:`GLOVE_PREGRASP_OFFSET`, the one the posture refinement
keeps clear (:attr:`GloveTargetParams.pregrasp_offset`)."""


def scaled_sequence(sequence: PrimitiveSequence, scale: float) -> PrimitiveSequence:
    """A copy of ``sequence`` whose tactile primitives have region means × ``scale`` (levels kept)."""
    prims = []
    for p in sequence.primitives:
        if p.kind == "tactile" and p.region_means:
            p = dataclasses.replace(p, region_means={r: float(v) * scale for r, v in p.region_means.items()})
        prims.append(p)
    return dataclasses.replace(sequence, primitives=prims)


def torque_usage(targets: ForceTargets, hand: HandModel) -> float:
    """Largest share of a joint's torque limit the targets need statically (see module docstring)."""
    worst = 0.0
    lim = np.asarray(hand.torque_limit, dtype=np.float64)
    pos, rot = object_pose(hand)
    for pid in targets.ids:
        pt = targets.for_primitive(pid)
        if pt.posture is None or not np.any(pt.active):
            continue
        q = np.asarray(pt.posture, dtype=np.float64)
        pts = np.asarray(pt.points) @ rot.T + pos
        jac = hand.contact_jacobians(q, pts)  # (M, 3, n)
        f_hand = -(np.asarray(pt.forces) @ rot.T)  # force on the fingertip = - force on the object
        f_hand[~np.asarray(pt.active, dtype=bool)] = 0.0
        # torque that holds the tip against the object's reaction: tau = g - J^T f_on_tip
        tau = hand.gravity(q) - np.einsum("mkn,mk->n", jac, f_hand)
        worst = max(worst, float(np.max(np.abs(tau) / lim)))
    return worst


def _auto_scale(
    build: Callable[[float], ForceTargets], hand: HandModel, torque_share: float, iterations: int
) -> tuple[float, ForceTargets]:
    """The largest human force scale s <= 1 whose targets need at most ``torque_share`` (bisection)."""
    best = build(1.0)
    if torque_usage(best, hand) <= torque_share:
        return 1.0, best
    lo, hi, found = 0.0, 1.0, None
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        tg = build(mid)
        if torque_usage(tg, hand) <= torque_share:
            lo, found = mid, tg
        else:
            hi = mid
    if found is None:
        raise InfeasibleTargetError(
            f"robot {hand.name!r}: even a human force scale of {hi:.2g} needs more than "
            f"{torque_share:.0%} of the joint torque limits to hold the mug; give force_scale= "
            "explicitly, a lighter mug, or a larger torque_share"
        )
    return lo, found


def glove_targets(
    sequence: PrimitiveSequence,
    hand: HandModel,
    *,
    cylinder: Cylinder | None = None,
    params: GloveTargetParams | TargetParams | Mapping[str, Any] | None = None,
    **overrides: Any,
) -> ForceTargets:
    """Tactile force targets of ``sequence`` for ``hand``, scaled to what the hand can do.

    Parameters
    ----------
    sequence : PrimitiveSequence
        Tactile primitives (``region_means``), as fitted on the demo.
    hand : HandModel
        The robot.
    cylinder : pbd.objects.Cylinder, optional
        The mug (default :data:`pbd.robot.mug.MUG`).
    params : GloveTargetParams, TargetParams or mapping, optional
        The options (:class:`~pbd.targets.params.GloveTargetParams`: the human ``force_scale``
        ("auto" or a number, module docstring), the ``torque_share`` of "auto", its bisection
        ``iterations``, the posture refinement's ``clearance``, ``pregrasp_offset`` and
        ``pointing_weight``, and every option of :func:`pbd.targets.make_targets`, e.g. ``mu``,
        ``wrench``, ``f_min``); a mapping or a plain TargetParams overrides the glove's defaults
        (:meth:`GloveTargetParams.from_target_params`).
    **overrides
        Fields given one by one; they override ``params``.

    Returns
    -------
    ForceTargets
        ``params["human_force_scale"]`` = s, and each tactile primitive's
        ``extra["human_force_scale"]`` = s, ``extra["torque_usage"]``.
    """
    from pbd.robot.mug import MUG

    gp = GloveTargetParams.from_target_params(params)
    if overrides:
        gp = gp.replace(**overrides)
    cyl = cylinder if cylinder is not None else MUG.cylinder()
    # make_targets' own options; torque_share is the glove's ("auto"), its re-matching keeps its default
    options = TargetParams(**{k: v for k, v in gp.target_options().items() if k != "torque_share"})

    def build(s: float) -> ForceTargets:
        return make_targets(scaled_sequence(sequence, s), hand, params=options, cylinder=cyl)

    share = float(gp.torque_share if gp.torque_share is not None else 0.0)
    if gp.force_scale == "auto":
        scale, best = _auto_scale(build, hand, share, gp.iterations)
    else:
        scale = float(gp.force_scale)
        best = build(scale)
    if gp.clearance > 0 or gp.pointing_weight > 0:
        _refine_postures(best, hand, sequence.layout, gp.clearance, gp.pregrasp_offset, gp.pointing_weight)
    usage = torque_usage(best, hand)
    for pid in best.ids:
        pt = best.for_primitive(pid)
        if pt.kind == "tactile":
            pt.extra[HUMAN_FORCE_SCALE_KEY] = scale
            pt.extra["torque_usage"] = usage
    best.params = dict(best.params)
    best.params[HUMAN_FORCE_SCALE_KEY] = scale
    best.params["torque_share"] = share
    return best


def glove_params(targets_params: TargetParams | Mapping[str, Any] | None) -> dict[str, Any]:
    """Keyword arguments of :func:`glove_targets` from a pipeline's ``targets_params``.

    The options the caller set (checked against :class:`~pbd.targets.params.GloveTargetParams`,
    whose fields hold the glove's defaults); ``glove_targets(seq, hand, **glove_params(p))`` equals
    ``glove_targets(seq, hand, params=p)``.
    """
    return GloveTargetParams.overrides_of(targets_params)


def glove_fixture(fixture: str, pipeline_default: str) -> str:
    """The glove path's fixture: :data:`GLOVE_FIXTURE` unless the caller chose one other than the pipeline's default."""
    return GLOVE_FIXTURE if fixture == pipeline_default else fixture


def _refine_postures(
    targets: ForceTargets,
    hand: HandModel,
    layout: SensorLayout | None,
    clearance: float,
    pregrasp_offset: float,
    pointing_weight: float,
) -> None:
    """Replace the tactile primitives' postures by :func:`clearance_posture` refinements (in place)."""
    from pbd.robot.mug import is_glove_layout
    from pbd.robot.mug_posture import clearance_posture
    from pbd.robot.scene import build_scene
    from pbd.sensing import tekscan_grip_glove

    scene = build_scene(
        hand, layout if layout is not None and is_glove_layout(layout) else tekscan_grip_glove(), fixture="fixed"
    )
    pos, rot = object_pose(hand)
    for pid in targets.ids:
        pt = targets.for_primitive(pid)
        if pt.kind != "tactile" or pt.posture is None or not np.any(pt.active):
            continue
        normals_w = np.asarray(pt.normals) @ rot.T
        centres = np.asarray(pt.points) @ rot.T + pos - hand.tip_radius * normals_w
        q, err, dmin = clearance_posture(
            scene,
            pt.posture,
            centres,
            pt.active,
            clearance=clearance,
            pregrasp_offset=pregrasp_offset,
            normals=normals_w,
            pointing_weight=pointing_weight,
        )
        pt.extra["posture_ik_error_m"] = pt.extra.get("posture_error_m")
        pt.posture = q
        pt.extra["posture_error_m"] = err
        pt.extra["link_clearance_m"] = dmin if np.isfinite(dmin) else None


def glove_timing() -> dict[str, float]:
    """Transition timing of the glove path, as overrides of the execution's ``TransitionTiming`` (:data:`GLOVE_TIMING`).

    ``TransitionTiming(**glove_timing())`` (``pbd.execution.schedule``) is the timing the glove path executes with.
    """
    return dict(GLOVE_TIMING)
