"""Argument types for the ``pbd`` subcommands: a value is checked where the user wrote it.

Each factory returns an argparse ``type=`` callable that parses the text of one option and
raises :class:`argparse.ArgumentTypeError` with what would be valid and the text the user gave
(cut by :func:`pbd.errors.shorten`). argparse prefixes the option's name, and the ``pbd`` parser
prints the one line ``pbd: error: targets: argument --mu: expected a number > 0, got '-1'``,
before any file is read or written. Only the standard library is imported here (lazy CLI start-up).
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable

from pbd.errors import shorten

__all__ = ["SEED_MAX", "integer", "number", "number_list", "seed"]

SEED_MAX = 2**32 - 1
"""Largest random seed (NumPy's ``RandomState`` takes seeds in [0, 2**32 - 1])."""


def _text(x: float) -> str:
    return str(x) if isinstance(x, int) else f"{x:g}"


def _bounds(low: float | None, high: float | None, low_open: bool, high_open: bool) -> str:
    parts = []
    if low is not None:
        parts.append(f"{'>' if low_open else '>='} {_text(low)}")
    if high is not None:
        parts.append(f"{'<' if high_open else '<='} {_text(high)}")
    return " and ".join(parts)


def _in_bounds(x: float, low: float | None, high: float | None, low_open: bool, high_open: bool) -> bool:
    if low is not None and (x <= low if low_open else x < low):
        return False
    return not (high is not None and (x >= high if high_open else x > high))


def number(
    low: float | None = None,
    high: float | None = None,
    *,
    low_open: bool = False,
    high_open: bool = False,
    allow_inf: bool = False,
    unit: str = "",
) -> Callable[[str], float]:
    """A float option within bounds, e.g. ``number(0, low_open=True)`` for a number > 0.

    Parameters
    ----------
    low, high:
        Bounds (``None``: unbounded on that side).
    low_open, high_open:
        Exclude the bound itself.
    allow_inf:
        Accept ``inf`` (e.g. "no upper force limit"); NaN is never accepted.
    unit:
        Unit shown in the message, e.g. ``"N"``.
    """
    where = _bounds(low, high, low_open, high_open)
    what = f"a {'' if allow_inf else 'finite '}number" + (f" {where}" if where else "") + (f" [{unit}]" if unit else "")

    def parse(text: str) -> float:
        try:
            x = float(text)
        except ValueError:
            x = math.nan
        if math.isnan(x) or (math.isinf(x) and not allow_inf) or not _in_bounds(x, low, high, low_open, high_open):
            raise argparse.ArgumentTypeError(f"expected {what}, got {shorten(text)}")
        return x

    parse.__name__ = "number"
    return parse


def integer(low: int | None = None, high: int | None = None) -> Callable[[str], int]:
    """A whole-number option within ``[low, high]`` (``None``: unbounded on that side)."""
    where = _bounds(low, high, False, False)
    what = "a whole number" + (f" {where}" if where else "")

    def parse(text: str) -> int:
        try:
            x = int(text.strip())
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {what}, got {shorten(text)}") from None
        if not _in_bounds(x, low, high, False, False):
            raise argparse.ArgumentTypeError(f"expected {what}, got {shorten(text)}")
        return x

    parse.__name__ = "integer"
    return parse


def seed(text: str) -> int:
    """A random seed: a whole number in ``[0, 2**32 - 1]``."""
    return integer(0, SEED_MAX)(text)


def number_list(n: int, *, names: str = "", words: tuple[str, ...] = ()) -> Callable[[str], list[float] | str]:
    """``n`` comma-separated finite numbers (e.g. a wrench), or one of ``words``.

    ``names`` describes the components in the message, e.g. ``"fx,fy,fz,tx,ty,tz"``.
    """
    alternatives = " or ".join(repr(w) for w in words)
    what = (
        (f"{alternatives} or " if words else "")
        + f"{n} comma-separated finite numbers"
        + (f" ({names})" if names else "")
    )

    def parse(text: str) -> list[float] | str:
        if text in words:
            return text
        try:
            values = [float(v) for v in text.split(",")]
        except ValueError:
            values = []
        if len(values) != n or not all(math.isfinite(v) for v in values):
            raise argparse.ArgumentTypeError(f"expected {what}, got {shorten(text)}")
        return values

    parse.__name__ = "number_list"
    return parse
