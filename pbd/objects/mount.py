"""Where the sensors of a layout are: on the manipulated object, or on the hand (a glove).

:func:`sensor_mount` decides, in order:

1. the layout's ``object`` says so: ``"mount": "hand"`` or ``"object"``;
2. ``object.kind = "tactile_glove"`` (our glove model's tag) -> hand;
3. the region names: every sensor has a region and at least half of the distinct names are hand
   regions of the vocabulary (:mod:`pbd.sensing.regions`) -> hand, and then every name must be one
   (:func:`pbd.sensing.regions.check_hand_regions` lists the vocabulary otherwise); a glove's
   ``object`` entry of kind "mug"/"cylinder" then describes the held mug;
4. else object (an ``object`` entry describes the instrumented object, or it is inferred).

A hand-mounted layout's held object is ``object.held`` (a name of
:data:`pbd.objects.mug.HELD_OBJECTS`, default ``"mug"``), or ``--object`` on the command line
(:func:`pbd.objects.mug.held_object_name`).
"""

from __future__ import annotations

from pbd.errors import LayoutError, unknown_choice
from pbd.sensing.layout import SensorLayout
from pbd.sensing.regions import canonical_region, check_hand_regions

__all__ = ["MOUNTS", "is_hand_mounted", "sensor_mount"]

MOUNTS = ("object", "hand")
_HAND_KINDS = ("tactile_glove", "glove")


def sensor_mount(layout: SensorLayout) -> str:
    """``"hand"`` or ``"object"`` (see the module docstring); LayoutError for a bad ``mount`` or region."""
    obj = getattr(layout, "object", None) or {}
    name = getattr(layout, "name", "?")
    mount = obj.get("mount")
    if mount is not None:
        if mount not in MOUNTS:
            raise LayoutError(unknown_choice("object.mount", mount, MOUNTS, where=f"layout {name!r}"))
        if mount == "hand":
            check_hand_regions(name, layout.regions)
        return str(mount)
    if obj.get("kind") in _HAND_KINDS:
        return "hand"
    regions = tuple(layout.regions)
    named = [r for r in regions if r is not None]
    if regions and len(named) == len(regions):
        distinct = set(named)
        known = sum(canonical_region(r) is not None for r in distinct)
        if known and known >= 0.5 * len(distinct):  # a glove (its object entry, if any, is the held mug)
            check_hand_regions(name, regions)
            return "hand"
    return "object"


def is_hand_mounted(layout: SensorLayout) -> bool:
    """Are the layout's sensors on the hand (a glove)? Never raises (an unknown region reads as object)."""
    try:
        return sensor_mount(layout) == "hand"
    except LayoutError:
        return True
