"""A FlexiForce pad model: what a 60-pad prism reads when the hand applies known normal forces.

Matsuo et al. 2009, Table I: FlexiForce (Nitta) pads, 110 N capacity, hysteresis < 4.5 %,
linearity < ±5 %. We hold each error to its bound as a fraction of the *reading* (stricter than
the datasheet's fraction of full scale, which at 110 N would allow several newtons of error on
the 2–20 N forces of a grasp). The chain applied to the true normal force ``F`` of each pad is

1. hysteresis — a multiplicative play operator (backlash of relative width ``eta``):
   ``x_t = clip(x_{t-1}, F_t (1 - eta), F_t (1 + eta))``. On loading the output lags at
   ``F (1 - eta)``, on unloading at ``F (1 + eta)``: the loading/unloading gap of a cycle
   0 -> F_max -> 0 is at most ``2 eta F_max``; ``eta`` is drawn per pad in [0.005, 0.018]
   (gap <= 3.6 % of the cycle's span, < 4.5 % with the static curve's slope);
2. static curve — per-pad sensitivity error ``e`` (|e| <= 2 %) and a smooth non-linearity
   ``a cos(pi x / F_c)`` (|a| <= 2.8 %, ``F_c`` = 40 N):
   ``y = (1 + e) x (1 + a cos(pi x / F_c))``, within ±5 % of ``x`` at every force;
3. zero offset — the residual of taring, per pad, N(0, ``offset_std``) [N];
4. electrical noise — white, N(0, ``noise_std``) [N], per frame and pad;
5. saturation at 110 N and ADC quantisation (12 bits over 0–110 N, 0.0269 N per count).

The quantisation also makes the output robust to last-bit floating-point differences between
machines (vectorised transcendental functions differ across CPUs), so regenerated demos are
byte-identical.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "FlexiForceModel",
    "PadErrors",
    "hysteresis_play",
    "neighbour_matrix",
    "session_artefacts",
    "static_response",
]


@dataclass(frozen=True)
class PadErrors:
    """Per-pad error parameters drawn once per device/session.

    Attributes
    ----------
    gain : ndarray, (N,)
        Sensitivity error ``e`` (dimensionless, reading = (1 + e) × force before non-linearity).
    nonlinearity : ndarray, (N,)
        Amplitude ``a`` of the ``a cos(pi F / F_c)`` relative non-linearity.
    hysteresis : ndarray, (N,)
        Relative half-width ``eta`` of the play operator.
    offset : ndarray, (N,)
        Zero offset [N].
    """

    gain: NDArray[np.float64]
    nonlinearity: NDArray[np.float64]
    hysteresis: NDArray[np.float64]
    offset: NDArray[np.float64]

    @property
    def n_pads(self) -> int:
        """Number of pads."""
        return int(self.gain.shape[0])


def hysteresis_play(forces: NDArray[np.float64], eta: NDArray[np.float64]) -> NDArray[np.float64]:
    """Multiplicative play operator along time.

    Parameters
    ----------
    forces : ndarray, (T, N)
        True normal force per frame and pad [N], >= 0.
    eta : ndarray, (N,) or scalar
        Relative half-width of the play band.

    Returns
    -------
    ndarray, (T, N)
        ``x_t = clip(x_{t-1}, F_t (1 - eta), F_t (1 + eta))`` with ``x_{-1} = F_0``.
    """
    f = np.asarray(forces, dtype=np.float64)
    lo = f * (1.0 - eta)
    hi = f * (1.0 + eta)
    out = np.empty_like(f)
    x = f[0].copy()
    for t in range(f.shape[0]):
        x = np.minimum(np.maximum(x, lo[t]), hi[t])
        out[t] = x
    return out


def static_response(
    x: NDArray[np.float64], gain: NDArray[np.float64], nonlinearity: NDArray[np.float64], f_c: float = 40.0
) -> NDArray[np.float64]:
    """Static (rate-independent, memoryless) pad curve ``y = (1 + e) x (1 + a cos(pi x / f_c))``.

    Parameters
    ----------
    x : ndarray, (..., N)
        Force after hysteresis [N].
    gain, nonlinearity : ndarray, (N,)
        ``e`` and ``a``.
    f_c : float
        Force [N] over which the non-linearity makes half a period.
    """
    return (1.0 + gain) * x * (1.0 + nonlinearity * np.cos(np.pi * x / f_c))


@dataclass(frozen=True)
class FlexiForceModel:
    """Parameters of the pad model (defaults: the bounds of Matsuo's Table I, see module docstring).

    Attributes
    ----------
    saturation : float
        Capacity [N]; readings are clipped to it.
    gain_error : float
        Bound of the per-pad sensitivity error ``e`` (uniform in ±gain_error).
    nonlinearity : float
        Bound of the non-linearity amplitude ``a`` (uniform in ±nonlinearity).
    nonlinearity_force : float
        ``F_c`` [N].
    hysteresis_range : tuple of float
        Range of the per-pad play half-width ``eta`` (uniform).
    offset_std : float
        Std of the per-pad zero offset [N].
    noise_std : float
        Std of the white electrical noise [N].
    adc_bits : int or None
        Quantisation of 0..saturation (None: no quantisation).
    """

    saturation: float = 110.0
    gain_error: float = 0.02
    nonlinearity: float = 0.028
    nonlinearity_force: float = 40.0
    hysteresis_range: tuple[float, float] = (0.005, 0.018)
    offset_std: float = 0.02
    noise_std: float = 0.04
    adc_bits: int | None = 12

    @property
    def resolution(self) -> float:
        """Force per ADC count [N] (0 without quantisation)."""
        return 0.0 if self.adc_bits is None else self.saturation / (2**self.adc_bits - 1)

    @property
    def max_static_error(self) -> float:
        """Largest relative static error ``(1 + e)(1 + a) - 1`` the parameters allow."""
        return (1.0 + self.gain_error) * (1.0 + self.nonlinearity) - 1.0

    def draw_pads(self, n_pads: int, rng: np.random.Generator) -> PadErrors:
        """Draw the per-pad errors of one device (fixed for a session)."""
        lo, hi = self.hysteresis_range
        return PadErrors(
            gain=rng.uniform(-self.gain_error, self.gain_error, n_pads),
            nonlinearity=rng.uniform(-self.nonlinearity, self.nonlinearity, n_pads),
            hysteresis=rng.uniform(lo, hi, n_pads),
            offset=rng.normal(0.0, self.offset_std, n_pads),
        )

    def respond(self, forces: NDArray[np.float64], pads: PadErrors) -> NDArray[np.float64]:
        """Noise-free reading (T, N) [N]: hysteresis then static curve (no offset, noise, clipping)."""
        x = hysteresis_play(forces, pads.hysteresis)
        return static_response(x, pads.gain, pads.nonlinearity, self.nonlinearity_force)

    def apply(
        self, forces: NDArray[np.float64], pads: PadErrors, rng: np.random.Generator | None
    ) -> NDArray[np.float64]:
        """Readings (T, N) [N] of true normal forces ``forces`` (T, N) [N].

        ``rng`` draws the electrical noise (None: no noise). Offsets, saturation and
        quantisation are always applied.
        """
        y = self.respond(forces, pads) + pads.offset
        if rng is not None and self.noise_std > 0:
            y = y + rng.normal(0.0, self.noise_std, y.shape)
        y = np.minimum(y, self.saturation)
        if self.adc_bits is not None:
            q = self.resolution
            y = np.round(y / q) * q
            y = np.minimum(y, self.saturation)
        return y


def neighbour_matrix(positions: NDArray[np.float64], normals: NDArray[np.float64]) -> NDArray[np.float64]:
    """(N, N) 0/1 adjacency of the pads a pad's wiring and film can cross-talk to.

    Pads on the same face (normals within 8°) closer than 1.5 x the smallest pad spacing.
    """
    P = np.asarray(positions, dtype=np.float64)
    Nn = np.asarray(normals, dtype=np.float64)
    d = np.linalg.norm(P[:, None, :] - P[None, :, :], axis=2)
    same = (Nn @ Nn.T) > np.cos(np.radians(8.0))
    off = d[d > 1e-9]
    if off.size == 0:
        return np.zeros_like(d)
    adj = same & (d > 1e-9) & (d < 1.5 * float(off.min()))
    return adj.astype(np.float64)


def session_artefacts(
    forces: NDArray[np.float64],
    positions: NDArray[np.float64],
    normals: NDArray[np.float64],
    *,
    gain_spread: float,
    zero_drift: float,
    cross_talk: float,
    rng: np.random.Generator,
) -> NDArray[np.float64]:
    """True pad forces (T, N) [N] as this session's device sees them before the pad model.

    * per-pad gain ``exp(N(0, gain_spread))`` (a device calibrated less well than the datasheet);
    * cross-talk: every pad also reads ``cross_talk`` x the force of each neighbouring pad
      (:func:`neighbour_matrix`);
    * zero drift: a slow random walk per pad (1000 steps over the recording, linearly
      interpolated), rescaled so its largest excursion is ``zero_drift`` x U(0.3, 1) [N].

    All three are zero by default (:class:`pbd.synth.settings.DemoSettings`), and then the input
    is returned unchanged without drawing from ``rng``.
    """
    F = np.asarray(forces, dtype=np.float64)
    if gain_spread == 0 and zero_drift == 0 and cross_talk == 0:
        return F
    T, N = F.shape
    out = F * np.exp(rng.normal(0.0, gain_spread, N))[None, :]
    if cross_talk > 0:
        out = out + cross_talk * (out @ neighbour_matrix(positions, normals))
    if zero_drift > 0 and T > 1:
        knots = min(1000, T)
        walk = np.cumsum(rng.normal(0.0, 1.0, (knots, N)), axis=0)
        walk -= walk[0]
        peak = np.max(np.abs(walk), axis=0)
        walk *= (zero_drift * rng.uniform(0.3, 1.0, N) / np.where(peak > 0, peak, 1.0))[None, :]
        tk = np.linspace(0.0, 1.0, knots)
        t = np.linspace(0.0, 1.0, T)
        out = out + np.stack([np.interp(t, tk, walk[:, j]) for j in range(N)], axis=1)
    return out
