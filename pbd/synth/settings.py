"""Generator settings: what real recordings vary in beyond the subject, and families to draw them from.

A :class:`DemoSettings` fixes, for one synthetic recording, the parts of the demonstrator that the
subject (:mod:`pbd.synth.subject`) does not: the frame rate, the duration and shape of the
approach/release ramps, hold drift and tremor, the sensor's session artefacts (per-pad gains,
zero drift, cross-talk between neighbouring pads) and where a human annotator puts the label
boundaries. ``DemoSettings()`` is the demonstrator as it always was (33 Hz prism, 500 Hz glove,
smoothstep ramps of 0.2-0.5 s, no sensor artefacts beyond the datasheet, labels at the
generator's switch): the embedded demos are made with it and stay byte-identical.

A :class:`SettingsFamily` gives ranges; ``family.draw(seed)`` draws one recording's settings
from its own random stream (``[seed, 0x5E77]``: the subject, protocol, device and noise streams of
the seed are untouched). :data:`FAMILIES` holds named families whose ranges are **disjoint** where a
range is a number, so that segmentation methods tuned on ``"tune"`` can be reported on
``"heldout"`` (other seeds *and* other generator settings); ``"wide"`` is their union.

Ranges (uniform unless said; docs/synth.md):

========================  ==============================  ==============================
setting                   ``tune``                        ``heldout``
========================  ==============================  ==============================
prism rate [Hz]           20-60                           60-500 (log-uniform)
glove rate [Hz]           200-500                         50-200 (log-uniform)
approach/release [s]      0.1-0.5                         0.5-1.0
ramp shapes               linear, smoothstep              s-curve, overshoot
overshoot                 --                              5-25 % of the turning grip
hold drift                2-6 %                           6-12 %
tremor scale              0.7-1.3                         1.3-2.0
pad gain spread (sigma)   0-5 %                           5-15 %
pad zero drift [N]        0-0.05                          0.05-0.2
cross-talk                0-2 %                           2-6 %
annotator jitter [s]      0-0.05 (sd), bias ±0.03         0.05-0.15 (sd), bias ±0.08
glove onset [s]           0.05-0.2                        0.2-0.4
glove layout              Faria's 360 elements            glove make ``other1`` (below)
========================  ==============================  ==============================

Another glove make (``glove_layout="other<N>"``, the same glove for every seed): every region
keeps 40-100 % of its elements (at least 2), the regions are stored in a random order, and they get other names
(``"zone{k:02d}"``); the classifier is trained and applied on the same glove, as a user would.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pbd.errors import ConfigError, unknown_choice

__all__ = [
    "FAMILIES",
    "RAMP_SHAPES",
    "DemoSettings",
    "SettingsFamily",
    "annotate_bounds",
    "ramp",
    "resolve_settings",
    "settings_rng",
]

RAMP_SHAPES = ("smoothstep", "linear", "s-curve", "overshoot")
"""Shapes of an approach/release ramp (:func:`ramp`)."""

_SETTINGS_STREAM = 0x5E77


def ramp(u: NDArray[np.float64], shape: str) -> NDArray[np.float64]:
    """A rising ramp on u clipped to [0, 1] -> [0, 1] (0 at u <= 0, 1 at u >= 1).

    ``"smoothstep"``: 3u² - 2u³; ``"linear"``: u; ``"s-curve"``: a logistic of slope 10 rescaled to
    end exactly at 0 and 1 (slow start, steep middle, slow end); ``"overshoot"``: as smoothstep
    (the overshoot itself is added by the task after the ramp, see :class:`DemoSettings`).
    """
    v = np.clip(np.asarray(u, dtype=np.float64), 0.0, 1.0)
    if shape == "linear":
        return v
    if shape == "s-curve":
        lo, hi = 1.0 / (1.0 + math.exp(5.0)), 1.0 / (1.0 + math.exp(-5.0))
        return (1.0 / (1.0 + np.exp(-10.0 * (v - 0.5))) - lo) / (hi - lo)
    if shape in ("smoothstep", "overshoot"):
        return v * v * (3.0 - 2.0 * v)
    raise ConfigError(unknown_choice("ramp shape", shape, RAMP_SHAPES))


@dataclass(frozen=True)
class DemoSettings:
    """Generator settings of one recording (defaults: the demonstrator of the embedded demos).

    Attributes
    ----------
    rate : float or None
        Frame rate [Hz]; None: the device's (33 Hz prism, 500 Hz glove).
    transition : (float, float)
        Range [s] of the approach and release durations (screw), before clipping to it.
    ramp_shapes : tuple of str
        Shapes (:data:`RAMP_SHAPES`) an approach/release ramp is drawn from (one per grasp).
    overshoot : float
        With shape ``"overshoot"``: the grip overshoots the turning grip by this fraction at the
        start of the hold and settles within 0.4 s.
    hold_drift : float
        Relative amplitude of the slow drift of a held grip (screw; sinusoid of 4-8 s period).
    tremor_scale : float
        Multiplies the subject's tremor amplitude.
    gain_spread : float
        Sigma of a lognormal per-pad gain of this session (beyond the datasheet's ±2 %).
    zero_drift : float
        Amplitude [N] of each pad's slow zero drift over the recording (a random walk, rescaled).
    cross_talk : float
        Fraction of a pad's force read by each neighbouring pad of the same face (prism).
    label_jitter : float
        Sd [s] of where a human annotator puts each label boundary around the generator's switch.
    label_bias : float
        Systematic shift [s] of this annotator's boundaries (positive: late).
    glove_onset : (float, float)
        Range [s] of a glove grasp's onset (contact build-up).
    glove_layout : str
        ``"faria"`` (the 360-element layout) or ``"other<N>"``: glove make N (module docstring;
        the same N is the same glove for every subject).
    family : str
        Name of the family the settings were drawn from (``"default"`` if not drawn).
    """

    rate: float | None = None
    transition: tuple[float, float] = (0.2, 0.5)
    ramp_shapes: tuple[str, ...] = ("smoothstep",)
    overshoot: float = 0.0
    hold_drift: float = 0.05
    tremor_scale: float = 1.0
    gain_spread: float = 0.0
    zero_drift: float = 0.0
    cross_talk: float = 0.0
    label_jitter: float = 0.0
    label_bias: float = 0.0
    glove_onset: tuple[float, float] = (0.08, 0.20)
    glove_layout: str = "faria"
    family: str = "default"

    def __post_init__(self) -> None:
        if self.rate is not None and not (math.isfinite(self.rate) and 1.0 <= self.rate <= 10000.0):
            raise ConfigError(f"synth settings: rate must be a frame rate in [1, 10000] Hz, got {self.rate!r}")
        lo, hi = self.transition
        if not (0 < lo <= hi <= 10):
            raise ConfigError(f"synth settings: transition must be 0 < lo <= hi <= 10 s, got {self.transition!r}")
        bad = [s for s in self.ramp_shapes if s not in RAMP_SHAPES]
        if bad or not self.ramp_shapes:
            raise ConfigError(f"synth settings: ramp_shapes must be some of {list(RAMP_SHAPES)}, got {bad}")
        g = self.glove_layout
        if not (g == "faria" or (g.startswith("other") and g[5:].isdigit() and int(g[5:]) >= 1)):
            raise ConfigError(f"synth settings: glove_layout must be 'faria' or 'other<N>' (N >= 1), got {g!r}")
        for name in ("overshoot", "hold_drift", "tremor_scale", "gain_spread", "zero_drift", "cross_talk"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ConfigError(f"synth settings: {name} must be a finite number >= 0, got {v!r}")

    @property
    def is_default(self) -> bool:
        """True for the settings of the embedded demos (the task then writes no settings meta)."""
        return self == DemoSettings(rate=self.rate)

    def to_dict(self) -> dict[str, Any]:
        """JSON-able summary (``meta["generator_settings"]``)."""
        d = asdict(self)
        return {
            k: (list(v) if isinstance(v, tuple) else (round(v, 6) if isinstance(v, float) else v)) for k, v in d.items()
        }


def _u(rng: np.random.Generator, lo: float, hi: float, log: bool = False) -> float:
    if log:
        return float(math.exp(rng.uniform(math.log(lo), math.log(hi))))
    return float(rng.uniform(lo, hi))


@dataclass(frozen=True)
class SettingsFamily:
    """Ranges of :class:`DemoSettings`; :meth:`draw` gives one recording's settings."""

    name: str
    prism_rate: tuple[float, float]
    glove_rate: tuple[float, float]
    transition: tuple[float, float]
    ramp_shapes: tuple[str, ...]
    overshoot: tuple[float, float]
    hold_drift: tuple[float, float]
    tremor_scale: tuple[float, float]
    gain_spread: tuple[float, float]
    zero_drift: tuple[float, float]
    cross_talk: tuple[float, float]
    label_jitter: tuple[float, float]
    label_bias: float
    glove_onset: tuple[float, float]
    glove_layout: str

    def draw(self, seed: int, *, device: str = "prism") -> DemoSettings:
        """Settings of recording ``seed`` (``device`` "prism" or "glove" picks the rate range)."""
        rng = settings_rng(seed, 0)
        rates = self.prism_rate if device == "prism" else self.glove_rate
        rate = round(_u(rng, *rates, log=rates[1] / rates[0] > 3), 3)
        a = _u(rng, *self.transition)
        b = _u(rng, *self.transition)
        n_shapes = int(rng.integers(1, len(self.ramp_shapes) + 1))
        shapes = tuple(sorted(rng.choice(self.ramp_shapes, size=n_shapes, replace=False).tolist()))
        o0, o1 = sorted((_u(rng, *self.glove_onset), _u(rng, *self.glove_onset)))
        return DemoSettings(
            rate=rate,
            transition=(min(a, b), max(a, b)),
            ramp_shapes=shapes,
            overshoot=_u(rng, *self.overshoot) if "overshoot" in shapes else 0.0,
            hold_drift=_u(rng, *self.hold_drift),
            tremor_scale=_u(rng, *self.tremor_scale),
            gain_spread=_u(rng, *self.gain_spread),
            zero_drift=_u(rng, *self.zero_drift),
            cross_talk=_u(rng, *self.cross_talk),
            label_jitter=_u(rng, *self.label_jitter),
            label_bias=_u(rng, -self.label_bias, self.label_bias),
            glove_onset=(o0, o1),
            glove_layout=self.glove_layout,
            family=self.name,
        )


FAMILIES: dict[str, SettingsFamily] = {
    "tune": SettingsFamily(
        name="tune",
        prism_rate=(20.0, 60.0),
        glove_rate=(200.0, 500.0),
        transition=(0.1, 0.5),
        ramp_shapes=("linear", "smoothstep"),
        overshoot=(0.0, 0.0),
        hold_drift=(0.02, 0.06),
        tremor_scale=(0.7, 1.3),
        gain_spread=(0.0, 0.05),
        zero_drift=(0.0, 0.05),
        cross_talk=(0.0, 0.02),
        label_jitter=(0.0, 0.05),
        label_bias=0.03,
        glove_onset=(0.05, 0.2),
        glove_layout="faria",
    ),
    "heldout": SettingsFamily(
        name="heldout",
        prism_rate=(60.0, 500.0),
        glove_rate=(50.0, 200.0),
        transition=(0.5, 1.0),
        ramp_shapes=("overshoot", "s-curve"),
        overshoot=(0.05, 0.25),
        hold_drift=(0.06, 0.12),
        tremor_scale=(1.3, 2.0),
        gain_spread=(0.05, 0.15),
        zero_drift=(0.05, 0.2),
        cross_talk=(0.02, 0.06),
        label_jitter=(0.05, 0.15),
        label_bias=0.08,
        glove_onset=(0.2, 0.4),
        glove_layout="other1",
    ),
    "wide": SettingsFamily(
        name="wide",
        prism_rate=(20.0, 500.0),
        glove_rate=(50.0, 500.0),
        transition=(0.1, 1.0),
        ramp_shapes=RAMP_SHAPES,
        overshoot=(0.05, 0.25),
        hold_drift=(0.02, 0.12),
        tremor_scale=(0.7, 2.0),
        gain_spread=(0.0, 0.15),
        zero_drift=(0.0, 0.2),
        cross_talk=(0.0, 0.06),
        label_jitter=(0.0, 0.15),
        label_bias=0.08,
        glove_onset=(0.05, 0.4),
        glove_layout="other2",
    ),
}
"""Named families: ``tune`` and ``heldout`` have disjoint numeric ranges and ramp shapes; ``wide`` is both."""


def resolve_settings(
    seed: int, settings: DemoSettings | None, family: str | None, rate: float | None, *, device: str
) -> DemoSettings:
    """The settings a task uses: given ``settings``, or drawn from ``family``, then ``rate`` overrides."""
    if settings is not None and family is not None:
        raise ConfigError("synth: give settings or family, not both")
    if family is not None:
        if family not in FAMILIES:
            raise ConfigError(unknown_choice("settings family", family, FAMILIES, where="synth"))
        settings = FAMILIES[family].draw(seed, device=device)
    settings = settings if settings is not None else DemoSettings()
    if not isinstance(settings, DemoSettings):
        raise ConfigError(f"synth: settings must be a DemoSettings, got {type(settings).__name__}")
    if rate is not None:
        if not (isinstance(rate, int | float) and math.isfinite(rate) and rate > 0):
            raise ConfigError(f"synth: rate must be a positive frame rate [Hz], got {rate!r}")
        settings = replace(settings, rate=float(rate))
    return settings


def annotate_bounds(
    bounds: NDArray[np.int64], settings: DemoSettings, rate: float, rng: np.random.Generator
) -> NDArray[np.int64]:
    """Label boundaries (P+1,) as a human annotator places them.

    Each inner boundary is moved by N(label_bias, label_jitter) seconds and kept strictly
    increasing (every phase >= 1 frame).
    """
    b = np.asarray(bounds, dtype=np.int64).copy()
    if settings.label_jitter == 0 and settings.label_bias == 0:
        return b
    shift = rng.normal(settings.label_bias, settings.label_jitter, b.size - 2) if b.size > 2 else np.zeros(0)
    inner = np.rint(b[1:-1] + shift * rate).astype(np.int64)
    for i in range(inner.size):
        lo = (b[0] if i == 0 else inner[i - 1]) + 1
        hi = b[i + 2] - 1
        inner[i] = min(max(inner[i], lo), max(hi, lo))
    b[1:-1] = inner
    return b


def settings_rng(seed: int, stream: int) -> np.random.Generator:
    """A generator for the settings' own randomness of recording ``seed``.

    It is independent of the subject, protocol, device and noise streams, which the default
    settings leave untouched.
    """
    return np.random.default_rng([int(seed), _SETTINGS_STREAM, int(stream)])


def settings_fields() -> list[str]:
    """Names of the :class:`DemoSettings` fields."""
    return [f.name for f in fields(DemoSettings)]
