"""Force targets: primitives -> per-fingertip contact forces for one robot and object.

* :class:`TargetParams` — the options of :func:`make_targets` (validated, one default each);
  :class:`GloveTargetParams` those of the glove path (:mod:`pbd.targets.glove`).
* :func:`match_cfi` — forces at M robot contacts whose contact force index reproduces target
  second moments (Matsuo 2009's CFI), under G f = w, friction cones and normal-force bounds
  (:func:`build_cfi_match` builds a :class:`CfiMatchProblem`, :func:`solve_cfi_match` solves it).
* :func:`select_contacts` — which pad each fingertip presses, chosen so the CFI is reachable.
* :func:`tactile_targets` — tactile (glove) primitives -> normal forces at the active fingertips.
* :func:`make_targets` — a whole :class:`pbd.primitives.PrimitiveSequence` -> :class:`ForceTargets`
  (JSON ``pbd.targets/1``, also embedded in the sequence).

A package rather than one module: one concept per file (options, matching, contact selection,
tactile mapping, the targets file, make_targets, the glove path, the demo's set-up, the CLI).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from pbd.targets.cfi_matching import (
        CfiMatch,
        CfiMatchProblem,
        build_cfi_match,
        cfi_from_moments,
        cfi_relative_error,
        contact_cfi,
        match_cfi,
        solve_cfi_match,
        target_moments,
    )
    from pbd.targets.contact_selection import (
        ContactSet,
        Selection,
        default_contact_set,
        joint_torques,
        object_pose,
        pad_neighbours,
        robot_reachability,
        select_contacts,
    )
    from pbd.targets.force_targets import TARGETS_SCHEMA, ForceTargets, PrimitiveTargets, weight_wrench
    from pbd.targets.mapping import make_targets, task_wrench
    from pbd.targets.params import GloveTargetParams, TargetParams
    from pbd.targets.tactile import Cylinder, tactile_targets

__all__ = [
    "TARGETS_SCHEMA",
    "CfiMatch",
    "CfiMatchProblem",
    "ContactSet",
    "Cylinder",
    "ForceTargets",
    "GloveTargetParams",
    "PrimitiveTargets",
    "Selection",
    "TargetParams",
    "build_cfi_match",
    "cfi_from_moments",
    "cfi_relative_error",
    "contact_cfi",
    "default_contact_set",
    "joint_torques",
    "make_targets",
    "match_cfi",
    "object_pose",
    "pad_neighbours",
    "robot_reachability",
    "select_contacts",
    "solve_cfi_match",
    "tactile_targets",
    "target_moments",
    "task_wrench",
    "weight_wrench",
]

_WHERE = {
    "CfiMatch": "pbd.targets.cfi_matching",
    "CfiMatchProblem": "pbd.targets.cfi_matching",
    "ContactSet": "pbd.targets.contact_selection",
    "Cylinder": "pbd.targets.tactile",
    "ForceTargets": "pbd.targets.force_targets",
    "GloveTargetParams": "pbd.targets.params",
    "PrimitiveTargets": "pbd.targets.force_targets",
    "Selection": "pbd.targets.contact_selection",
    "TARGETS_SCHEMA": "pbd.targets.force_targets",
    "TargetParams": "pbd.targets.params",
    "build_cfi_match": "pbd.targets.cfi_matching",
    "cfi_from_moments": "pbd.targets.cfi_matching",
    "cfi_relative_error": "pbd.targets.cfi_matching",
    "contact_cfi": "pbd.targets.cfi_matching",
    "default_contact_set": "pbd.targets.contact_selection",
    "joint_torques": "pbd.targets.contact_selection",
    "make_targets": "pbd.targets.mapping",
    "match_cfi": "pbd.targets.cfi_matching",
    "object_pose": "pbd.targets.contact_selection",
    "pad_neighbours": "pbd.targets.contact_selection",
    "robot_reachability": "pbd.targets.contact_selection",
    "select_contacts": "pbd.targets.contact_selection",
    "solve_cfi_match": "pbd.targets.cfi_matching",
    "tactile_targets": "pbd.targets.tactile",
    "target_moments": "pbd.targets.cfi_matching",
    "task_wrench": "pbd.targets.mapping",
    "weight_wrench": "pbd.targets.force_targets",
}
"""Module of each public name (resolved on first use: ``pbd targets --help`` does not load SciPy)."""


def __getattr__(name: str) -> Any:
    """The public name ``name`` from its module (imported on first use)."""
    if name in _WHERE:
        import importlib

        return getattr(importlib.import_module(_WHERE[name]), name)
    raise AttributeError(f"module 'pbd.targets' has no attribute {name!r}")
