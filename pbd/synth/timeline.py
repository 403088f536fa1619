"""Protocol timelines and force trajectories: the scaffolding shared by the synthetic tasks.

A task lists its :class:`Phase` s (label, duration, protocol info), :func:`phase_bounds` turns
them into frame ranges at the device rate, contacts get activation profiles (T,) over those
frames in a :class:`ForceTrajectory`, and :func:`render_log` passes the true pad forces through
the sensor model into a :class:`~pbd.logs.DemoLog` with per-frame labels and the step list in meta.

Activation profiles (dimensionless multipliers of a contact's nominal force) are built from
:func:`smoothstep` ramps, slow drifts and :func:`tremor`, then smoothed by :func:`human_lowpass`
(zero-phase 2nd-order Butterworth at 4 Hz: human grip force has no sharp corners).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy import signal

from pbd.logs.demo_log import DemoLog
from pbd.sensing.layout import SensorLayout
from pbd.synth.sensor_model import FlexiForceModel, PadErrors, session_artefacts
from pbd.synth.settings import DemoSettings, annotate_bounds, settings_rng
from pbd.synth.subject import Subject

__all__ = [
    "ForceTrajectory",
    "Phase",
    "human_lowpass",
    "phase_bounds",
    "render_log",
    "smoothstep",
    "tremor",
]

HUMAN_FORCE_BANDWIDTH = 4.0
"""Cut-off [Hz] of the zero-phase low-pass applied to activation profiles."""


@dataclass
class Phase:
    """One labelled phase of a protocol.

    Attributes
    ----------
    label : str
        Ground-truth label of its frames.
    duration : float
        Nominal duration [s] (frame counts follow from cumulative rounding at the rate).
    info : dict
        JSON-able protocol details kept in ``meta["steps"]`` (paper step number, faces, ...).
    """

    label: str
    duration: float
    info: dict[str, Any] = field(default_factory=dict)


def phase_bounds(phases: list[Phase], rate: float) -> NDArray[np.int64]:
    """(P+1,) frame boundaries: phase p covers frames ``bounds[p]:bounds[p+1]`` (each >= 1 frame)."""
    ends = np.rint(np.cumsum([p.duration for p in phases]) * rate).astype(np.int64)
    bounds = np.concatenate([[0], ends])
    for i in range(1, bounds.size):  # every phase at least one frame
        bounds[i] = max(bounds[i], bounds[i - 1] + 1)
    return bounds


def smoothstep(u: NDArray[np.float64]) -> NDArray[np.float64]:
    """``3u^2 - 2u^3`` on u clipped to [0, 1]: a ramp with zero slope at both ends."""
    v = np.clip(u, 0.0, 1.0)
    return v * v * (3.0 - 2.0 * v)


def tremor(n: int, rate: float, rng: np.random.Generator, tau: float = 0.06) -> NDArray[np.float64]:
    """(n,) unit-variance coloured noise (AR(1), correlation time ``tau`` [s]) for force tremor."""
    alpha = float(np.exp(-1.0 / (rate * tau)))
    e = rng.normal(0.0, 1.0, n) * np.sqrt(1.0 - alpha**2)
    x = signal.lfilter([1.0], [1.0, -alpha], e)
    return np.asarray(x, dtype=np.float64)


def human_lowpass(x: NDArray[np.float64], rate: float, cutoff: float = HUMAN_FORCE_BANDWIDTH) -> NDArray[np.float64]:
    """Zero-phase low-pass along axis 0 (T, ...) -> (T, ...)."""
    if x.shape[0] < 16:
        return x
    b, a = signal.butter(2, cutoff / (rate / 2.0))
    return np.asarray(signal.filtfilt(b, a, x, axis=0), dtype=np.float64)


class ForceTrajectory:
    """True pad forces as a sum of contacts: ``F(t) = sum_c a_c(t) P_c`` ((T, N) [N]).

    ``P_c`` (N,) is a contact's pad footprint at its nominal force, ``a_c`` (T,) its activation.
    """

    def __init__(self, n_frames: int, n_pads: int) -> None:
        self.n_frames = n_frames
        self.n_pads = n_pads
        self._footprints: list[NDArray[np.float64]] = []
        self._activations: list[NDArray[np.float64]] = []
        self._starts: list[int] = []

    def add(self, footprint: NDArray[np.float64], activation: NDArray[np.float64], start: int = 0) -> None:
        """Add a contact: footprint (N,) [N] and activation (L,) (dimensionless, >= 0).

        The activation is of frames ``start : start + L`` (zero elsewhere; give a few zero frames
        of margin at both ends so the smoothing can spread).
        """
        self._footprints.append(np.asarray(footprint, dtype=np.float64))
        self._activations.append(np.asarray(activation, dtype=np.float64))
        self._starts.append(int(start))

    def pad_forces(self, rate: float) -> NDArray[np.float64]:
        """(T, N) true normal force per pad [N], activations smoothed by :func:`human_lowpass`."""
        out = np.zeros((self.n_frames, self.n_pads))
        for fp, act, start in zip(self._footprints, self._activations, self._starts, strict=True):
            a = np.maximum(human_lowpass(act, rate), 0.0)
            lo, hi = max(start, 0), min(start + a.size, self.n_frames)
            if hi > lo:
                out[lo:hi] += a[lo - start : hi - start, None] * fp[None, :]
        return out


def render_log(
    *,
    task: str,
    seed: int,
    layout: SensorLayout,
    phases: list[Phase],
    bounds: NDArray[np.int64],
    forces: NDArray[np.float64],
    subject: Subject,
    sensor: FlexiForceModel,
    pads: PadErrors,
    noise_rng: np.random.Generator,
    rate: float,
    extra_meta: dict[str, Any] | None = None,
    settings: DemoSettings | None = None,
) -> DemoLog:
    """Sensor model + labels + meta -> a validated :class:`DemoLog`.

    ``settings`` (default :class:`DemoSettings`) adds the session's sensor artefacts
    (:func:`pbd.synth.sensor_model.session_artefacts`) before the pad model and places the labels
    as an annotator would (:func:`pbd.synth.settings.annotate_bounds`); ``meta["steps"]`` keep the
    generator's own switch frames. Non-default settings are recorded in ``meta["generator_settings"]``.
    """
    settings = DemoSettings() if settings is None else settings
    n = int(bounds[-1])
    time = np.arange(n, dtype=np.float64) / rate
    srng = settings_rng(seed, 1)
    forces = session_artefacts(
        forces,
        layout.positions,
        layout.normals,
        gain_spread=settings.gain_spread,
        zero_drift=settings.zero_drift,
        cross_talk=settings.cross_talk,
        rng=srng,
    )
    readings = sensor.apply(forces, pads, noise_rng)
    labels = np.empty(n, dtype=object)
    annotated = annotate_bounds(bounds, settings, rate, srng)
    for i, ph in enumerate(phases):
        labels[int(annotated[i]) : int(annotated[i + 1])] = ph.label
    steps = []
    for i, ph in enumerate(phases):
        i0, i1 = int(bounds[i]), int(bounds[i + 1])
        steps.append(
            {
                "index": i,
                "label": ph.label,
                **ph.info,
                "first_frame": i0,
                "last_frame": i1 - 1,
                "start": round(i0 / rate, 6),
                "end": round((i1 - 1) / rate, 6),
            }
        )
    meta: dict[str, Any] = {
        "device": layout.name,
        "task": task,
        "subject": subject.name,
        "source": f"pbd.synth {task} seed={seed}",
        "rate": float(rate),
        "seed": int(seed),
        "steps": steps,
        "subject_params": subject.to_dict(),
        "sensor_model": {
            "model": "FlexiForce (pbd.synth.sensor_model)",
            "saturation_N": sensor.saturation,
            "gain_error_max": sensor.gain_error,
            "nonlinearity_max": sensor.nonlinearity,
            "hysteresis_range": list(sensor.hysteresis_range),
            "offset_std_N": sensor.offset_std,
            "noise_std_N": round(sensor.noise_std, 6),
            "adc_bits": sensor.adc_bits,
        },
    }
    if extra_meta:
        meta.update(extra_meta)
    if not settings.is_default or settings.rate is not None:
        meta["generator_settings"] = settings.to_dict()
    log = DemoLog(time=time, readings=readings, layout=layout, labels=labels.astype(str), meta=meta)
    return log.validate(where=f"pbd.synth {task} seed={seed}")
