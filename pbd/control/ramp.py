r"""Smooth ramps of contact-force targets between primitives.

A new target ``f_goal`` set at time :math:`t_0` is reached along the minimum-jerk profile

.. math::  f^*(t) = f_0 + s(\tau)\,(f_\mathrm{goal} - f_0),\quad
           s(\tau) = 10\tau^3 - 15\tau^4 + 6\tau^5,\quad \tau = \mathrm{clip}((t - t_0)/T, 0, 1),

(Flash & Hogan 1985), with zero rate and acceleration at both ends, from the target in force at
the moment of the switch :math:`f_0`.
"""

from __future__ import annotations

import numpy as np

__all__ = ["ForceRamp", "minimum_jerk"]


def minimum_jerk(tau: float) -> float:
    """Minimum-jerk blend ``s(τ)`` for ``τ`` clipped to [0, 1]."""
    tau = min(max(tau, 0.0), 1.0)
    return tau * tau * tau * (10.0 + tau * (-15.0 + 6.0 * tau))


class ForceRamp:
    """Ramped force targets ``(M, 3)`` [N].

    Parameters
    ----------
    n_contacts:
        ``M``.
    """

    def __init__(self, n_contacts: int) -> None:
        self.start = np.zeros((n_contacts, 3))
        self.goal = np.zeros((n_contacts, 3))
        self.duration = 0.0
        self.t0: float | None = None
        self._current = np.zeros((n_contacts, 3))
        self._s = 1.0

    def retarget(self, goal: np.ndarray, duration: float) -> None:
        """Ramp from the current value to ``goal`` ``(M, 3)`` over ``duration`` [s], from the next call."""
        self.start = self._current.copy()
        self.goal = np.array(goal, dtype=float).reshape(self.start.shape)
        self.duration = max(float(duration), 0.0)
        self.t0 = None
        self._s = 0.0 if self.duration > 0 else 1.0

    @property
    def done(self) -> bool:
        """Whether the ramp has reached its goal."""
        return self._s >= 1.0

    @property
    def current(self) -> np.ndarray:
        """``(M, 3)`` targets returned by the last :meth:`value` call (a copy)."""
        return self._current.copy()

    @property
    def progress(self) -> float:
        """``s`` of the last :meth:`value` call, in [0, 1]."""
        return self._s

    def value(self, t: float) -> np.ndarray:
        """Targets at time ``t`` [s] ``(M, 3)`` [N] (the ramp starts at the first call after retarget)."""
        if self.t0 is None:
            self.t0 = t
        elif self._s >= 1.0:
            return self._current
        if self.duration > 0:
            self._s = minimum_jerk((t - self.t0) / self.duration)
        else:
            self._s = 1.0
        np.subtract(self.goal, self.start, out=self._current)
        self._current *= self._s
        self._current += self.start
        return self._current
