r"""Integral force feedback: the term that removes the steady force error joint friction leaves.

Per control step, for every contact ``j`` under force control now and at the previous step, with a
measurement,

.. math::  z_j \leftarrow \mathrm{clip}\bigl(z_j + \min(K_i\,\Delta t, 1)\,(f_j^\mathrm{cmd} - f_j^\mathrm{meas}),
           \pm b_j\bigr), \qquad b_j = b + b_\mathrm{rel}\,|f_j| ,

with ``f^cmd`` the previous step's commanded force (the one the measurement results from), ``Δt``
the time since that step and ``|f_j|`` the larger of contact ``j``'s ramp start and goal magnitudes;
the torque law adds :math:`\sum_j J_j^T z_j`. Contacts not under force control or without a
measurement (NaN row: contact lost) are reset to zero.
"""

from __future__ import annotations

import math

import numpy as np

from pbd.control.input_error import shaped_array
from pbd.control.step_record import ControllerStep

__all__ = ["IntegralForceFeedback"]


class IntegralForceFeedback:
    """State ``z`` ``(M, 3)`` [N] of the integral force feedback, with its anti-windup bounds.

    Parameters
    ----------
    n_contacts:
        ``M``.
    gain:
        ``K_i`` ≥ 0 [1/s] (0 = off).
    bound, bound_rel:
        ``b`` [N] and ``b_rel`` [-] of the clamp ``±(b + b_rel |f_j|)``.

    Attributes
    ----------
    z:
        ``(M, 3)`` [N] integral state (overwritten in place); ``z_flat`` its ``(3M,)`` view.
    any:
        Is any entry of ``z`` possibly non-zero (else the torque law skips the term)?
    """

    def __init__(self, n_contacts: int, gain: float, bound: float, bound_rel: float) -> None:
        self.gain = float(gain)
        self.bound = float(bound)
        self.bound_rel = float(bound_rel)
        self.z = np.zeros((n_contacts, 3))
        self.z_flat = self.z.reshape(-1)
        self._bound = np.full((n_contacts, 1), self.bound)
        self._bound_neg = -self._bound
        self._err = np.zeros((n_contacts, 3))
        self.time: float | None = None
        self.any = False

    def set_bounds(self, start: np.ndarray, goal: np.ndarray) -> None:
        """Clamp from the larger of the ramp's ``start`` and ``goal`` magnitudes ``(M, 3)`` [N]."""
        size = np.maximum(np.linalg.norm(start, axis=1), np.linalg.norm(goal, axis=1))
        self._bound[:, 0] = self.bound + self.bound_rel * size
        np.negative(self._bound, out=self._bound_neg)

    def reset_contacts(self, which: np.ndarray) -> None:
        """Zero the state of contacts ``which`` ``(M,)`` bool."""
        self.z[which] = 0.0

    def reset(self) -> None:
        """Zero the state and forget the time of the last step."""
        self.z.fill(0.0)
        self.time = None
        self.any = False

    def idle(self, t: float) -> None:
        """A step with no contact under force control at time ``t`` [s]: the state is zeroed."""
        self.time = t
        if self.any:
            self.z.fill(0.0)
            self.any = False

    def integrate(
        self,
        t: float,
        measured_forces: np.ndarray | None,
        previous: ControllerStep | None,
        active: np.ndarray,
        steady: bool,
    ) -> None:
        """One update at time ``t`` [s] from the measured forces ``(M, 3)`` [N] (NaN row: not measured).

        Parameters
        ----------
        t:
            Time of this step [s].
        measured_forces:
            ``(M, 3)`` [N] measured contact forces, or None (nothing integrated).
        previous:
            The previous step's record (its ``forces`` are ``f^cmd``, its ``active`` the modes then),
            or None before the first step.
        active:
            ``(M,)`` bool: contacts under force control now.
        steady:
            Were all contacts under force control now and at the previous step (fast path)?
        """
        t_prev, self.time = self.time, t
        if measured_forces is None or t_prev is None or previous is None:
            return
        z, commanded = self.z, previous.forces
        measured = measured_forces
        if type(measured) is not np.ndarray or measured.shape != commanded.shape:
            measured = shaped_array(measured, commanded.shape, "measured_forces", "[N]")
        err = np.subtract(commanded, measured, out=self._err)
        # common case first: every contact under force control now and before, all measured (a finite
        # sum ⇒ every entry finite); else the exact per-contact test
        if not (steady and math.isfinite(err.sum())):
            keep = np.isfinite(err).all(axis=1)
            keep &= active
            keep &= previous.active
            if not keep.any():
                if self.any:
                    z.fill(0.0)
                    self.any = False
                return
            err[~keep] = 0.0
            z[~keep] = 0.0
        err *= min(max(t - t_prev, 0.0) * self.gain, 1.0)
        z += err
        np.minimum(z, self._bound, out=z)
        np.maximum(z, self._bound_neg, out=z)
        self.any = True
