"""The error of a joint vector or point set that does not fit the hand model."""

from __future__ import annotations

from pbd.errors import RobotModelError

__all__ = ["HandInputError"]


class HandInputError(RobotModelError, ValueError):
    """A joint vector or fingertip point set whose shape does not fit the hand.

    A :class:`pbd.errors.RobotModelError` (so the CLI and batch runs report it in one line, like
    every user-caused error) and a :class:`ValueError` (what numpy-style callers expect).
    """
