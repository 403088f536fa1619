"""Synthetic tactile-glove demonstrations of Faria's protocol (Ch. 5, Sec. 5.7), with ground truth.

Three tasks (registered by :mod:`pbd.synth` as ``glove-training``, ``mug-reorientation``,
``mug-displacement``), each ``fn(seed=0, **kw) -> DemoLog`` on :func:`pbd.sensing.tekscan_grip_glove`
at 500 Hz, readings as 8-bit counts (integers 0..255 stored as float64), labels ``"P1".."P7"``:

* :func:`glove_training` — Sec. 5.7.2: five runs of each of the seven grasp primitives, back to back
  (P1 x 5, P2 x 5, ..., P7 x 5), each run ~1.5 s: contact builds up, is held, and is released;
  ``meta["runs"]`` lists ``{"label", "run", "start", "end"}`` (times [s] of first/last frame).
* :func:`mug_reorientation` — Task I: P7 (reach), then ``n_cycles`` cycles of grasping with a
  precision pinch P1, turning with a three-finger precision grasp P5, and releasing (P7).
* :func:`mug_displacement` — Task II: P7 (reach), a cylindrical power grasp P3 (grasp, lift,
  hold), then P5 (put the mug down, steadied by the finger tips and palm).

``meta["phases"]`` of the mug tasks lists the ground-truth phases like ``meta["runs"]``.

The contact signatures (:data:`PRIMITIVE_SIGNATURES`) follow the thesis: P1 and P5 are precision
grasps on the distal segments of thumb, index and middle finger (Sec. 5.7.3), P3 and P5 recruit the
palm and the finger surfaces with more intensity; P2, P4 and P6 are the other grasps of Fig. 5.5
(lateral pinch, hook, five-finger spherical grasp); P7 is no contact. Each region of a signature is
NotActive (N), LowActive (L) or HighActive (H), and the synthetic region means are drawn so that
they usually but not always land in that level:

* subject (seed): overall grip gain U(0.85, 1.15); per primitive and region a nominal intensity
  (H: U(205, 240) counts, L: U(45, 150)); a contact patch centre and size per primitive and region
  (a Gaussian bump over the patch's sensels: partial contact); with probability 0.08 a region that
  the signature leaves N is touched lightly (U(15, 40) counts) by this subject for that primitive;
* run / phase: intensity x lognormal(0, 0.07), patch centre jitter, onset 80-200 ms, release
  80-150 ms, grasp-to-grasp cross-fade 150 ms (label switches at its middle), force tremor
  (1 % at 6-10 Hz) and slow region-wise drift (3 %, knots every 250 ms);
* elements: band-limited noise on loaded elements (N(0, 1) counts every 20 ms, linearly
  interpolated: the film and readout are slower than the scan), rare 20 ms flickers of 1-3
  counts on unloaded ones, saturation at 255 and rounding to integers (8-bit quantisation).
  (White per-frame noise would make every frame new and the 8-bit logs incompressible.)

The same seed is the same subject in all three tasks (train on one subject, test on another to
see subject variation).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pbd.errors import ConfigError, unknown_choice
from pbd.logs.demo_log import DemoLog
from pbd.sensing.glove import FARIA_REGIONS, GLOVE_RATE_HZ, GLOVE_SATURATION, tekscan_grip_glove
from pbd.sensing.layout import Calibration, SensorLayout
from pbd.synth.settings import DemoSettings, resolve_settings, settings_rng

__all__ = [
    "GRASP_PRIMITIVES",
    "NONCONTACT_PRIMITIVE",
    "PRIMITIVE_DESCRIPTIONS",
    "PRIMITIVE_SIGNATURES",
    "glove_training",
    "mug_displacement",
    "mug_reorientation",
]

GRASP_PRIMITIVES: tuple[str, ...] = ("P1", "P2", "P3", "P4", "P5", "P6", "P7")
"""Faria's seven grasp primitives (eq. 5.4)."""
NONCONTACT_PRIMITIVE = "P7"
"""Primitive 7: the hand does not touch the object."""

PRIMITIVE_DESCRIPTIONS: dict[str, str] = {
    "P1": "precision pinch: thumb and index tips, middle tip assisting",
    "P2": "lateral pinch: thumb tip against the side of the index finger",
    "P3": "cylindrical power grasp: palm and the proximal/middle finger segments",
    "P4": "hook grasp: four fingers' middle and distal segments, no thumb or palm",
    "P5": "three-finger precision grasp with palm support: thumb, index, middle tips firm, palm light",
    "P6": "five-finger spherical grasp: all five tips firm, middle segments light",
    "P7": "no contact",
}

_H, _L = "H", "L"
PRIMITIVE_SIGNATURES: dict[str, dict[str, str]] = {
    "P1": {"thumb_distal": _H, "index_distal": _H, "middle_distal": _L},
    "P2": {"thumb_distal": _H, "index_middle": _H, "index_distal": _L, "index_proximal": _L},
    "P3": {
        "palm": _H,
        "thumb_proximal": _H,
        "thumb_distal": _L,
        "index_proximal": _H,
        "middle_proximal": _H,
        "ring_proximal": _H,
        "little_proximal": _L,
        "index_middle": _H,
        "middle_middle": _H,
        "ring_middle": _L,
        "little_middle": _L,
        "index_distal": _L,
        "middle_distal": _L,
        "ring_distal": _L,
    },
    "P4": {
        "index_middle": _H,
        "middle_middle": _H,
        "ring_middle": _H,
        "little_middle": _L,
        "index_distal": _L,
        "middle_distal": _L,
        "ring_distal": _L,
        "little_distal": _L,
        "index_proximal": _L,
        "middle_proximal": _L,
    },
    "P5": {
        "thumb_distal": _H,
        "index_distal": _H,
        "middle_distal": _H,
        "ring_distal": _L,
        "index_middle": _L,
        "middle_middle": _L,
        "thumb_proximal": _L,
        "palm": _L,
    },
    "P6": {
        "thumb_distal": _H,
        "index_distal": _H,
        "middle_distal": _H,
        "ring_distal": _H,
        "little_distal": _H,
        "index_middle": _L,
        "middle_middle": _L,
        "ring_middle": _L,
        "little_middle": _L,
    },
    "P7": {},
}
"""Region -> nominal level ("H" HighActive, "L" LowActive) of each primitive; unlisted regions are N."""

_TRAINING_RUNS = 5
_RUN_DURATION = (1.3, 1.7)  # [s]
_ONSET = (0.08, 0.20)  # [s]
_RELEASE = (0.08, 0.15)  # [s]
_CROSSFADE = 0.15  # [s]
_HIGH = (205.0, 240.0)
_LOW = (45.0, 150.0)
_INCIDENTAL = (15.0, 40.0)
_P_INCIDENTAL = 0.08
_NOISE = 1.0  # counts
_TREMOR = 0.01  # relative amplitude
_DRIFT = 0.03  # relative std of the slow drift
_SPIKE_P = 0.0002  # per frame and unloaded element
_SPIKE_FRAMES = 10  # flicker duration [frames]
_NOISE_PERIOD = 0.02  # [s]
_SUBJECT_STREAM = 0x61_0E  # rng stream of the subject parameters
_GLOVE_MAKE_STREAM = 0x6C0E  # rng stream of another glove make's layout
_TASK_STREAM = {"glove-training": 1, "mug-reorientation": 2, "mug-displacement": 3}


@dataclass(frozen=True)
class _Subject:
    """Per-subject parameters: nominal region intensities and contact patches per primitive."""

    intensity: dict[str, NDArray[np.float64]]  # primitive -> (R,) nominal region means [counts]
    patch_centre: dict[str, NDArray[np.float64]]  # primitive -> (R, 2) centre within the patch, in [-.5, .5]
    patch_size: dict[str, NDArray[np.float64]]  # primitive -> (R,) bump sigma relative to the patch


def _make_subject(seed: int) -> _Subject:
    rng = np.random.default_rng([int(seed), _SUBJECT_STREAM])
    gain = rng.uniform(0.85, 1.15)
    intensity, centre, size = {}, {}, {}
    for p in GRASP_PRIMITIVES:
        sig = PRIMITIVE_SIGNATURES[p]
        hi = rng.uniform(*_HIGH, len(FARIA_REGIONS))
        lo = rng.uniform(*_LOW, len(FARIA_REGIONS))
        touch = rng.uniform(*_INCIDENTAL, len(FARIA_REGIONS)) * (rng.random(len(FARIA_REGIONS)) < _P_INCIDENTAL)
        m = np.array(
            [
                hi[i] * gain if sig.get(r) == _H else lo[i] * gain if sig.get(r) == _L else touch[i]
                for i, r in enumerate(FARIA_REGIONS)
            ]
        )
        intensity[p] = m if sig else np.zeros(len(FARIA_REGIONS))
        centre[p] = rng.uniform(-0.3, 0.3, (len(FARIA_REGIONS), 2))
        size[p] = rng.uniform(0.25, 0.6, len(FARIA_REGIONS))
    return _Subject(intensity, centre, size)


def _patch_coords(layout: SensorLayout) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """Region index (N,) of each element and its position within its patch (N, 2), each in [-.5, .5]."""
    reg = np.array([FARIA_REGIONS.index(r) for r in layout.regions])
    uv = np.zeros((layout.n_sensors, 2))
    for idx in layout.region_indices().values():
        p = layout.positions[idx, :2] - layout.positions[idx, :2].mean(axis=0)
        # principal axes of the patch: long axis first
        _, _, vt = np.linalg.svd(p, full_matrices=False)
        q = p @ vt.T
        span = np.ptp(q, axis=0)
        uv[idx] = q / np.where(span > 0, span, 1.0)
    return reg, uv


def _plateau(
    subject: _Subject, prim: str, reg: NDArray[np.int64], uv: NDArray[np.float64], rng: np.random.Generator
) -> NDArray[np.float64]:
    """Element values (N,) [counts, unclipped] of one occurrence of a held grasp."""
    m = subject.intensity[prim] * rng.lognormal(0.0, 0.07, len(FARIA_REGIONS))
    if not m.any():
        return np.zeros(reg.size)
    c = subject.patch_centre[prim] + rng.normal(0.0, 0.08, (len(FARIA_REGIONS), 2))
    s = subject.patch_size[prim]
    d2 = np.sum((uv - c[reg]) ** 2, axis=1)
    bump = np.exp(-0.5 * d2 / s[reg] ** 2)
    # normalise each region's bump to mean 1, then flatten it for high intensities (a firm grasp
    # loads the whole segment; a light one a patch of it)
    means = np.bincount(reg, bump, minlength=len(FARIA_REGIONS)) / np.bincount(reg, minlength=len(FARIA_REGIONS))
    bump = bump / means[reg]
    beta = np.clip(1.0 - m / 260.0, 0.15, 0.85)
    w = (1.0 - beta[reg]) + beta[reg] * bump
    return m[reg] * w


def _smoothstep(x: NDArray[np.float64]) -> NDArray[np.float64]:
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def _render(
    phases: list[tuple[str, float]],
    seed: int,
    task: str,
    *,
    isolated: bool,
    settings: DemoSettings | None = None,
) -> DemoLog:
    """Synthesize a log of consecutive ``(label, duration [s])`` phases.

    ``isolated``: every phase is a separate run that starts and ends without contact (training);
    otherwise consecutive grasps cross-fade into each other. ``settings`` (default: the
    embedded demos') give the rate, the onset range, the annotator and the glove layout.
    """
    settings = DemoSettings() if settings is None else settings
    rate = GLOVE_RATE_HZ if settings.rate is None else float(settings.rate)
    layout = tekscan_grip_glove()
    rng = np.random.default_rng([int(seed), _TASK_STREAM[task]])
    reg, uv = _patch_coords(layout)
    bounds = np.concatenate(([0.0], np.cumsum([d for _, d in phases])))
    t = np.arange(round(bounds[-1] * rate)) / rate
    labels, records = _phase_labels(phases, bounds, t)
    plateaus, env = _contact_envelopes(phases, bounds, t, _make_subject(seed), (reg, uv), rng, settings, isolated)
    clean = (env @ plateaus) * _hand_modulation(t, reg, rng)
    readings = _readout(clean, t, rate, rng)
    if settings.label_jitter > 0 or settings.label_bias > 0:
        labels = _annotate(labels, t, settings, settings_rng(seed, 3))
    if settings.glove_layout != "faria":
        layout, columns = other_glove(int(settings.glove_layout.removeprefix("other")))
        readings = readings[:, columns]
    if isolated:
        for i, r in enumerate(records):
            r["run"] = i % _TRAINING_RUNS
    meta: dict[str, Any] = {
        "device": layout.name,
        "task": task,
        "subject": f"synthetic-subject-{int(seed)}",
        "source": f"pbd.synth.glove_tasks (seed={int(seed)})",
        "rate": float(rate),
        "seed": int(seed),
        "protocol": "Faria Ch. 5, Sec. 5.7",
        "runs" if isolated else "phases": records,
    }
    if not settings.is_default or settings.rate is not None:
        meta["generator_settings"] = settings.to_dict()
    return DemoLog(time=t, readings=readings, layout=layout, labels=labels, meta=meta)


def _phase_labels(
    phases: list[tuple[str, float]], bounds: NDArray[np.float64], t: NDArray[np.float64]
) -> tuple[NDArray[np.str_], list[dict[str, Any]]]:
    """Generator labels (T,) switching at the phase bounds [s], and ``{label, start, end}`` per phase."""
    labels = np.empty(t.size, dtype="<U2")
    records: list[dict[str, Any]] = []
    for k, (lab, _) in enumerate(phases):
        s, e = bounds[k], bounds[k + 1]
        inside = (t >= s) & (t < e) if k < len(phases) - 1 else t >= s
        labels[inside] = lab
        idx = np.flatnonzero(inside)
        records.append({"label": lab, "start": float(t[idx[0]]), "end": float(t[idx[-1]])})
    return labels, records


def _contact_envelopes(
    phases: list[tuple[str, float]],
    bounds: NDArray[np.float64],
    t: NDArray[np.float64],
    subject: _Subject,
    patches: tuple[NDArray[np.int64], NDArray[np.float64]],
    rng: np.random.Generator,
    settings: DemoSettings,
    isolated: bool,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Held element values per phase (P, N) [counts] and each phase's envelope over time (T, P) in [0, 1].

    A grasp that follows or precedes no contact (or every run when ``isolated``) rises over the
    onset range of ``settings`` from its start and falls over the release range to its end;
    consecutive grasps cross-fade over :data:`_CROSSFADE` centred on their switch.
    """
    reg, uv = patches
    plateaus = np.zeros((len(phases), reg.size))
    env = np.zeros((t.size, len(phases)))
    for k, (lab, _) in enumerate(phases):
        if lab == NONCONTACT_PRIMITIVE:
            continue
        s, e = bounds[k], bounds[k + 1]
        plateaus[k] = _plateau(subject, lab, reg, uv, rng)
        prev_grasp = not isolated and k > 0 and phases[k - 1][0] != NONCONTACT_PRIMITIVE
        next_grasp = not isolated and k + 1 < len(phases) and phases[k + 1][0] != NONCONTACT_PRIMITIVE
        if prev_grasp:
            r0, r1 = s - 0.5 * _CROSSFADE, s + 0.5 * _CROSSFADE
        else:
            r0, r1 = s, s + rng.uniform(*settings.glove_onset)
        if next_grasp:
            f0, f1 = e - 0.5 * _CROSSFADE, e + 0.5 * _CROSSFADE
        else:
            f1 = e
            f0 = e - rng.uniform(*_RELEASE)
        env[:, k] = _smoothstep((t - r0) / (r1 - r0)) * (1.0 - _smoothstep((t - f0) / (f1 - f0)))
    return plateaus, env


def _hand_modulation(t: NDArray[np.float64], reg: NDArray[np.int64], rng: np.random.Generator) -> NDArray[np.float64]:
    """Relative grip variation (T, N): global force tremor times slow region-wise drift."""
    f = rng.uniform(6.0, 10.0)
    tremor = 1.0 + _TREMOR * np.sin(2 * np.pi * f * t + rng.uniform(0, 2 * np.pi))
    knots = np.arange(0.0, t[-1] + 0.5, 0.25)
    drift = np.stack(
        [np.interp(t, knots, rng.normal(0.0, _DRIFT, knots.size)) for _ in FARIA_REGIONS], axis=1
    )  # (T, R)
    return tremor[:, None] * (1.0 + drift[:, reg])


def _readout(
    clean: NDArray[np.float64], t: NDArray[np.float64], rate: float, rng: np.random.Generator
) -> NDArray[np.float64]:
    """8-bit readings (T, N) of element loads ``clean`` (T, N) [counts]: film noise, flickers, saturation."""
    loaded = clean > 0.5
    # element noise: band-limited (the film's response and the readout filter are slower than
    # the 500 Hz scan): independent N(0, _NOISE) values every _NOISE_PERIOD, linearly interpolated
    nk = int(np.ceil(t[-1] / _NOISE_PERIOD)) + 2
    knot_noise = rng.normal(0.0, _NOISE, (nk, clean.shape[1]))
    pos = t / _NOISE_PERIOD
    i0 = np.minimum(pos.astype(np.int64), nk - 2)
    frac = (pos - i0)[:, None]
    noise = (1.0 - frac) * knot_noise[i0] + frac * knot_noise[i0 + 1]
    noisy = clean + loaded * noise
    # unloaded elements: rare short flickers of 1-3 counts
    spike_start = (~loaded) & (rng.random(clean.shape) < _SPIKE_P * (GLOVE_RATE_HZ / rate))
    spikes = np.zeros(clean.shape)
    spikes[spike_start] = rng.integers(1, 4, int(spike_start.sum()))
    width = max(1, round(_SPIKE_FRAMES * rate / GLOVE_RATE_HZ))
    c = np.cumsum(np.concatenate([np.zeros((1, clean.shape[1])), spikes]), axis=0)
    held = c[width:] - c[:-width]
    noisy += np.concatenate([c[1:width], held])[: clean.shape[0]] * (~loaded)
    return np.clip(np.rint(noisy), 0.0, GLOVE_SATURATION)


def _annotate(
    labels: NDArray[np.str_], t: NDArray[np.float64], settings: DemoSettings, rng: np.random.Generator
) -> NDArray[np.str_]:
    """Labels (T,) with every switch moved by N(label_bias, label_jitter) [s], as an annotator places them."""
    change = np.flatnonzero(labels[1:] != labels[:-1]) + 1
    if change.size == 0:
        return labels
    rate = 1.0 / float(np.median(np.diff(t))) if t.size > 1 else 1.0
    bounds = np.concatenate([[0], change, [labels.size]])
    shift = np.rint(rng.normal(settings.label_bias, settings.label_jitter, change.size) * rate).astype(np.int64)
    new = bounds.copy()
    for i in range(1, bounds.size - 1):
        new[i] = min(max(bounds[i] + shift[i - 1], new[i - 1] + 1), bounds[i + 1] - 1)
    out = labels.copy()
    for i in range(bounds.size - 1):
        out[new[i] : new[i + 1]] = labels[bounds[i]]
    return out


def other_glove(make: int) -> tuple[SensorLayout, NDArray[np.int64]]:
    """Layout of glove make number ``make`` (>= 1; the same number is the same glove for every subject).

    Returns ``(layout, columns)`` with ``columns`` (N',) the elements of Faria's 360-element layout
    it keeps, in its own order.

    Every region keeps 40-100 % of its elements (at least 2, a random subset), the regions are
    stored in a random order and named ``"zone{k:02d}"`` (k = position in that order), the
    elements ``"zone{k:02d}_{j:02d}"``. Geometry, normals and per-element gains are the kept
    elements' own.
    """
    rng = np.random.default_rng([int(make), _GLOVE_MAKE_STREAM])
    base = tekscan_grip_glove()
    idx = base.region_indices()
    order = rng.permutation(len(FARIA_REGIONS))
    columns: list[NDArray[np.int64]] = []
    names: list[str] = []
    regions: list[str] = []
    for k, r in enumerate(order):
        el = np.asarray(idx[FARIA_REGIONS[int(r)]], dtype=np.int64)
        keep = max(2, round(el.size * rng.uniform(0.4, 1.0)))
        sel = np.sort(rng.choice(el, size=min(keep, el.size), replace=False))
        columns.append(sel)
        zone = f"zone{k:02d}"
        names += [f"{zone}_{j:02d}" for j in range(sel.size)]
        regions += [zone] * sel.size
    cols = np.concatenate(columns)
    gain = np.asarray(base.calibration.gain)[cols] if base.calibration is not None else None
    obj = dict(base.object or {})
    obj["regions"] = [f"zone{k:02d}" for k in range(len(order))]
    layout = SensorLayout(
        name=f"synthetic-glove-{int(make)}",
        names=tuple(names),
        positions=base.positions[cols],
        normals=base.normals[cols],
        regions=tuple(regions),
        reading_units=base.reading_units,
        saturation=base.saturation,
        torque_origin=np.zeros(3),
        calibration=None if gain is None else Calibration(gain=gain, offset=np.zeros(())),
        object=obj,
    )
    return layout, cols


def _check_kw(task: str, kw: dict[str, Any], allowed: tuple[str, ...] = ()) -> None:
    unknown = sorted(set(kw) - set(allowed))
    if unknown:
        raise ConfigError(unknown_choice("option", unknown, allowed, where=f"synth task {task!r}"))


def _settings(seed: int, task: str, kw: dict[str, Any], allowed: tuple[str, ...] = ()) -> DemoSettings:
    """Check the options of a glove task and resolve its generator settings (settings/family/rate)."""
    _check_kw(task, kw, (*allowed, "settings", "family", "rate"))
    return resolve_settings(seed, kw.get("settings"), kw.get("family"), kw.get("rate"), device="glove")


def glove_training(seed: int = 0, **kw: Any) -> DemoLog:
    """Training period of Sec. 5.7.2: 5 runs of each primitive P1..P7, back to back, ~1.5 s each.

    Returns
    -------
    DemoLog
        ~26k frames x 360 elements at 500 Hz, labels "P1".."P7", ``meta["runs"]`` the 35 runs.
    """
    settings = _settings(seed, "glove-training", kw)
    rng = np.random.default_rng([int(seed), _TASK_STREAM["glove-training"], 0])
    phases = [(p, float(rng.uniform(*_RUN_DURATION))) for p in GRASP_PRIMITIVES for _ in range(_TRAINING_RUNS)]
    return _render(phases, seed, "glove-training", isolated=True, settings=settings)


def mug_reorientation(seed: int = 0, **kw: Any) -> DemoLog:
    """Task I "mug reorientation": P7, then ``n_cycles`` (default 3) cycles P1 -> P5 -> P7.

    Phase durations [s] (per seed): reach U(1.0, 1.6), pinch U(0.9, 1.5), turn U(1.0, 1.6),
    release U(0.8, 1.3).
    """
    settings = _settings(seed, "mug-reorientation", kw, ("n_cycles",))
    n_cycles = int(kw.get("n_cycles", 3))
    if n_cycles < 1:
        raise ConfigError(f"synth task 'mug-reorientation': n_cycles must be >= 1, got {n_cycles}")
    rng = np.random.default_rng([int(seed), _TASK_STREAM["mug-reorientation"], 0])
    phases = [("P7", float(rng.uniform(1.0, 1.6)))]
    for _ in range(n_cycles):
        phases += [
            ("P1", float(rng.uniform(0.9, 1.5))),
            ("P5", float(rng.uniform(1.0, 1.6))),
            ("P7", float(rng.uniform(0.8, 1.3))),
        ]
    return _render(phases, seed, "mug-reorientation", isolated=False, settings=settings)


def mug_displacement(seed: int = 0, **kw: Any) -> DemoLog:
    """Task II "mug displacement/elevation": P7, then P3 (grasp, lift, hold), then P5 (put down).

    Phase durations [s] (per seed): reach U(1.0, 1.6), power grasp U(2.5, 3.5), put down U(1.5, 2.5).
    """
    settings = _settings(seed, "mug-displacement", kw)
    rng = np.random.default_rng([int(seed), _TASK_STREAM["mug-displacement"], 0])
    phases = [
        ("P7", float(rng.uniform(1.0, 1.6))),
        ("P3", float(rng.uniform(2.5, 3.5))),
        ("P5", float(rng.uniform(1.5, 2.5))),
    ]
    return _render(phases, seed, "mug-displacement", isolated=False, settings=settings)
