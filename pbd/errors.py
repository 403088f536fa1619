"""Errors a user can cause.

Every failure that a user can provoke (a bad file, an unknown robot, a target the
friction cones cannot produce) raises a :class:`PbdError` subclass whose message
says *what* was wrong, *where* (file, line, frame, sensor, frame name) and *what
would be valid*. The CLI prints ``str(error)`` on one line of stderr and exits
with status 2; it never shows a traceback for these.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

__all__ = [
    "ConfigError",
    "InfeasibleTargetError",
    "LayoutError",
    "LogFormatError",
    "ModelFormatError",
    "OptionalDependencyError",
    "OutputExistsError",
    "PbdError",
    "RobotModelError",
    "SceneError",
    "SegmentationError",
    "shorten",
    "unknown_choice",
]


class PbdError(Exception):
    """Root of every error a user can cause. ``str(err)`` is one self-contained line."""

    exit_code: int = 2


class LogFormatError(PbdError):
    """A demo/execution log (native HDF5, CSV, Tekscan export) is malformed or invalid."""


class LayoutError(PbdError):
    """A sensor layout is malformed, or does not match the readings it describes."""


class RobotModelError(PbdError):
    """A robot description is unknown, incomplete, or names frames/joints that do not exist."""


class SceneError(PbdError):
    """A MuJoCo scene cannot be assembled from the hand and object given."""


class InfeasibleTargetError(PbdError):
    """A contact-force target (or grasp QP) has no solution within the constraints.

    Attributes
    ----------
    problem:
        The ``qpsolvers.Problem`` that was infeasible (``None`` if not a QP).
    best_effort:
        The best slack (least-violation) solution found, e.g. forces ``(M, 3)`` [N],
        or ``None``. It is always finite when given.
    """

    def __init__(self, message: str, *, problem: Any = None, best_effort: Any = None) -> None:
        super().__init__(message)
        self.problem = problem
        self.best_effort = best_effort


class SegmentationError(PbdError, ValueError):
    """Segmentation or classification cannot be run on the data given.

    Also a :class:`ValueError`, as scikit-learn expects of an estimator refusing its input.
    """


class ModelFormatError(PbdError):
    """A saved model / primitive sequence / targets / report JSON is malformed."""


class ConfigError(PbdError):
    """A configuration (robot TOML, batch spec, CLI option) is invalid."""


class OutputExistsError(PbdError):
    """An output file exists already (pass ``--force`` / ``overwrite=True``) or would overwrite an input."""


class OptionalDependencyError(PbdError):
    """A feature needs a package of an optional extra (e.g. ``pip install 'pbd[viz]'``) that is not installed."""


def shorten(value: object, limit: int = 80) -> str:
    """``repr``-like text of ``value`` for an error message, cut to at most ``limit`` characters.

    Strings are quoted (``repr``), other objects shown with ``str``; line breaks are escaped so the
    message stays on one line. A longer text keeps its first ``limit - 1`` characters and ends with
    ``'…'`` (a 20,000-digit CSV cell does not make a 20 KB error line).

    Parameters
    ----------
    value:
        The offending value, as the user gave it (an option's text, a file's field).
    limit:
        Largest length of the result, in characters (at least 2).

    Returns
    -------
    str
        One line of at most ``limit`` characters.
    """
    limit = max(int(limit), 2)
    if isinstance(value, str):
        text = repr(value)
    elif isinstance(value, bytes | bytearray):
        text = repr(bytes(value))
    else:
        try:
            text = str(value)
        except Exception:  # a user object whose __str__ fails still gets a message
            text = object.__repr__(value)
    text = text.replace("\r", "\\r").replace("\n", "\\n")
    if len(text) <= limit:
        return text
    return text[: limit - 1] + "…"


def unknown_choice(what: str, value: object, valid: Iterable[object], *, where: str | None = None) -> str:
    """The one message for a name that is not among the valid ones: ``"[where: ]unknown WHAT V; valid: A, B"``.

    Every "unknown X; valid: ..." message of the package is built here, so they all read alike:
    the value as given (cut by :func:`shorten`), then the valid names, sorted when they are all
    strings of no particular order, in the given order otherwise.

    Parameters
    ----------
    what : str
        What the value names, e.g. ``"method"``, ``"controller parameter"``.
    value : object
        The value the user gave (or a collection of them, e.g. unknown keys of a table).
    valid : iterable
        The valid values, in the order to show them.
    where : str, optional
        Where the value came from (file and field, option), prefixed with ``": "``.

    Returns
    -------
    str
        One line, to be passed to a :class:`PbdError` subclass.

    Examples
    --------
    >>> unknown_choice("method", "gmm", ["cfi", "raw", "tactile"])
    "unknown method 'gmm'; valid: cfi, raw, tactile"
    """
    names = _cut(", ".join(str(v) for v in valid), 400) or "(none)"
    if isinstance(value, list | tuple | set | frozenset):
        shown = _cut(", ".join(shorten(v) for v in sorted(value, key=str)), 160)
    else:
        shown = shorten(value)
    prefix = f"{where}: " if where else ""
    return f"{prefix}unknown {what} {shown}; valid: {names}"


def _cut(text: str, limit: int) -> str:
    """``text`` cut to ``limit`` characters (ending with ``'…'`` when cut), unquoted."""
    return text if len(text) <= limit else text[: limit - 1] + "…"
