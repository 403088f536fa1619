"""Grasps on the instrumented prism: which pads a hand presses, and with which force pattern.

A :class:`Contact` is one patch of the hand (a fingertip, a phalanx, part of the palm) pressing
a side face of the prism with a nominal normal force, at a height ``z`` along the prism axis and
a ``lateral`` offset across the face from the pad column. A :class:`Grasp` is a set of contacts
whose faces are given *relative* to a base face, so the same grasp placed elsewhere on the prism
is ``grasp.rotated(k)`` (the regrasps of Matsuo's screw task, which touch different faces).

Pad loading (:func:`footprint`): a soft contact over thin raised pads sends its load through the
pads it covers. Pad j of the contact's face gets the weight
``w_j = exp(-((z - z_j)^2 + lateral^2) / (2 s^2))`` with ``s^2 = spread^2 + a_pad^2``
(``spread``: std of the contact patch [m], ``a_pad``: pad radius 4.75 mm); the contact's force
is shared as ``F w_j / max(1, sum_j w_j)``: a large patch (palm) spreads over several pads and
is measured in full, a fingertip between two pads (sum w < 1) loses the uncovered part of its
force to the bare face, as on the real device.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pbd.errors import LayoutError
from pbd.sensing.layout import SensorLayout

__all__ = [
    "PAD_RADIUS",
    "Contact",
    "Grasp",
    "face_of_pads",
    "footprint",
    "footprints",
    "grasp_surface",
    "is_reference_prism",
    "synth_layout",
]

PAD_RADIUS = 0.00475
"""FlexiForce sensing disc radius [m] (9.5 mm diameter)."""


@dataclass(frozen=True)
class Contact:
    """One patch of the hand pressing one side face.

    Attributes
    ----------
    digit : str
        What touches: "thumb_tip", "index_tip", "palm_thenar", ... (free text, kept in meta).
    face : int
        Face index 0..5, relative to the grasp's base face.
    z : float
        Height of the patch centre along the prism axis [m] (torque origin at 0).
    force : float
        Nominal normal force [N] (the grasp's force pattern, scaled over time by the task).
    lateral : float
        Offset across the face from the pad column [m].
    spread : float
        Standard deviation of the contact patch [m] (fingertip ~5 mm, palm ~12 mm).
    """

    digit: str
    face: int
    z: float
    force: float
    lateral: float = 0.0
    spread: float = 0.005


@dataclass(frozen=True)
class Grasp:
    """A named set of contacts (faces relative to ``base_face``)."""

    name: str
    contacts: tuple[Contact, ...]
    base_face: int = 0

    def rotated(self, k: int) -> Grasp:
        """The same grasp turned by ``k`` faces (k × 60° about the prism axis)."""
        return replace(self, base_face=(self.base_face + k) % 6)

    def shifted(self, dz: float) -> Grasp:
        """The same grasp moved by ``dz`` [m] along the prism axis."""
        return replace(self, contacts=tuple(replace(c, z=c.z + dz) for c in self.contacts))

    def scaled(self, factor: float) -> Grasp:
        """All nominal forces multiplied by ``factor``."""
        return replace(self, contacts=tuple(replace(c, force=c.force * factor) for c in self.contacts))

    def faces(self) -> tuple[int, ...]:
        """Absolute faces (0..5) of the contacts, in contact order."""
        return tuple((self.base_face + c.face) % 6 for c in self.contacts)

    def touched(self, layout: SensorLayout) -> list[Any]:
        """Sorted faces the contacts touch on ``layout``'s object.

        Indices 0..5 on the reference prism, the object's face names otherwise
        (:class:`pbd.synth.surface.GraspSurface`).
        """
        if is_reference_prism(layout):
            return sorted(set(self.faces()))
        return grasp_surface(layout).faces(self.contacts, self.base_face)

    def footprints(self, layout: SensorLayout) -> NDArray[np.float64]:
        """(C, N) pad forces [N] of each contact at its nominal force (any layout: its object's surface)."""
        if not is_reference_prism(layout):
            return grasp_surface(layout).footprints(self.contacts, self.base_face)
        return footprints(layout, self.contacts, self.base_face)

    def pad_forces(self, layout: SensorLayout) -> NDArray[np.float64]:
        """(N,) true normal force on each pad [N] when the grasp is held at its nominal forces."""
        return self.footprints(layout).sum(axis=0)


_SURFACES: dict[int, tuple[SensorLayout, Any]] = {}


def is_reference_prism(layout: SensorLayout) -> bool:
    """Tell whether ``layout`` is Matsuo's device (object kind "hexagonal_prism", regions face0..face5)."""
    obj = layout.object or {}
    return obj.get("kind") == "hexagonal_prism" and all(
        r is not None and r.startswith("face") and r[4:].isdigit() and int(r[4:]) < 6 for r in layout.regions
    )


def grasp_surface(layout: SensorLayout) -> Any:
    """The :class:`pbd.synth.surface.GraspSurface` of ``layout`` (built once per layout object)."""
    from pbd.synth.surface import GraspSurface

    hit = _SURFACES.get(id(layout))
    if hit is None or hit[0] is not layout:
        if len(_SURFACES) > 16:
            _SURFACES.clear()
        hit = (layout, GraspSurface.of(layout))
        _SURFACES[id(layout)] = hit
    return hit[1]


def synth_layout(layout: SensorLayout | None, rate: float | None, task: str) -> tuple[SensorLayout, float]:
    """The layout and rate [Hz] of a synthetic prism-task demo.

    Matsuo's device at 33 Hz by default; a user's object-mounted layout (its object found now,
    so a bad layout fails before synthesis).
    """
    import math

    from pbd.errors import ConfigError
    from pbd.objects import sensor_mount
    from pbd.sensing.prism import PRISM_RATE_HZ, matsuo_prism

    if layout is None:
        layout = matsuo_prism()
    elif sensor_mount(layout) != "object":
        raise ConfigError(
            f"synth task {task!r}: layout {layout.name!r} has its sensors on the hand (a glove); the {task} task "
            "needs sensors on the object (a glove demo is `pbd synth mug_reorientation|mug_displacement`)"
        )
    elif not is_reference_prism(layout):
        grasp_surface(layout)
    if rate is None:
        rate = float((layout.object or {}).get("rate_hz", PRISM_RATE_HZ))
    if not (isinstance(rate, int | float) and math.isfinite(rate) and 1.0 <= rate <= 10000.0):
        raise ConfigError(f"synth task {task!r}: rate must be in [1, 10000] Hz, got {rate!r}")
    return layout, float(rate)


def face_of_pads(layout: SensorLayout) -> NDArray[np.int64]:
    """(N,) face index of each pad from the layout regions "face0".."face5"."""
    faces = np.empty(layout.n_sensors, dtype=np.int64)
    for i, region in enumerate(layout.regions):
        if region is None or not region.startswith("face") or not region[4:].isdigit():
            raise LayoutError(
                f"layout {layout.name!r}, sensor {layout.names[i]!r}: region {region!r} is not a prism face "
                "(expected 'face0'..'face5', as in pbd.sensing.matsuo_prism())"
            )
        faces[i] = int(region[4:])
    return faces


def footprint(
    layout: SensorLayout, face: int, z: float, lateral: float = 0.0, spread: float = 0.005
) -> NDArray[np.float64]:
    """(N,) share of a unit normal force at (face, z, lateral) carried by each pad (sum <= 1)."""
    pad_face = face_of_pads(layout)
    on_face = pad_face == face % 6
    zj = layout.positions[:, 2]
    s2 = spread**2 + PAD_RADIUS**2
    w = np.where(on_face, np.exp(-((z - zj) ** 2 + lateral**2) / (2.0 * s2)), 0.0)
    return w / max(1.0, float(w.sum()))


def footprints(layout: SensorLayout, contacts: Iterable[Contact], base_face: int = 0) -> NDArray[np.float64]:
    """(C, N) pad forces [N] of each contact at its nominal force, faces offset by ``base_face``."""
    rows = [c.force * footprint(layout, base_face + c.face, c.z, c.lateral, c.spread) for c in contacts]
    if not rows:
        return np.zeros((0, layout.n_sensors))
    return np.stack(rows)
