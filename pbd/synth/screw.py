"""The screw manipulation task of Matsuo et al. 2009, Sec. IV-A, with ground-truth labels.

Protocol (paper's numbering): 1) noncontact; 2) rotating the device clockwise; 3) noncontact;
4) repeat 2)–3) twice; 5) rotating counterclockwise; 6) noncontact; 7) repeat 5)–6) twice.
"He touches different parts of the device when he regrasps it in step 2) and 5)": every one of
the six rotations here holds the prism on a different base face (a random permutation of the six
faces, so the six regrasps are the same hand shape turned by different multiples of 60°).

Labels, in order: ``noncontact``, then per rotation ``approach``, ``clockwise`` or
``counterclockwise``, ``release``, ``noncontact``.

The grasp (:func:`screwdriver_grasp`) is a power grasp like a screwdriver handle: the palm on
the base face (two broad patches), the four fingers wrapping over faces +2 (middle phalanges)
and +3 (fingertips, opposite the palm) at heights one finger pitch apart, the thumb over faces
+5 (base) and +4 (tip). Only normal forces are measured (f_i = -F_i n_i), so turning shows as
(i) a higher grip than approach/release (the grip must carry the twisting friction), (ii) all
digits engaged, (iii) a twisting-stroke modulation in which fingers and thumb alternate, and
(iv) a direction-dependent share: clockwise loads the fingertips and upper fingers more,
counterclockwise the thumb and lower fingers (a modelling choice, documented in docs/synth.md).
Approach: the palm and thumb base touch first, the fingertips last, up to 45–70 % of the turning
grip; release: fingertips leave first. Durations (× subject tempo): noncontact 1.5–3 s,
rotation 2.5–4.5 s, approach and release 0.2–0.5 s.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from pbd.errors import ConfigError
from pbd.logs.demo_log import DemoLog
from pbd.sensing.layout import SensorLayout
from pbd.synth.grasps import Contact, Grasp
from pbd.synth.sensor_model import FlexiForceModel
from pbd.synth.session import prism_session
from pbd.synth.settings import DemoSettings, ramp, settings_rng
from pbd.synth.subject import Subject
from pbd.synth.timeline import ForceTrajectory, Phase, phase_bounds, render_log, smoothstep, tremor

__all__ = ["SCREW_LABELS", "SCREW_LABEL_GROUPS", "screw_task", "screwdriver_grasp"]

SCREW_LABELS = ("noncontact", "approach", "clockwise", "counterclockwise", "release")

SCREW_LABEL_GROUPS: dict[str, dict[str, str | None]] = {
    "K2": {
        "noncontact": "noncontact",
        "clockwise": "rotation",
        "counterclockwise": "rotation",
        "approach": None,
        "release": None,
    },
    "K3": {
        "noncontact": "noncontact",
        "clockwise": "rotation",
        "counterclockwise": "rotation",
        "approach": "approach/release",
        "release": "approach/release",
    },
}
"""The paper's interpretation of its 2- and 3-primitive segmentations (Fig. 8, 9) as label groups.
With K = 2 the paper's intuitive groups have no approach/release: those frames (a ramp from zero
to the turning grip) belong to neither, and are left out of a K = 2 score (None)."""

_FINGERS = ("index", "middle", "ring", "little")
_FINGER_SHARE = (1.0, 1.1, 0.85, 0.6)
_EARLY = ("palm_thenar", "palm_hypothenar", "thumb_base")
"""Contacts made first on approach and broken last on release."""

# direction-dependent load share of a rotation (multiplies the nominal force)
_DIRECTION_WEIGHT = {
    "clockwise": {"tip": 1.12, "thumb_tip": 0.9, "thumb_base": 1.0, "upper": 1.06, "lower": 0.94, "palm": 1.0},
    "counterclockwise": {"tip": 0.92, "thumb_tip": 1.12, "thumb_base": 1.08, "upper": 0.94, "lower": 1.06, "palm": 1.0},
}


def screwdriver_grasp(subject: Subject, z_centre: float = 0.0) -> Grasp:
    """The turning grasp of one subject (base face 0), nominal forces at full turning grip [N].

    Heights: fingers at ``z_centre + (1.5 - i) * finger_pitch`` (index on top, i = 0..3).
    """
    p = subject.finger_pitch
    g = subject.grip
    w = subject.weight
    contacts = [
        Contact("palm_thenar", 0, z_centre + 0.5 * p, 11.0 * g * w("palm"), spread=0.012),
        Contact("palm_hypothenar", 0, z_centre - 1.3 * p, 9.0 * g * w("palm"), spread=0.012),
        Contact("thumb_base", 5, z_centre + 0.3 * p, 6.0 * g * w("thumb"), spread=0.009),
        Contact("thumb_tip", 4, z_centre + 1.2 * p, 14.0 * g * w("thumb"), spread=0.006),
    ]
    for i, (finger, share) in enumerate(zip(_FINGERS, _FINGER_SHARE, strict=True)):
        z = z_centre + (1.5 - i) * p
        contacts.append(Contact(f"{finger}_middle", 2, z, 4.0 * share * g * w(finger), spread=0.006))
        contacts.append(Contact(f"{finger}_tip", 3, z, 5.5 * share * g * w(finger), spread=0.005))
    return Grasp("screwdriver", tuple(contacts))


def _direction_weight(contact: Contact, direction: str) -> float:
    table = _DIRECTION_WEIGHT[direction]
    d = contact.digit
    if d.startswith("palm"):
        return table["palm"]
    if d in ("thumb_tip", "thumb_base"):
        return table[d]
    finger = d.split("_", 1)[0]
    height = table["upper"] if finger in ("index", "middle") else table["lower"]
    return height * (table["tip"] if d.endswith("_tip") else 1.0)


def _jittered(grasp: Grasp, rng: np.random.Generator) -> Grasp:
    """A regrasp of the same hand shape: ±10 mm of height, ±10 % of grip, ~1 mm per contact."""
    dz = rng.uniform(-0.010, 0.010)
    g = rng.uniform(0.9, 1.1)
    contacts = tuple(
        Contact(
            c.digit,
            c.face,
            c.z + dz + rng.normal(0.0, 0.0015),
            c.force * g,
            lateral=c.lateral + rng.normal(0.0, 0.001),
            spread=c.spread,
        )
        for c in grasp.contacts
    )
    return Grasp(grasp.name, contacts, grasp.base_face)


def screw_task(
    seed: int = 0,
    *,
    duration_scale: float = 1.0,
    repeats: int = 1,
    sensor: FlexiForceModel | None = None,
    layout: SensorLayout | None = None,
    settings: DemoSettings | None = None,
    family: str | None = None,
    rate: float | None = None,
) -> DemoLog:
    """Synthesize the screw task of Matsuo IV-A for subject ``seed``.

    Parameters
    ----------
    seed : int
        Subject/session seed (same seed -> identical log).
    duration_scale : float
        Multiplies every phase duration (> 0), e.g. 0.3 for a short test log.
    repeats : int
        Number of times the protocol's six rotations (steps 2-7) are performed (>= 1), each time
        on a new permutation of the faces; e.g. 80 for a one-hour benchmark log.
    layout : SensorLayout, optional
        The instrumented object (default Matsuo's prism, :func:`pbd.sensing.matsuo_prism`); any
        object-mounted layout: the grasps are placed on its object (:class:`pbd.synth.surface.GraspSurface`).
    rate : float, optional
        Sampling rate [Hz] (default the layout object's ``rate_hz``, else 33 Hz).
    sensor : FlexiForceModel, optional
        Pad model; default :class:`FlexiForceModel` with the subject session's noise level.
    settings : DemoSettings, optional
        Generator settings (rate, ramps, drift, sensor artefacts, annotator); default: the
        demonstrator of the embedded demos.
    family : str, optional
        Draw the settings from this family of :data:`pbd.synth.settings.FAMILIES` (per seed);
        ``rate`` overrides the settings' rate.

    Returns
    -------
    DemoLog
        60 readings [N] at 33 Hz (or ``rate``), labels in :data:`SCREW_LABELS`, ``meta["steps"]`` the phases with
        paper step, rotation number, base face and faces touched.
    """
    if not duration_scale > 0:
        raise ConfigError(f"synth task 'screw': duration_scale must be > 0, got {duration_scale!r}")
    if int(repeats) != repeats or repeats < 1:
        raise ConfigError(f"synth task 'screw': repeats must be an integer >= 1, got {repeats!r}")
    repeats = int(repeats)
    ses = prism_session(seed, "screw", settings=settings, family=family, rate=rate, layout=layout, sensor=sensor)
    settings, layout, rate, st, subject = ses.settings, ses.layout, ses.rate, ses.streams, ses.subject
    rngs = _Streams(st.protocol, settings_rng(seed, 2), st.noise)
    phases, regrasps = _screw_phases(subject, layout, repeats, duration_scale, settings, rngs.protocol)
    bounds = phase_bounds(phases, rate)
    forces = _regrasp_forces(regrasps, bounds, layout, subject, settings, rate, rngs)
    return render_log(
        task="screw",
        seed=seed,
        layout=layout,
        phases=phases,
        bounds=bounds,
        forces=forces,
        subject=subject,
        sensor=ses.sensor,
        pads=ses.pads,
        noise_rng=st.noise,
        rate=rate,
        settings=settings,
        extra_meta={
            "protocol": "Matsuo 2009 IV-A screw task (7 steps; 3 clockwise, 3 counterclockwise rotations"
            + (f", performed {repeats} times)" if repeats > 1 else ")"),
            "labels": list(SCREW_LABELS),
            "label_groups": SCREW_LABEL_GROUPS,
            "duration_scale": float(duration_scale),
            "repeats": repeats,
        },
    )


def _screw_phases(
    subject: Subject,
    layout: SensorLayout,
    repeats: int,
    duration_scale: float,
    settings: DemoSettings,
    rng: np.random.Generator,
) -> tuple[list[Phase], list[tuple[Grasp, str]]]:
    """The phases of the protocol and each rotation's grasp and direction (its approach is phase ``1 + 4 r``)."""
    t_lo, t_hi = settings.transition

    def dur(lo: float, hi: float, transition: bool = False) -> float:
        d = rng.uniform(lo, hi) * subject.tempo
        if transition:
            d = float(np.clip(d, lo, hi))
        return d * duration_scale

    base = screwdriver_grasp(subject, subject.hand_z)
    phases: list[Phase] = [Phase("noncontact", dur(1.5, 3.0), {"paper_step": 1})]
    regrasps: list[tuple[Grasp, str]] = []
    for cycle in range(repeats):
        base_faces = rng.permutation(6)  # the six regrasps of a cycle touch six different placements
        for k in range(6):
            direction = "clockwise" if k < 3 else "counterclockwise"
            paper_rot = (2 if k == 0 else 4) if k < 3 else (5 if k == 3 else 7)
            paper_nc = (3 if k == 0 else 4) if k < 3 else (6 if k == 3 else 7)
            grasp = _jittered(base, rng).rotated(int(base_faces[k]))
            regrasps.append((grasp, direction))
            info: dict[str, object] = {"rotation": 6 * cycle + k + 1}
            if repeats > 1:
                info["cycle"] = cycle + 1
            info.update(base_face=grasp.base_face, faces=grasp.touched(layout))
            phases.append(Phase("approach", dur(t_lo, t_hi, True), {"paper_step": paper_rot, **info}))
            phases.append(Phase(direction, dur(2.5, 4.5), {"paper_step": paper_rot, **info}))
            phases.append(Phase("release", dur(t_lo, t_hi, True), {"paper_step": paper_rot, **info}))
            phases.append(Phase("noncontact", dur(1.5, 3.0), {"paper_step": paper_nc}))
    return phases, regrasps


class _Streams(NamedTuple):
    """The random streams the rotations draw from."""

    protocol: np.random.Generator
    """Levels, stroke phases and contact timing."""
    shape: np.random.Generator
    """Each rotation's ramp shape (of the settings' shapes)."""
    noise: np.random.Generator
    """Tremor."""


def _regrasp_forces(
    regrasps: list[tuple[Grasp, str]],
    bounds: NDArray[np.int64],
    layout: SensorLayout,
    subject: Subject,
    settings: DemoSettings,
    rate: float,
    rngs: _Streams,
) -> NDArray[np.float64]:
    """Pad forces (T, N) [N] of every rotation's contacts, with the hand's common tremor and each contact's own."""
    n = int(bounds[-1])
    traj = ForceTrajectory(n, layout.n_sensors)
    common = tremor(n, rate, rngs.noise)
    margin = round(0.5 * rate)  # zero frames around a grasp for the smoothing to spread into
    for r, (grasp, direction) in enumerate(regrasps):
        pa = 1 + 4 * r  # phase index of this rotation's approach
        a0, r0, l0, l1 = (int(bounds[pa + k]) for k in range(4))
        lo, hi = max(a0 - margin, 0), min(l1 + margin, n)
        local = (a0 - lo, r0 - lo, l0 - lo, l1 - lo)
        fps = grasp.footprints(layout)
        level = rngs.protocol.uniform(0.45, 0.7)
        phase0 = rngs.protocol.uniform(0, 2 * np.pi)
        shape = settings.ramp_shapes[int(rngs.shape.integers(len(settings.ramp_shapes)))]
        for c, contact in enumerate(grasp.contacts):
            act = _rotation_activation(
                contact,
                direction,
                local,
                hi - lo,
                level,
                phase0,
                subject,
                rate,
                rngs.protocol,
                shape=shape,
                settings=settings,
            )
            own = tremor(hi - lo, rate, rngs.noise)
            act = act * (1.0 + settings.tremor_scale * subject.tremor * (common[lo:hi] + own) / np.sqrt(2.0))
            traj.add(fps[c], act, start=lo)
    return traj.pad_forces(rate)


def _rotation_activation(
    contact: Contact,
    direction: str,
    frames: tuple[int, int, int, int],
    n_frames: int,
    level: float,
    phase0: float,
    subject: Subject,
    rate: float,
    rng: np.random.Generator,
    *,
    shape: str = "smoothstep",
    settings: DemoSettings | None = None,
) -> NDArray[np.float64]:
    """Activation (n_frames,) of one contact over a local window of frames.

    Approach [a0, r0), rotation [r0, l0), release [l0, l1), zero elsewhere (the margins).

    ``shape`` is the ramp of approach and release (:func:`pbd.synth.settings.ramp`); with
    ``"overshoot"`` the grip overshoots by ``settings.overshoot`` at the start of the rotation.
    """
    settings = DemoSettings() if settings is None else settings
    a0, r0, l0, l1 = frames
    early = contact.digit in _EARLY
    act = np.zeros(n_frames)
    # approach: early contacts touch in the first quarter, the others in the second half
    n_a = r0 - a0
    u = (np.arange(n_a) + 1.0) / n_a
    onset = rng.uniform(0.0, 0.25) if early else rng.uniform(0.35, 0.7)
    act[a0:r0] = level * ramp((u - onset) / (1.0 - onset), shape)
    # rotation: grip rises to full in ~0.25 s, direction share, twisting strokes (thumb in antiphase)
    n_r = l0 - r0
    t = np.arange(n_r) / rate
    rise = smoothstep(t / 0.25)
    w_dir = 1.0 + (_direction_weight(contact, direction) - 1.0) * rise
    grip = level + (1.0 - level) * rise
    stroke_phase = phase0 + (np.pi if contact.digit.startswith("thumb") else 0.0)
    strokes = 1.0 + 0.12 * rise * np.sin(2 * np.pi * t / subject.stroke_period + stroke_phase)
    if shape == "overshoot" and settings.overshoot > 0:  # peaks at ~0.25 s, settles by ~0.6 s
        grip = grip + settings.overshoot * np.sin(np.pi * np.clip(t / 0.5, 0.0, 1.0)) ** 2
    drift = 1.0 + settings.hold_drift * np.sin(2 * np.pi * t / rng.uniform(4.0, 8.0) + rng.uniform(0, 2 * np.pi))
    act[r0:l0] = grip * w_dir * strokes * drift
    # release: fingertips and phalanges let go first, palm and thumb base last
    end_level = act[l0 - 1]
    n_l = l1 - l0
    u = (np.arange(n_l) + 1.0) / n_l
    finish = rng.uniform(0.7, 1.0) if early else rng.uniform(0.3, 0.6)
    act[l0:l1] = end_level * (1.0 - ramp(u / finish, shape))
    return act
