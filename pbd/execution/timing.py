"""Nominal durations of the transition phases and the pre-grasp geometry (:class:`TransitionTiming`)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

from pbd.params import Params, check_number

__all__ = ["TransitionTiming"]


@dataclass(frozen=True)
class TransitionTiming(Params):
    """Nominal phase durations [s] (before ``time_scale``) and the pre-grasp offset [m].

    Every field is a finite number >= 0 (a :class:`~pbd.errors.ConfigError` names the field
    otherwise). A mapping of the same keys (a file, a sweep, the glove path's timing) becomes one
    with :meth:`TransitionTiming.from_mapping`.

    Attributes
    ----------
    approach : float
        Approach duration [s]: from the current posture to the pre-grasp posture; also the
        duration of an ``open`` phase.
    contact : float
        Contact-phase duration [s]; long enough that the first force ramp does not swing the
        hinged prism out of reach of the ring finger's torque (measurements: docs/execution.md,
        "Transition timing: ``contact`` and ``ramp``").
    ramp : float
        Force-ramp duration [s]; a shorter ramp kicks the hinged prism even after a full contact
        phase (measurements: docs/execution.md, "Transition timing: ``contact`` and ``ramp``").
    retract : float
        Retract duration [s]: from the grasp back to the pre-grasp posture.
    pregrasp_offset : float
        How far [m] the pre-grasp posture backs the tips off along the contact normals.
    squeeze : float
        The ``contact`` phase aims the tip centres this far [m] past the surface, so the posture
        term alone makes contact before the force ramp starts; larger preloads push the tips across
        the surface before the force ramp (measurements: docs/execution.md, "Pre-grasp squeeze:
        ``squeeze``").
    min_open : float
        A release opens the hand fully only if the no-contact segment is long enough to also stay
        open this long [s]; otherwise the hand waits at the pre-grasp posture.
    """

    what: ClassVar[str] = "transition timing parameter"

    approach: float = 0.30
    contact: float = 0.40
    ramp: float = 0.40
    retract: float = 0.20
    pregrasp_offset: float = 0.015
    squeeze: float = 0.0005
    min_open: float = 0.5

    @classmethod
    def of(cls, timing: TransitionTiming | Mapping[str, Any] | None, *, where: str = "timing") -> TransitionTiming:
        """``timing`` itself, or one from a mapping of its fields (None: the defaults)."""
        return timing if isinstance(timing, TransitionTiming) else cls.from_mapping(timing, where=where)

    def __post_init__(self) -> None:
        """Validate every field (:class:`~pbd.errors.ConfigError` naming the field and value)."""
        for name in self.field_names():
            check_number(self, name, low=0.0)
