"""The error the control layer raises for invalid inputs (shapes, non-finite values, bad parameters)."""

from __future__ import annotations

import numpy as np

from pbd.errors import ConfigError, shorten

__all__ = ["ControlInputError", "float_array", "shaped_array"]


class ControlInputError(ConfigError, ValueError):
    """Invalid input to a control function or controller parameter.

    A :class:`pbd.errors.ConfigError` (so the CLI and batch runs report it in one line, like every
    user-caused error) and a :class:`ValueError` (what numpy-style code and existing callers expect).
    """


def float_array(value: object, name: str) -> np.ndarray:
    """``value`` as a new float array; :class:`ControlInputError` naming ``name`` if it is not numeric."""
    try:
        return np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ControlInputError(f"{name} must be a numeric array, got {shorten(value)}") from None


def shaped_array(value: object, shape: tuple[int, ...], name: str, unit: str = "") -> np.ndarray:
    """``value`` as a float array of ``shape`` (reshaped if it has as many entries), else :class:`ControlInputError`."""
    arr = np.asarray(value, dtype=float) if isinstance(value, np.ndarray) else float_array(value, name)
    if arr.shape != shape:
        if arr.size != int(np.prod(shape)):
            dims = ", ".join(str(d) for d in shape) + ("," if len(shape) == 1 else "")
            raise ControlInputError(
                f"{name} must be a ({dims}) array{' ' + unit if unit else ''}, got shape {arr.shape}"
            )
        arr = arr.reshape(shape)
    return arr
