"""The demonstration log: one recording of a sensor layout over time.

The same type holds a human demonstration and a robot's execution of it: an execution log
carries the simulated replica's pad readings in ``readings`` (so it is featurized and segmented
by the very same code) plus robot channels (joint angles, torques, contact forces, ...) at the
control rate in ``channels``, each with its own time base in ``channel_time``.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pbd.errors import LogFormatError
from pbd.sensing.layout import SensorLayout

__all__ = ["META_KEYS", "SATURATION_TOLERANCE", "DemoLog"]

META_KEYS = ("device", "task", "subject", "source", "rate")
"""The documented meta keys; others are allowed and kept."""

SATURATION_TOLERANCE = 1e-6
"""Relative slack above saturation accepted as rounding."""

NEGATIVE_TOLERANCE = 0.02
"""Readings down to ``-NEGATIVE_TOLERANCE * saturation`` (or -0.02 reading units without
saturation) are accepted as sensor offset noise; below that a reading is invalid."""


@dataclass(eq=False)
class DemoLog:
    """A recording of ``layout``'s N sensors over T frames.

    Attributes
    ----------
    time : ndarray, (T,)
        Frame times [s], strictly increasing.
    readings : ndarray, (T, N)
        Sensor readings in ``layout.reading_units`` (column j is ``layout.names[j]``).
    layout : SensorLayout
        The sensors.
    labels : ndarray of str, (T,), or None
        Optional per-frame ground truth (e.g. the primitive a training run demonstrates).
    meta : dict
        ``device``, ``task``, ``subject``, ``source``, ``rate`` [Hz] and any extra keys (JSON-able).
    channels : dict of str -> ndarray, each (T_c, ...)
        Extra time-aligned channels (robot execution: "q", "tau", "force_cmd", "force_meas", ...).
    channel_time : dict of str -> ndarray, each (T_c,)
        Time base [s] of each channel; a channel without an entry shares ``time``.
    """

    time: NDArray[np.float64]
    readings: NDArray[np.float64]
    layout: SensorLayout
    labels: NDArray[np.str_] | None = None
    meta: dict[str, Any] = field(default_factory=dict)
    channels: dict[str, NDArray[Any]] = field(default_factory=dict)
    channel_time: dict[str, NDArray[np.float64]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.time = np.asarray(self.time, dtype=np.float64)
        self.readings = np.asarray(self.readings, dtype=np.float64)
        if self.labels is not None:
            self.labels = np.asarray(self.labels).astype(str)
        self.meta = dict(self.meta)
        self.channels = {k: np.asarray(v) for k, v in self.channels.items()}
        self.channel_time = {k: np.asarray(v, dtype=np.float64) for k, v in self.channel_time.items()}

    # ------------------------------------------------------------------ properties
    @property
    def n_frames(self) -> int:
        """Number of frames T."""
        return int(self.time.shape[0])

    @property
    def n_sensors(self) -> int:
        """Number of sensors N (columns of ``readings``)."""
        return int(self.readings.shape[1]) if self.readings.ndim == 2 else 0

    @property
    def duration(self) -> float:
        """Time from first to last frame [s]."""
        return float(self.time[-1] - self.time[0]) if self.n_frames else 0.0

    @property
    def rate(self) -> float:
        """Frame rate [Hz]: ``meta['rate']`` if given, else from the median frame period."""
        if self.meta.get("rate"):
            return float(self.meta["rate"])
        if self.n_frames < 2:
            return float("nan")
        return float(1.0 / np.median(np.diff(self.time)))

    def forces(self) -> NDArray[np.float64]:
        """Contact force vectors (T, N, 3) [N]: ``f_i = -F_i n_i`` from the normal readings."""
        return self.layout.force_vectors(self.readings)

    def channel_times(self, name: str) -> NDArray[np.float64]:
        """Time base (T_c,) [s] of channel ``name``."""
        if name not in self.channels:
            raise LogFormatError(f"log has no channel {name!r}; channels are {sorted(self.channels) or 'none'}")
        return self.channel_time.get(name, self.time)

    # ------------------------------------------------------------------ validation
    def validate(self, where: str = "log") -> DemoLog:
        """Check shapes, finiteness, time order and sensor range; raise LogFormatError naming frame and sensor.

        ``where`` names the source (a file path) in messages. Returns ``self``.
        """
        t, r, lay = self.time, self.readings, self.layout
        if t.ndim != 1:
            raise LogFormatError(f"{where}: time must be 1-D (T,), got shape {t.shape}")
        if r.ndim != 2 or r.shape[0] != t.shape[0]:
            raise LogFormatError(f"{where}: readings must be (T, N) with T = {t.shape[0]} frames, got shape {r.shape}")
        if t.shape[0] == 0:
            raise LogFormatError(f"{where}: log has no frames")
        if r.shape[1] != lay.n_sensors:
            raise LogFormatError(
                f"{where}: readings have {r.shape[1]} columns but layout {lay.name!r} has {lay.n_sensors} sensors"
            )
        bad = np.flatnonzero(~np.isfinite(t))
        if bad.size:
            raise LogFormatError(f"{where}: frame {bad[0]}: time is {t[bad[0]]} (must be finite)")
        dt = np.diff(t)
        bad = np.flatnonzero(dt <= 0)
        if bad.size:
            i = bad[0] + 1
            kind = "duplicate" if dt[bad[0]] == 0 else "decreasing"
            raise LogFormatError(
                f"{where}: frame {i}: {kind} time {float(t[i])!r} s after {float(t[i - 1])!r} s "
                "(times must strictly increase)"
            )
        finite = np.isfinite(r)
        if not finite.all():
            i, j = np.argwhere(~finite)[0]
            raise LogFormatError(f"{where}: frame {i} (t={t[i]:g} s), sensor {lay.names[j]!r}: reading is {r[i, j]}")
        neg_tol = NEGATIVE_TOLERANCE * (lay.saturation if lay.saturation is not None else 1.0)
        below = r < -neg_tol
        if below.any():
            i, j = np.argwhere(below)[0]
            raise LogFormatError(
                f"{where}: frame {i} (t={t[i]:g} s), sensor {lay.names[j]!r}: reading {r[i, j]:g} "
                f"{lay.reading_units} is negative (valid: >= {-neg_tol:g})"
            )
        if lay.saturation is not None:
            above = r > lay.saturation * (1 + SATURATION_TOLERANCE)
            if above.any():
                i, j = np.argwhere(above)[0]
                raise LogFormatError(
                    f"{where}: frame {i} (t={t[i]:g} s), sensor {lay.names[j]!r}: reading {r[i, j]:g} "
                    f"{lay.reading_units} is above the saturation {lay.saturation:g} {lay.reading_units}"
                )
        if self.labels is not None and self.labels.shape != t.shape:
            raise LogFormatError(f"{where}: labels must be ({t.shape[0]},), got shape {self.labels.shape}")
        rate = self.meta.get("rate") if isinstance(self.meta, dict) else None
        if rate is not None:
            ok = (
                isinstance(rate, numbers.Real)
                and not isinstance(rate, bool)
                and math.isfinite(rate)
                and float(rate) > 0
            )
            if not ok:
                raise LogFormatError(f"{where}: meta rate must be a positive frame rate [Hz] or null, got {rate!r}")
        for name, values in self.channels.items():
            ct = self.channel_time.get(name, t)
            if values.shape[:1] != ct.shape[:1]:
                raise LogFormatError(
                    f"{where}: channel {name!r} has {values.shape[0] if values.ndim else 0} rows "
                    f"but its time base has {ct.shape[0]}"
                )
        return self

    # ------------------------------------------------------------------ slicing
    def slice(self, start: int, stop: int) -> DemoLog:
        """Frames ``start:stop`` (channels on their own time bases are cut to the same time span)."""
        t = self.time[start:stop]
        channels, ctime = {}, {}
        for name, values in self.channels.items():
            if name in self.channel_time:
                ct = self.channel_time[name]
                keep = (ct >= t[0]) & (ct <= t[-1]) if t.size else np.zeros(ct.shape, bool)
                channels[name], ctime[name] = values[keep], ct[keep]
            else:
                channels[name] = values[start:stop]
        return DemoLog(
            time=t,
            readings=self.readings[start:stop],
            layout=self.layout,
            labels=None if self.labels is None else self.labels[start:stop],
            meta=dict(self.meta),
            channels=channels,
            channel_time=ctime,
        )

    def __repr__(self) -> str:
        task = self.meta.get("task", "?")
        return (
            f"DemoLog({self.layout.name!r}, task={task!r}, {self.n_frames} frames x {self.n_sensors} sensors, "
            f"{self.duration:.2f} s)"
        )
