"""What a demo says about its set-up: where its sensors were and which object the hand held.

One pipeline path serves object-mounted sensors (Matsuo's prism, any instrumented object) and
hand-mounted ones (a tactile glove): :class:`DemoSetup` carries the difference,

* ``mount``: ``"object"`` or ``"hand"`` (:func:`pbd.objects.sensor_mount`: the layout's
  ``object.mount``, else recognised from the object kind or the sensors' hand-region names);
* ``held``: the object's name; ``shape``: the instrumented object (object mount, its ``object``
  entry or inferred from the pads) or the held mug's body (hand mount, ``--object``, default the
  layout's ``object.held``, else "mug");

and maps it to the three choices the pipeline makes: the targets (CFI targets on the instrumented
object; the glove's region forces on the held object, :mod:`pbd.targets.glove`), the default
fixture (the demo's hinge for an instrumented object; free on its support for a held mug) and
the execution's transition timing.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from pbd.errors import ConfigError
from pbd.objects import ObjectShape, held_object_name, object_of_layout, sensor_mount
from pbd.primitives import PrimitiveSequence
from pbd.sensing.layout import SensorLayout
from pbd.targets.force_targets import ForceTargets
from pbd.targets.params import TargetParams

if TYPE_CHECKING:
    from pbd.robot.hand_model import HandModel

__all__ = ["DemoSetup"]


@dataclass(frozen=True)
class DemoSetup:
    """Where the sensors are and what was held (see the module docstring)."""

    mount: str
    held: str
    shape: ObjectShape | None = None

    @classmethod
    def of(cls, layout: SensorLayout, held: str | None = None) -> DemoSetup:
        """From a demo's layout; ``held`` names the object a glove held (None: the layout's, else "mug")."""
        mount = sensor_mount(layout)
        if mount == "hand":
            name = held_object_name(layout, held)
            from pbd.objects.mug import HELD_OBJECTS, MugGeometry

            obj = layout.object or {}
            mug = MugGeometry.from_object(obj) if held is None and obj.get("kind") in ("mug", "cylinder") else None
            return cls("hand", name, (mug or HELD_OBJECTS[name]).cylinder())
        if held is not None:
            raise ConfigError(
                f"--object {held!r}: the sensors of layout {layout.name!r} are on the object itself; "
                "--object names what a glove (hand-mounted sensors) held"
            )
        obj = layout.object or {}
        shape = None if obj.get("kind") == "hexagonal_prism" else object_of_layout(layout)
        return cls("object", str(obj.get("kind") or (shape.kind if shape is not None else "object")), shape)

    @property
    def hand_mounted(self) -> bool:
        """The sensors are on the hand (a glove), not on the object."""
        return self.mount == "hand"

    def fixture(self, fixture: str, pipeline_default: str) -> str:
        """The object's fixture: a held mug stands free on its support unless the caller chose another."""
        if self.hand_mounted:
            from pbd.targets.glove import glove_fixture

            return glove_fixture(fixture, pipeline_default)
        return fixture

    def make_targets(
        self,
        sequence: PrimitiveSequence,
        hand: HandModel,
        *,
        fixture: str,
        params: TargetParams | Mapping[str, Any] | None = None,
    ) -> ForceTargets:
        """Force targets of ``sequence`` for ``hand``.

        Parameters
        ----------
        sequence : PrimitiveSequence
            The demo's primitives.
        hand : HandModel
            The robot.
        fixture : str
            How the scene holds the object: the targets leave it what it reacts (the hinge:
            everything but the axial torque). A mapping's ``"fixture"`` key wins over it (as
            before); a :class:`~pbd.targets.params.TargetParams` is made for this fixture.
        params : TargetParams or mapping, optional
            Target options (:func:`pbd.targets.make_targets`); on a glove demo they override the
            glove's defaults (:func:`pbd.targets.glove.glove_targets`).
        """
        if self.hand_mounted:  # the glove's region forces on the robot's force scale, on the held object
            from pbd.targets.glove import glove_targets

            return glove_targets(sequence, hand, params=params)
        from pbd.targets.mapping import make_targets

        if isinstance(params, TargetParams):
            return make_targets(sequence, hand, params=params.replace(fixture=fixture))
        return make_targets(sequence, hand, params={"fixture": fixture, **(params or {})})

    def timing(self) -> dict[str, float] | None:
        """Transition timing of the execution, as overrides of ``TransitionTiming``'s defaults (None: the executor's).

        Hand-mounted sensors: :data:`pbd.targets.glove.GLOVE_TIMING`.
        """
        if self.hand_mounted:
            from pbd.targets.glove import glove_timing

            return glove_timing()
        return None

    def scene_shape(self) -> ObjectShape | None:
        """The shape the scene builds the object-mounted replica from (None: from the layout / the mug)."""
        return None if self.hand_mounted else self.shape

    def describe(self) -> dict[str, Any]:
        """JSON-ready summary for the report's inputs."""
        d: dict[str, Any] = {"sensors_on": self.mount, "object": self.held}
        if self.shape is not None:
            d["object_shape"] = self.shape.describe()
        return d
