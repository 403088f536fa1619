"""The hand-region vocabulary of hand-mounted sensors (tactile gloves of any make).

A glove layout names the hand region of each sensor (``SensorLayout.regions``). The names come
from one documented vocabulary (docs/tactile.md), so any glove maps onto any robot through the
robot's ``[regions]`` map:

* **digit segments** ``{digit}_{segment}``: digits ``thumb index middle ring little``; segments
  ``distal middle proximal`` for the four fingers, ``distal proximal metacarpal`` for the thumb;
* **palm areas**: ``palm`` (the whole palm) and its sub-areas ``palm_thenar`` (the thumb's ball),
  ``palm_hypothenar`` (the little finger's side), ``palm_centre``, ``palm_distal`` (below the
  finger bases, over the metacarpal heads) and ``palm_proximal`` (the heel of the hand);
* **aliases** accepted on input: ``{digit}_tip`` = ``{digit}_distal``, ``pinky`` = ``little``,
  ``palm_center`` = ``palm_centre``, ``thumb_middle`` = ``thumb_proximal``.

Every region has a *parent* it falls back to when a robot maps it to nothing itself: a palm
sub-area to ``palm``, ``thumb_metacarpal`` to ``palm_thenar`` (then ``palm``). Faria's 15 regions
(:data:`pbd.sensing.glove.FARIA_REGIONS`) are a subset.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping

from pbd.errors import LayoutError, unknown_choice

__all__ = [
    "DIGITS",
    "HAND_REGIONS",
    "PALM_AREAS",
    "REGION_ALIASES",
    "REGION_PARENTS",
    "RegionMap",
    "canonical_region",
    "check_hand_regions",
    "expand_region_map",
    "is_hand_region",
]

DIGITS = ("thumb", "index", "middle", "ring", "little")
_FINGER_SEGMENTS = ("distal", "middle", "proximal")
_THUMB_SEGMENTS = ("distal", "proximal", "metacarpal")
PALM_AREAS = ("palm", "palm_thenar", "palm_hypothenar", "palm_centre", "palm_distal", "palm_proximal")

HAND_REGIONS: tuple[str, ...] = (
    *(f"thumb_{s}" for s in _THUMB_SEGMENTS),
    *(f"{d}_{s}" for d in DIGITS[1:] for s in _FINGER_SEGMENTS),
    *PALM_AREAS,
)
"""Every canonical region name (21 digit segments and 6 palm areas)."""

REGION_PARENTS: dict[str, str] = {
    "palm_thenar": "palm",
    "palm_hypothenar": "palm",
    "palm_centre": "palm",
    "palm_distal": "palm",
    "palm_proximal": "palm",
    "thumb_metacarpal": "palm_thenar",
}
"""Region -> the region it falls back to when a robot's map does not name it."""

REGION_ALIASES: dict[str, str] = {
    **{f"{d}_tip": f"{d}_distal" for d in DIGITS},
    **{f"pinky_{s}": f"little_{s}" for s in (*_FINGER_SEGMENTS, "tip")},
    "pinky_tip": "little_distal",
    "palm_center": "palm_centre",
    "thumb_middle": "thumb_proximal",
}
"""Accepted spellings -> canonical names."""


def canonical_region(name: str) -> str | None:
    """The canonical name of ``name`` (case and ``-``/space insensitive, aliases resolved), None if unknown."""
    key = str(name).strip().lower().replace("-", "_").replace(" ", "_")
    key = REGION_ALIASES.get(key, key)
    return key if key in HAND_REGIONS else None


def is_hand_region(name: str | None) -> bool:
    """Tell whether ``name`` is a region of the vocabulary (or an alias of one)."""
    return name is not None and canonical_region(name) is not None


def vocabulary_text() -> str:
    """The vocabulary in one line, for error messages."""
    fingers = "{index,middle,ring,little}_{distal,middle,proximal}"
    return f"thumb_{{distal,proximal,metacarpal}}, {fingers}, {', '.join(PALM_AREAS)} (aliases: *_tip, pinky_*)"


def check_hand_regions(layout_name: str, regions: Iterable[str | None]) -> tuple[str, ...]:
    """Canonical names of a hand-mounted layout's regions, in order; LayoutError naming unknown ones."""
    out, unknown = [], []
    for r in regions:
        c = canonical_region(r) if r is not None else None
        if c is None:
            unknown.append(r)
        out.append(c or "")
    if unknown:
        shown = sorted({str(u) for u in unknown})
        where = f"layout {layout_name!r} (hand-mounted sensors)"
        raise LayoutError(unknown_choice("hand region", shown[:8], [vocabulary_text()], where=where))
    return tuple(out)


class RegionMap(dict):
    """A ``region -> value`` dict whose lookups also accept any spelling of a region.

    Case, ``-`` and aliases (:func:`canonical_region`) are resolved, so a glove's own region
    names find the robot's links.
    """

    def __missing__(self, key: object) -> object:
        c = canonical_region(str(key)) if isinstance(key, str) else None
        if c is not None and c != key and dict.__contains__(self, c):
            return dict.__getitem__(self, c)
        raise KeyError(key)

    def __contains__(self, key: object) -> bool:
        if dict.__contains__(self, key):
            return True
        c = canonical_region(key) if isinstance(key, str) else None
        return c is not None and dict.__contains__(self, c)

    def get(self, key: object, default: object = None) -> object:
        """The value of region ``key`` (any spelling), ``default`` if it has none."""
        return self[key] if key in self else default


def expand_region_map(regions: Mapping[str, str], where: str = "[regions]") -> RegionMap:
    """A robot's ``region -> link`` map extended to the whole vocabulary and its aliases.

    Each region the map does not name takes the link of its nearest named parent
    (:data:`REGION_PARENTS`); regions with no named parent stay unmapped. Unknown keys -> LayoutError.
    """
    base: dict[str, str] = {}
    for key, link in regions.items():
        c = canonical_region(key)
        if c is None:
            raise LayoutError(unknown_choice("hand region", key, [vocabulary_text()], where=where))
        base[c] = link
    out = RegionMap()
    for r in HAND_REGIONS:
        walk: str | None = r
        while walk is not None and walk not in base:
            walk = REGION_PARENTS.get(walk)
        if walk is not None:
            out[r] = base[walk]
    for alias, target in REGION_ALIASES.items():
        if target in out:
            out[alias] = out[target]
    return out
