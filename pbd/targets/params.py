"""Parameters of the force-target mapping (:func:`pbd.targets.make_targets`); one default per parameter.

:class:`TargetParams` holds the tuning options of :func:`~pbd.targets.make_targets` (the data
arguments — sequence, hand, layout, starting contacts, cylinder — stay arguments).
:class:`GloveTargetParams` extends it with the options of the glove path
(:func:`pbd.targets.glove.glove_targets`) and its own defaults for the held mug (balanced forces,
one human force scale for the whole demonstration instead of ``fit_to_hand``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar, Literal

import numpy as np

from pbd.errors import ConfigError, shorten, unknown_choice
from pbd.params import Params, check_number

__all__ = [
    "CONE_MODES",
    "FIXTURE_FREE_COMPONENTS",
    "GLOVE_PREGRASP_OFFSET",
    "GLOVE_WRENCH",
    "MATCH_MODES",
    "REGION_FORCES",
    "WRENCH_WORDS",
    "ConeMode",
    "GloveTargetParams",
    "MatchMode",
    "TargetParams",
]

MatchMode = Literal["moments", "singular_values"]
ConeMode = Literal["exact", "inner"]
MATCH_MODES: tuple[str, ...] = ("moments", "singular_values")
"""CFI distances of :func:`pbd.targets.match_cfi` (see :mod:`pbd.targets.cfi_matching`)."""
CONE_MODES: tuple[str, ...] = ("exact", "inner")
"""Friction cones of the targets: the Coulomb cone or the one inscribed in the controller's pyramid."""
REGION_FORCES: tuple[str, ...] = ("mean", "total")
"""Ways to turn a glove region's mean reading into a force (:func:`pbd.targets.tactile.region_gains`)."""
WRENCH_WORDS: tuple[str, ...] = ("weight", "zero")
"""Named task wrenches (:func:`pbd.targets.task_wrench`); otherwise 6 numbers [N, N m]."""

FIXTURE_FREE_COMPONENTS: dict[str, tuple[int, ...]] = {
    "free": (),
    "hinge": (0, 1, 2, 3, 4),
    "fixed": (0, 1, 2, 3, 4, 5),
}
"""Wrench components (object frame; 0-2 force, 3-5 torque) the scene's object fixture reacts, so the
contacts need not apply them (``pbd.robot.build_scene`` fixtures): a free object must be held
(all six), a hinge about the prism axis z leaves only the torque about z to the fingers (the
screw's axis: the forces must not spin it), a welded object reacts everything."""

GLOVE_WRENCH = "zero"
"""Default task wrench of the glove targets: balanced forces, the support carries the mug's weight
(the mug is grasped where it stands). "weight" makes the grasp hold the mug off its support: at a
human force scale of ~0.1-0.2 the weight then dominates the fingertip forces and distorts the
primitive's pattern (docs/glove_execution.md gives the figures)."""
GLOVE_PREGRASP_OFFSET = 0.008
"""[m] Pre-grasp offset of the glove path's transitions (the executor's default is 15 mm): on the
mug the fingers' middle and proximal phalanges come within a few millimetres of the wall when the
tips back off 15 mm from a grasp posture that points the distal phalanges into the wall
(measured with ``mj_geomDistance``), and the reorientation demo releases and regrasps in 0.5 s."""


@dataclass(frozen=True)
class TargetParams(Params):
    """Tuning options of :func:`pbd.targets.make_targets`, validated on construction.

    Attributes
    ----------
    mu : float
        Friction coefficient of the fingertip-object contacts (> 0).
    wrench : "weight", "zero" or (6,) tuple [N, N m]
        Net wrench the contacts apply, object frame: ``"weight"`` holds the object (mass from the
        layout's ``object``) at the robot config's object pose; ``"zero"``: balanced forces.
    fixture : {"hinge", "free", "fixed"}
        How the execution scene holds the object (:data:`FIXTURE_FREE_COMPONENTS`): only the
        components the fixture does not react are imposed (``G f = w`` on those rows).
    match : {"singular_values", "moments"}
        CFI distance (see :mod:`pbd.targets.cfi_matching`).
    cone : {"inner", "exact"}
        Friction cone of the targets.
    facets : int
        Sides of the controller's friction pyramid (>= 3).
    friction_margin : float
        Share of the friction cone the targets may use (0 < x <= 1; 0.8: a 20 % margin against slip
        while the controller tracks them).
    f_min, f_max : float [N]
        Normal-force bounds of active fingertips (0 <= f_min < f_max; f_max may be inf). f_min 1 N:
        in simulation, fingertips commanded below ~1 N lose contact and track worst.
    select : bool
        Search pad assignments (:func:`pbd.targets.select_contacts`); False: the starting contacts.
    max_steps : int
        Pad moves a fingertip may make from its default (>= 0).
    tolerance : float
        The contact search stops below this score (>= 0).
    n_starts : int
        Starts of the final matching (>= 1).
    search_starts : int
        Starts per assignment scored during the search (>= 1).
    tangential_weight, normal_weight : float
        ρ and β of :func:`pbd.targets.match_cfi` (>= 0).
    check_posture : bool
        Verify reachability with :func:`pbd.robot.grasp_posture.grasp_posture` and store postures.
    min_active : int or None
        Contact selection may lift fingertips while at least this many (>= 1) stay on the object;
        None: all fingertips press.
    shared_contacts : bool
        One contact set for all contact primitives (no regrasp between primitives).
    torque_share : float or None
        Contact targets whose static joint torques exceed this share (0 < x <= 1) of the torque
        limits are matched again with those limits as constraints; None: no check.
    torque_aware : bool or None
        Contact selection scores each assignment within those joint torque limits; None: the robot
        config's ``[grasp] torque_aware_selection`` (false when absent).
    region_force : {"total", "mean"}
        Tactile: region intensity -> force (:func:`pbd.targets.tactile.region_gains`).
    fit_to_hand : float or None
        Tactile: scale the glove's forces by one factor so that every primitive's pattern needs at
        most this share (0 < x <= 1) of the joint torque limits; None: keep them.
    seed : int
        Seed of the random starts (>= 0).
    solver : str
        QP solver (qpsolvers name).
    """

    what: ClassVar[str] = "target parameter"

    mu: float = 0.8
    wrench: str | tuple[float, ...] = "weight"
    fixture: str = "hinge"
    match: MatchMode = "singular_values"
    cone: ConeMode = "inner"
    facets: int = 8
    friction_margin: float = 0.8
    f_min: float = 1.0
    f_max: float = math.inf
    select: bool = True
    max_steps: int = 3
    tolerance: float = 0.02
    n_starts: int = 12
    search_starts: int = 3
    tangential_weight: float = 1e-3
    normal_weight: float = 1.0
    check_posture: bool = True
    min_active: int | None = 3
    shared_contacts: bool = False
    torque_share: float | None = 0.9
    torque_aware: bool | None = None
    region_force: str = "total"
    fit_to_hand: float | None = 0.8
    seed: int = 0
    solver: str = "daqp"

    def __post_init__(self) -> None:
        """Validate every field (:class:`~pbd.errors.ConfigError` naming the field and value)."""
        name = type(self).__name__
        check_number(self, "mu", low=0.0, low_open=True)
        object.__setattr__(self, "wrench", _wrench_value(self.wrench, f"{name}.wrench"))
        for field_name, valid in (
            ("fixture", tuple(FIXTURE_FREE_COMPONENTS)),
            ("match", MATCH_MODES),
            ("cone", CONE_MODES),
            ("region_force", REGION_FORCES),
        ):
            if getattr(self, field_name) not in valid:
                raise ConfigError(unknown_choice(field_name, getattr(self, field_name), valid, where=name))
        check_number(self, "facets", low=3, integer=True)
        check_number(self, "friction_margin", low=0.0, low_open=True, high=1.0)
        check_number(self, "f_min", low=0.0)
        check_number(self, "f_max", low=0.0, low_open=True, allow_inf=True)
        if not self.f_min < self.f_max:
            raise ConfigError(f"{name}: f_min ({self.f_min:g} N) must be below f_max ({self.f_max:g} N)")
        for flag in ("select", "check_posture", "shared_contacts"):
            _check_flag(self, flag)
        if self.torque_aware is not None:
            _check_flag(self, "torque_aware")
        check_number(self, "max_steps", low=0, integer=True)
        check_number(self, "tolerance", low=0.0)
        check_number(self, "n_starts", low=1, integer=True)
        check_number(self, "search_starts", low=1, integer=True)
        check_number(self, "tangential_weight", low=0.0)
        check_number(self, "normal_weight", low=0.0)
        if self.min_active is not None:
            check_number(self, "min_active", low=1, integer=True)
        for share in ("torque_share", "fit_to_hand"):
            if getattr(self, share) is not None:
                check_number(self, share, low=0.0, low_open=True, high=1.0)
        check_number(self, "seed", low=0, integer=True)
        if not isinstance(self.solver, str) or not self.solver:
            raise ConfigError(f"{name}.solver must be a QP solver name, got {shorten(self.solver)}")

    @property
    def free_components(self) -> tuple[int, ...]:
        """Wrench components the fixture reacts (:data:`FIXTURE_FREE_COMPONENTS`)."""
        return FIXTURE_FREE_COMPONENTS[self.fixture]

    def match_options(self) -> dict[str, Any]:
        """Keyword arguments of :func:`pbd.targets.match_cfi` these parameters set (besides mu and the data)."""
        return dict(
            match=self.match,
            cone=self.cone,
            facets=self.facets,
            friction_margin=self.friction_margin,
            f_min=self.f_min,
            f_max=self.f_max,
            n_starts=self.n_starts,
            tangential_weight=self.tangential_weight,
            normal_weight=self.normal_weight,
            seed=self.seed,
            solver=self.solver,
            free=self.free_components,
        )

    def record(self, *, torque_aware: bool, tactile_force_scale: float | None) -> dict[str, Any]:
        """The ``ForceTargets.params`` entry (JSON-ready; ``mu`` is a field of the targets themselves).

        ``torque_aware`` is the resolved choice (the robot config's when the field is None),
        ``tactile_force_scale`` the one factor on the glove's forces (None without tactile primitives).
        """
        out: dict[str, Any] = {}
        for key in TargetParams.field_names():
            if key == "mu":
                continue
            value = getattr(self, key)
            if key == "wrench":
                value = value if isinstance(value, str) else list(value)
            elif key == "f_max":
                value = None if not math.isfinite(value) else value
            elif key == "torque_aware":
                value = torque_aware
            out[key] = value
            if key == "fit_to_hand":
                out["tactile_force_scale"] = tactile_force_scale
        return out

    def target_options(self) -> dict[str, Any]:
        """The fields of :class:`TargetParams` alone (a subclass's own fields left out)."""
        return {key: getattr(self, key) for key in TargetParams.field_names()}


@dataclass(frozen=True)
class GloveTargetParams(TargetParams):
    """Options of the glove path (:func:`pbd.targets.glove.glove_targets`).

    :class:`TargetParams` with the held mug's defaults, and the human force scale.

    Attributes
    ----------
    wrench : "weight", "zero" or (6,)
        Default :data:`GLOVE_WRENCH` ("zero": the mug's support carries its weight).
    fit_to_hand : float or None
        Default None: :attr:`force_scale` scales the whole demonstration instead (the primitives
        keep their relative intensities, which the classifier needs to tell e.g. P1 from P5).
    force_scale : float or "auto"
        Human force scale ``s`` in (0, 1000] or "auto" (largest ``s`` <= 1 within ``torque_share``).
    torque_share : float
        With "auto": largest static share (0 < x <= 1) of a joint's torque limit the targets may need.
    iterations : int
        Bisection steps of "auto" (>= 1).
    clearance : float [m]
        Refine the grasp postures so the fingers' other links keep this distance from the mug
        (>= 0; 0 keeps the fingertip-IK postures).
    pregrasp_offset : float [m]
        The clearance also holds at the pre-grasp posture, tips this far off the mug (>= 0; the
        execution's transition pre-grasp offset on the glove path, :data:`GLOVE_PREGRASP_OFFSET`).
    pointing_weight : float
        Weight of pointing the distal phalanges into the mug wall in the refinement (>= 0).
    """

    wrench: str | tuple[float, ...] = GLOVE_WRENCH
    torque_share: float | None = 0.5
    fit_to_hand: float | None = None
    force_scale: float | str = "auto"
    iterations: int = 14
    clearance: float = 0.003
    pregrasp_offset: float = GLOVE_PREGRASP_OFFSET
    pointing_weight: float = 1.0

    def __post_init__(self) -> None:
        """Validate every field (:class:`~pbd.errors.ConfigError` naming the field and value)."""
        super().__post_init__()
        if self.torque_share is None:
            raise ConfigError("GloveTargetParams.torque_share must be > 0 and <= 1, got None")
        if self.force_scale != "auto":
            if isinstance(self.force_scale, str):
                raise ConfigError(
                    f"GloveTargetParams.force_scale must be 'auto' or a number, got {shorten(self.force_scale)}"
                )
            check_number(self, "force_scale", low=0.0, low_open=True, high=1.0e3)
        check_number(self, "iterations", low=1, integer=True)
        for key in ("clearance", "pregrasp_offset", "pointing_weight"):
            check_number(self, key, low=0.0)

    @classmethod
    def overrides_of(cls, params: TargetParams | Mapping[str, Any] | None) -> dict[str, Any]:
        """The options ``params`` sets for the glove path (keyword arguments; the rest keep the glove's defaults).

        A mapping's keys (checked: an unknown key or a bad value is a :class:`~pbd.errors.ConfigError`);
        every field of a :class:`GloveTargetParams`; the fields a plain :class:`TargetParams` sets
        differently from its own defaults (those are the prism's, not the glove's).
        """
        if params is None:
            return {}
        if isinstance(params, GloveTargetParams):
            return params.as_dict()
        if isinstance(params, TargetParams):
            base = TargetParams()
            return {k: v for k, v in params.target_options().items() if v != getattr(base, k)}
        cls.from_mapping(params, where="glove target parameters")
        return dict(params)

    @classmethod
    def from_target_params(cls, params: TargetParams | Mapping[str, Any] | None) -> GloveTargetParams:
        """The glove's parameters from what a caller gave for the targets (:meth:`overrides_of`)."""
        if isinstance(params, GloveTargetParams):
            return params
        return cls(**cls.overrides_of(params))


def _wrench_value(value: Any, label: str) -> str | tuple[float, ...]:
    """``"weight"``, ``"zero"`` or 6 finite numbers (a tuple), else a ConfigError naming ``label``."""
    if isinstance(value, str):
        if value not in WRENCH_WORDS:
            raise ConfigError(f"{label} must be 'weight', 'zero' or 6 numbers, got {shorten(value)}")
        return value
    try:
        w = np.asarray(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        w = np.zeros(0)
    if w.shape != (6,) or not np.all(np.isfinite(w)):
        raise ConfigError(f"{label} must be 6 finite numbers (force [N], torque [N m]), got {shorten(value)}")
    return tuple(float(x) for x in w)


def _check_flag(owner: Params, name: str) -> None:
    """Field ``name`` of ``owner`` must be a bool."""
    value = getattr(owner, name)
    if not isinstance(value, bool | np.bool_):
        raise ConfigError(f"{type(owner).__name__}.{name} must be true or false, got {shorten(value)}")
    object.__setattr__(owner, name, bool(value))
