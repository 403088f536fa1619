"""The recording session of a synthetic prism-task demo (screw, writing).

One seed gives the subject, the device's pad errors and the random streams; the settings give
the rate, and the layout the instrumented object. Drawn in a fixed order, so the same seed and
settings give the same log.
"""

from __future__ import annotations

from typing import NamedTuple

from pbd.sensing.layout import SensorLayout
from pbd.synth.grasps import synth_layout
from pbd.synth.sensor_model import FlexiForceModel, PadErrors
from pbd.synth.settings import DemoSettings, resolve_settings
from pbd.synth.subject import Streams, Subject, streams

__all__ = ["PrismSession", "prism_session"]


class PrismSession(NamedTuple):
    """What a prism-task generator draws its demo from."""

    settings: DemoSettings
    layout: SensorLayout
    rate: float
    """Sampling rate [Hz]."""
    streams: Streams
    subject: Subject
    sensor: FlexiForceModel
    pads: PadErrors
    """The device's per-pad errors (fixed for the session)."""


def prism_session(
    seed: int,
    task: str,
    *,
    settings: DemoSettings | None,
    family: str | None,
    rate: float | None,
    layout: SensorLayout | None,
    sensor: FlexiForceModel | None,
) -> PrismSession:
    """The session of recording ``seed`` of prism task ``task``.

    Parameters
    ----------
    seed : int
        Subject/session seed.
    task : str
        The task name (in error messages about the layout).
    settings, family, rate
        Generator settings, or a family to draw them from; ``rate`` [Hz] overrides theirs
        (:func:`pbd.synth.settings.resolve_settings`).
    layout : SensorLayout or None
        The instrumented object (default Matsuo's prism; :func:`pbd.synth.grasps.synth_layout`).
    sensor : FlexiForceModel or None
        Pad model; default with the subject's noise level.

    Returns
    -------
    PrismSession
    """
    settings = resolve_settings(seed, settings, family, rate, device="prism")
    layout, rate = synth_layout(layout, settings.rate, task=task)
    st = streams(seed)
    subject = Subject.draw(seed, st.subject)
    if sensor is None:
        sensor = FlexiForceModel(noise_std=subject.noise_std)
    pads = sensor.draw_pads(layout.n_sensors, st.device)
    return PrismSession(settings, layout, rate, st, subject, sensor, pads)
