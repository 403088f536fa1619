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
from dataclasses import dataclass

from pbd.errors import shorten

__all__ = [
    "SEED_MAX",
    "Bounds",
    "IntegerOption",
    "NumberListOption",
    "NumberOption",
    "OptionType",
    "integer",
    "number",
    "number_list",
    "seed",
]

SEED_MAX = 2**32 - 1
"""Largest random seed (NumPy's ``RandomState`` takes seeds in [0, 2**32 - 1])."""


def _text(x: float) -> str:
    return str(x) if isinstance(x, int) else f"{x:g}"


@dataclass(frozen=True)
class Bounds:
    """The range an option's value must lie in (``None``: unbounded on that side).

    Attributes
    ----------
    low, high : float or None
        The bounds.
    low_open, high_open : bool
        Exclude the bound itself.
    integer : bool
        Whole numbers only.
    """

    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    integer: bool = False

    def describe(self) -> str:
        """The bounds as the messages say them, e.g. ``"> 0 and <= 1"`` (empty when unbounded)."""
        parts = []
        if self.low is not None:
            parts.append(f"{'>' if self.low_open else '>='} {_text(self.low)}")
        if self.high is not None:
            parts.append(f"{'<' if self.high_open else '<='} {_text(self.high)}")
        return " and ".join(parts)

    def contains(self, x: float) -> bool:
        """Whether ``x`` lies within the bounds (NaN and infinity are the caller's concern)."""
        if self.low is not None and (x <= self.low if self.low_open else x < self.low):
            return False
        return not (self.high is not None and (x >= self.high if self.high_open else x > self.high))


class OptionType:
    """Base of the argparse ``type=`` callables of this module.

    ``__name__`` is the factory's name (argparse and the CLI tests read it); :attr:`bounds` is the
    range of the value (``None`` for a list), so a test can probe every option at its bounds.
    """

    def __init__(self, name: str, what: str, bounds: Bounds | None, words: tuple[str, ...] = ()) -> None:
        self.__name__ = name
        self.what = what
        self.bounds = bounds
        self.words = words

    def refuse(self, text: str) -> argparse.ArgumentTypeError:
        """The error for ``text``: what would be valid and the text given (cut)."""
        return argparse.ArgumentTypeError(f"expected {self.what}, got {shorten(text)}")

    def __repr__(self) -> str:
        return f"{self.__name__}({self.what})"


def _alternatives(what: str, words: tuple[str, ...]) -> str:
    return what + "".join(f" or {w!r}" for w in words)


class NumberOption(OptionType):
    """A float option within bounds (see :func:`number`)."""

    def __init__(self, bounds: Bounds, *, allow_inf: bool, unit: str, words: tuple[str, ...] = ()) -> None:
        where = bounds.describe()
        what = (
            f"a {'' if allow_inf else 'finite '}number"
            + (f" {where}" if where else "")
            + (f" [{unit}]" if unit else "")
        )
        super().__init__("number", _alternatives(what, words), bounds, words)
        self.range = bounds
        self.allow_inf = allow_inf

    def __call__(self, text: str) -> float | str:
        """The number ``text`` gives (or ``text``, one of the words); :class:`argparse.ArgumentTypeError` if none."""
        if text in self.words:
            return text
        try:
            x = float(text)
        except ValueError:
            x = math.nan
        if math.isnan(x) or (math.isinf(x) and not self.allow_inf) or not self.range.contains(x):
            raise self.refuse(text)
        return x


class IntegerOption(OptionType):
    """A whole-number option within bounds (see :func:`integer`)."""

    def __init__(self, bounds: Bounds, *, name: str = "integer", words: tuple[str, ...] = ()) -> None:
        where = bounds.describe()
        super().__init__(name, _alternatives("a whole number" + (f" {where}" if where else ""), words), bounds, words)
        self.range = bounds

    def __call__(self, text: str) -> int | str:
        """The whole number ``text`` gives (or ``text``, a word); :class:`argparse.ArgumentTypeError` if none."""
        if text in self.words:
            return text
        try:
            x = int(text.strip())
        except ValueError:
            raise self.refuse(text) from None
        if not self.range.contains(x):
            raise self.refuse(text)
        return x


class NumberListOption(OptionType):
    """``n`` comma-separated finite numbers, or one of ``words`` (see :func:`number_list`)."""

    def __init__(self, n: int, *, names: str, words: tuple[str, ...]) -> None:
        alternatives = " or ".join(repr(w) for w in words)
        what = (
            (f"{alternatives} or " if words else "")
            + f"{n} comma-separated finite numbers"
            + (f" ({names})" if names else "")
        )
        super().__init__("number_list", what, None, words)
        self.n = n

    def __call__(self, text: str) -> list[float] | str:
        """The numbers ``text`` gives (or ``text``, one of the words); :class:`argparse.ArgumentTypeError` if not."""
        if text in self.words:
            return text
        try:
            values = [float(v) for v in text.split(",")]
        except ValueError:
            values = []
        if len(values) != self.n or not all(math.isfinite(v) for v in values):
            raise self.refuse(text)
        return values


def number(
    low: float | None = None,
    high: float | None = None,
    *,
    low_open: bool = False,
    high_open: bool = False,
    allow_inf: bool = False,
    unit: str = "",
    words: tuple[str, ...] = (),
) -> NumberOption:
    """A float option within bounds, e.g. ``number(0, low_open=True)`` for a number > 0.

    Parameters
    ----------
    low, high : float, optional
        Bounds (``None``: unbounded on that side).
    low_open, high_open : bool
        Exclude the bound itself.
    allow_inf : bool
        Accept ``inf`` (e.g. "no upper force limit"); NaN is never accepted.
    unit : str
        Unit shown in the message, e.g. ``"N"``.
    words : tuple of str
        Words accepted besides a number (e.g. ``("auto",)``), returned as given.

    Returns
    -------
    NumberOption
        The ``type=`` callable: text -> float (or one of ``words``).
    """
    return NumberOption(Bounds(low, high, low_open, high_open), allow_inf=allow_inf, unit=unit, words=words)


def integer(low: int | None = None, high: int | None = None, *, words: tuple[str, ...] = ()) -> IntegerOption:
    """A whole-number option within ``[low, high]`` (``None``: unbounded on that side), or one of ``words``.

    Parameters
    ----------
    low, high : int, optional
        Inclusive bounds.
    words : tuple of str
        Words accepted besides a number (e.g. ``("auto",)``), returned as given.

    Returns
    -------
    IntegerOption
        The ``type=`` callable: text -> int (or one of ``words``).
    """
    return IntegerOption(Bounds(low, high, integer=True), words=words)


seed = IntegerOption(Bounds(0, SEED_MAX, integer=True), name="seed")
"""A random seed: a whole number in ``[0, 2**32 - 1]`` (an argparse ``type=``)."""


def number_list(n: int, *, names: str = "", words: tuple[str, ...] = ()) -> NumberListOption:
    """``n`` comma-separated finite numbers (e.g. a wrench), or one of ``words``.

    Parameters
    ----------
    n : int
        How many numbers.
    names : str
        The components in the message, e.g. ``"fx,fy,fz,tx,ty,tz"``.
    words : tuple of str
        Words accepted instead of the numbers, returned as given.

    Returns
    -------
    NumberListOption
        The ``type=`` callable: text -> list of ``n`` floats (or one of ``words``).
    """
    return NumberListOption(n, names=names, words=words)
