"""Import of the optional ``rerun`` package (extra ``pbd[viz]``), with a one-line error when it is missing."""

from __future__ import annotations

from types import ModuleType

from pbd.errors import OptionalDependencyError

__all__ = ["VIZ_EXTRA_HINT", "import_rerun"]

VIZ_EXTRA_HINT = "pip install 'pbd[viz]'"
"""How a user installs rerun-sdk for pbd."""


def import_rerun() -> ModuleType:
    """The ``rerun`` module; raise :class:`~pbd.errors.OptionalDependencyError` naming the extra if absent."""
    try:
        import rerun
    except ImportError as exc:
        raise OptionalDependencyError(
            f"rerun-sdk is not installed ({exc}); `pbd view` needs the viz extra: {VIZ_EXTRA_HINT}"
        ) from None
    return rerun
