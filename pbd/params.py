"""Typed parameter sets: frozen dataclasses that validate themselves and refuse unknown keys.

Every group of tuning parameters that travels through the package (the controller's gains, the
target optimisation's options, the execution's phase timing) is a frozen dataclass deriving from
:class:`Params`. A value is checked once, in ``__post_init__``, with a :class:`~pbd.errors.ConfigError`
that names the field and the value; a mapping from a file, a CLI or a ``pbd batch`` sweep is turned
into one with :meth:`Params.from_mapping`, which refuses an unknown key with the list of valid ones
(:func:`pbd.errors.unknown_choice`). There is one default per parameter: the dataclass field's.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any, ClassVar, Self

from pbd.errors import ConfigError, shorten, unknown_choice

__all__ = ["Params", "check_number"]


@dataclasses.dataclass(frozen=True)
class Params:
    """Base of the package's parameter dataclasses (subclasses are ``@dataclass(frozen=True)``).

    Subclasses set :attr:`what` (how a message names one of their fields, e.g. ``"controller
    parameter"``) and validate their fields in ``__post_init__`` (see :func:`check_number`).
    """

    what: ClassVar[str] = "parameter"

    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        """Names of the fields, in declaration order."""
        return tuple(f.name for f in dataclasses.fields(cls))

    @classmethod
    def check_keys(cls, keys: Mapping[str, Any] | list[str] | tuple[str, ...], *, where: str | None = None) -> None:
        """Raise :class:`ConfigError` if any of ``keys`` is not a field (message lists the valid ones)."""
        valid = cls.field_names()
        unknown = sorted(str(k) for k in keys if k not in valid)
        if unknown:
            raise ConfigError(unknown_choice(cls.what, unknown if len(unknown) > 1 else unknown[0], valid, where=where))

    @classmethod
    def from_mapping(cls, mapping: Mapping[str, Any] | Self | None, *, where: str | None = None) -> Self:
        """An instance from ``mapping`` (missing keys take their defaults; unknown keys are refused).

        An instance of the class is returned as it is; ``None`` gives the defaults. ``where`` (the
        file and table, the option) prefixes the message of an unknown key or a mapping that is not one.
        """
        if mapping is None:
            return cls()
        if isinstance(mapping, cls):
            return mapping
        if not isinstance(mapping, Mapping):
            raise ConfigError(f"{where + ': ' if where else ''}{cls.what}s must be a table, got {shorten(mapping)}")
        cls.check_keys(list(mapping), where=where)
        return cls(**dict(mapping))

    def replace(self, **changes: Any) -> Self:
        """A copy with ``changes`` applied (validated like a new instance; unknown keys refused)."""
        type(self).check_keys(list(changes))
        return dataclasses.replace(self, **changes)

    def as_dict(self) -> dict[str, Any]:
        """The fields as a plain dict (for JSON files and reports)."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}


def check_number(
    owner: Params,
    name: str,
    *,
    low: float | None = None,
    high: float | None = None,
    low_open: bool = False,
    high_open: bool = False,
    allow_inf: bool = False,
    integer: bool = False,
) -> None:
    """Raise :class:`ConfigError` unless field ``name`` of ``owner`` is a number within the bounds.

    ``low``/``high`` are inclusive unless ``low_open``/``high_open``; NaN is always refused,
    infinity unless ``allow_inf``; ``integer`` requires a whole number (``bool`` is refused).
    """
    value = getattr(owner, name)
    label = f"{type(owner).__name__}.{name}"
    if isinstance(value, bool) or not isinstance(value, int | float):
        kind = "a whole number" if integer else "a number"
        raise ConfigError(f"{label} must be {kind}, got {shorten(value)}")
    if integer and not isinstance(value, int):
        raise ConfigError(f"{label} must be a whole number, got {shorten(value)}")
    v = float(value)
    bad = math.isnan(v) or (math.isinf(v) and not allow_inf)
    if low is not None:
        bad = bad or (v <= low if low_open else v < low)
    if high is not None:
        bad = bad or (v >= high if high_open else v > high)
    if bad:
        lo = "" if low is None else (f"> {low:g}" if low_open else f">= {low:g}")
        hi = "" if high is None else (f"< {high:g}" if high_open else f"<= {high:g}")
        rng = " and ".join(s for s in (lo, hi) if s) or "finite"
        raise ConfigError(f"{label} must be {rng}, got {shorten(value)}")
