r"""Temporal features: the local rate of change of a (log-compressed) force signal.

The CFI of one frame says how hard and how the hand holds the object, not whether the grip is
*changing*. Approach and release are ramps (the contact magnitude rises from the noise floor to
the grip, or falls back), steady grasps are plateaus with tremor; a weak steady grasp and the
middle of a ramp can have the same CFI. The local slope tells them apart (beyond Matsuo 2009,
which clusters single frames).

``local_slope`` is the least-squares slope of a centred window of 2h + 1 frames,

.. math::

    \dot x_t = f \, \frac{\sum_{j=-h}^{h} j \, x_{t+j}}{\sum_{j=-h}^{h} j^2},

f the frame rate [Hz], the ends padded with the edge value (``scipy.ndimage.correlate1d``,
vectorised over frames and channels). The window is given in seconds, so the slope is in
[units / s] at any frame rate (a model fitted on a 33 Hz demo applies to a 1 kHz execution log).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.ndimage import correlate1d

__all__ = ["half_window_frames", "local_slope", "log_magnitude_rate"]


def half_window_frames(rate: float, window: float) -> int:
    """H = round(rate · window / 2), at least 1: half-width [frames] of a centred window of ``window`` [s]."""
    return max(1, round(float(rate) * float(window) / 2.0))


def local_slope(x: ArrayLike, rate: float, window: float) -> NDArray[np.float64]:
    """Least-squares slope [units/s] of x (T,) or (T, C) over a centred window of ``window`` [s].

    Frames beyond the ends are taken equal to the first/last frame. A signal that is linear in
    time over the window gives its exact slope; a constant gives 0.
    """
    a = np.asarray(x, dtype=np.float64)
    h = half_window_frames(rate, window)
    j = np.arange(-h, h + 1, dtype=np.float64)
    w = j * (float(rate) / float(np.dot(j, j)))
    return correlate1d(a, w, axis=0, mode="nearest")


def log_magnitude_rate(magnitude: ArrayLike, rate: float, window: float) -> NDArray[np.float64]:
    """log(1 + |d/dt log(1 + m / 1 N)| · 1 s): compressed speed of change of a contact magnitude m (T,) [N].

    The slope of log(1 + m) is a relative rate (a ramp from 0 to 20 N in 0.3 s gives ~10 /s, the
    ±12 % twisting strokes of a steady grip ~1 /s); its absolute value makes rises (approach)
    and falls (release) one feature, and the outer log keeps the ramp tail from dominating the
    Gaussian of that primitive.
    """
    m = np.maximum(np.asarray(magnitude, dtype=np.float64), 0.0)
    return np.log1p(np.abs(local_slope(np.log1p(m), rate, window)))
