"""The writing task of Matsuo et al. 2009, Sec. IV-B: 16 steps labelled with the paper's 8 groups.

Steps (group): 1 on the desk (I); 2 taking up (II); 3 carrying above paper (III); 4 changing the
grasping form for writing (IV); 5 grasping for writing (V); 6 vertical line (VI); 7 moving the tip
(VIII); 8 vertical line (VI); 9 moving the tip (VIII); 10 horizontal line (VII); 11 moving the tip
(VIII); 12 horizontal line (VII); 13 grasping for writing (V); 14 carrying back (III); 15 changing
the grasping form and putting the device on the desk (IV); 16 on the desk without a touch (I).

Force signatures (only normal pad forces are measured, f_i = -F_i n_i):

* I — nothing touches a pad: noise only (the prism stands on its base).
* II — the carrying pinch closes (thumb and index first, middle and ring later) and lifts the
  253 g device: grip overshoots to 1.25× the holding level at lift-off (grip–load coupling).
* III — a lateral precision grasp at mid-height (thumb on the base face, index and middle on the
  opposite face, ring finger lightly on a neighbour), holding 253 g with a safety margin; the
  grip follows the load ``m |g + a(t)|`` of a minimum-jerk transport (grip–load coupling).
  Step 14 holds the same grasp on other faces (a regrasp: CFI is unchanged, raw readings differ).
* IV — transitional redistribution: the previous grasp's digits let go one after the other, a
  palm patch supports the device while it is turned, the next grasp's digits take over (step 4:
  the pen grip; step 15: a low pinch that sets the device down, ending at zero).
* V — a tripod pen grip near the writing end (thumb, index and middle 120° apart at z ≈ 70 mm, the
  shaft resting on the thumb–index web near the far end), light and steady.
* VI — vertical line: the tip pressed on paper; the reaction and the drag toward the body load the
  index (pressing the shaft down) and the web (the shaft pushed back into it): grip × 1.6.
* VII — horizontal line: the sideways drag loads the middle finger and thumb: grip × 1.5.
* VIII — moving the tip above the paper: lighter (0.7×), web almost unloaded, more tremor.

Every force level carries per-line ±8 % variation, tremor and the subject's digit weights; each
step's durations scale with the subject's tempo.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from pbd.errors import ConfigError
from pbd.logs.demo_log import DemoLog
from pbd.sensing.layout import SensorLayout
from pbd.sensing.prism import PRISM_MASS
from pbd.synth.grasps import Contact, Grasp, grasp_surface, is_reference_prism
from pbd.synth.sensor_model import FlexiForceModel
from pbd.synth.session import prism_session
from pbd.synth.settings import DemoSettings
from pbd.synth.subject import Subject
from pbd.synth.timeline import ForceTrajectory, Phase, phase_bounds, render_log, smoothstep, tremor

__all__ = ["WRITING_GROUPS", "WRITING_STEPS", "carry_grasp", "pen_grasp", "writing_task"]

GRAVITY = 9.81

WRITING_STEPS: tuple[tuple[int, str, str, tuple[float, float]], ...] = (
    (1, "The device is on a desk", "I", (2.0, 3.0)),
    (2, "Taking up the device", "II", (1.0, 1.6)),
    (3, "Carrying the device above paper", "III", (2.0, 3.0)),
    (4, "Changing a grasping form for writing", "IV", (1.6, 2.4)),
    (5, "Grasping the device for writing", "V", (1.5, 2.5)),
    (6, "Drawing a vertical line", "VI", (2.0, 3.0)),
    (7, "Moving the tip of the device", "VIII", (1.0, 1.6)),
    (8, "Drawing a vertical line", "VI", (2.0, 3.0)),
    (9, "Moving the tip of the device", "VIII", (1.0, 1.6)),
    (10, "Drawing a horizontal line", "VII", (2.0, 3.0)),
    (11, "Moving the tip of the device", "VIII", (1.0, 1.6)),
    (12, "Drawing a horizontal line", "VII", (2.0, 3.0)),
    (13, "Grasping the device for writing", "V", (1.5, 2.5)),
    (14, "Carrying the device back where it was", "III", (2.0, 3.0)),
    (15, "Changing a grasping form and putting the device on the desk", "IV", (1.6, 2.4)),
    (16, "The device is on the desk without a touch", "I", (2.0, 3.0)),
)
"""(step, paper's description, group, duration range [s] before the subject's tempo)."""

WRITING_GROUPS = ("I", "II", "III", "IV", "V", "VI", "VII", "VIII")

# pen-grip digit multipliers per group (x the group's grip level)
_PEN_LEVEL = {"V": 1.0, "VI": 1.6, "VII": 1.5, "VIII": 0.7}
_PEN_SHARE = {
    "V": {"thumb": 1.0, "index": 1.0, "middle": 1.0, "web": 1.0},
    "VI": {"thumb": 0.9, "index": 1.5, "middle": 0.8, "web": 2.4},
    "VII": {"thumb": 1.4, "index": 0.8, "middle": 1.6, "web": 0.9},
    "VIII": {"thumb": 1.05, "index": 1.0, "middle": 1.0, "web": 0.65},
}


def carry_grasp(subject: Subject, z_centre: float) -> Grasp:
    """Lateral precision grasp holding the 253 g device at mid-height (base face 0), [N].

    The load ``m g`` = 2.48 N is held by friction (mu ~ 0.8) with a ~2x safety margin, so the
    thumb presses ~4.5 N against index + middle on the opposite face.
    """
    g, w, p = subject.grip, subject.weight, subject.finger_pitch
    return Grasp(
        "carry",
        (
            Contact("thumb_tip", 0, z_centre, 4.5 * g * w("thumb"), spread=0.006),
            Contact("index_tip", 3, z_centre + 0.5 * p, 3.2 * g * w("index"), spread=0.005),
            Contact("middle_tip", 3, z_centre - 0.5 * p, 2.6 * g * w("middle"), spread=0.005),
            Contact("ring_tip", 2, z_centre - 1.5 * p, 1.2 * g * w("ring"), spread=0.005),
        ),
    )


def pen_grasp(subject: Subject, z_grip: float) -> Grasp:
    """Tripod pen grip near the writing end (+z), base face 0 (group V levels) [N]."""
    g, w = subject.grip, subject.weight
    return Grasp(
        "pen",
        (
            Contact("thumb_tip", 0, z_grip, 3.0 * g * w("thumb"), spread=0.005),
            Contact("index_tip", 2, z_grip + 0.010, 3.0 * g * w("index"), spread=0.005),
            Contact("middle_tip", 4, z_grip - 0.012, 2.4 * g * w("middle"), spread=0.005),
            Contact("web", 1, z_grip - 0.085, 1.2 * g * w("palm"), spread=0.009),
        ),
    )


@dataclass
class _Schedule:
    """Piecewise activation of one contact: entries (step index, target, u0, u1) in order.

    Within step k the activation moves from its current value to ``target`` along a smoothstep
    between fractions ``u0`` and ``u1`` of the step; steps without entries hold the value.
    """

    entries: list[tuple[int, float, float, float]]

    def render(self, bounds: NDArray[np.int64]) -> NDArray[np.float64]:
        """The activation (T,) over the frames of the phases ``bounds`` (P + 1,)."""
        n = int(bounds[-1])
        act = np.zeros(n)
        v = 0.0
        by_step: dict[int, list[tuple[float, float, float]]] = {}
        for k, target, u0, u1 in self.entries:
            by_step.setdefault(k, []).append((target, u0, u1))
        for k in range(bounds.size - 1):
            i0, i1 = int(bounds[k]), int(bounds[k + 1])
            u = (np.arange(i1 - i0) + 1.0) / (i1 - i0)
            seg = np.full(i1 - i0, v)
            for target, u0, u1 in by_step.get(k, []):
                seg = seg + (target - v) * smoothstep((u - u0) / max(u1 - u0, 1e-9))
                v = target
            act[i0:i1] = seg
        return act


def _transport(n: int, rate: float, distance: float, lift: float) -> NDArray[np.float64]:
    """(n,) load factor ``|g + a(t)| / g`` of a minimum-jerk transport.

    Over ``distance`` [m], with a lift arc of height ``lift`` [m].
    """
    duration = n / rate
    u = (np.arange(n) + 0.5) / n
    ax = distance / duration**2 * (60 * u - 180 * u**2 + 120 * u**3)
    az = lift * (2 * np.pi**2 / duration**2) * np.cos(2 * np.pi * u)
    return np.sqrt((1 + az / GRAVITY) ** 2 + (ax / GRAVITY) ** 2)


def writing_task(
    seed: int = 0,
    *,
    duration_scale: float = 1.0,
    sensor: FlexiForceModel | None = None,
    layout: SensorLayout | None = None,
    settings: DemoSettings | None = None,
    family: str | None = None,
    rate: float | None = None,
) -> DemoLog:
    """Synthesize the writing task of Matsuo IV-B for subject ``seed``.

    Parameters
    ----------
    seed : int
        Subject/session seed (same seed -> identical log).
    duration_scale : float
        Multiplies every step duration (> 0).
    layout : SensorLayout, optional
        The instrumented object (default Matsuo's prism, :func:`pbd.sensing.matsuo_prism`); any
        object-mounted layout: the grasps are placed on its object (:class:`pbd.synth.surface.GraspSurface`).
    rate : float, optional
        Sampling rate [Hz] (default the layout object's ``rate_hz``, else 33 Hz).
    sensor : FlexiForceModel, optional
        Pad model; default with the subject session's noise level.
    settings, family
        Generator settings, or a family to draw them from (``rate`` overrides their rate), as for
        :func:`pbd.synth.screw.screw_task` (the writing task uses the rate, tremor scale, sensor
        artefacts and annotator; its ramps are the task's own).

    Returns
    -------
    DemoLog
        60 readings [N] at 33 Hz; labels are the groups "I".."VIII"; ``meta["steps"]`` the 16 steps
        (step number, description, group, faces, frame range, times).
    """
    if not duration_scale > 0:
        raise ConfigError(f"duration_scale must be > 0, got {duration_scale!r}")
    ses = prism_session(seed, "writing", settings=settings, family=family, rate=rate, layout=layout, sensor=sensor)
    settings, layout, rate, st, subject = ses.settings, ses.layout, ses.rate, ses.streams, ses.subject
    rng = st.protocol
    grasps = _draw_grasps(subject, rng)
    phases = _writing_phases(grasps, layout, subject, duration_scale, rng)
    bounds = phase_bounds(phases, rate)
    grip = _GripWriter(layout, bounds, rate, st.noise, settings.tremor_scale * subject.tremor)
    load = _load_factor(bounds, rate, rng)
    # carrying grasp, out: closes in step 2 (thumb, index first), overshoot at lift-off, settles in 3,
    # hands over to the pen grip in step 4
    grip.add(grasps.carry_out, _carry_out_schedules(grasps.carry_out, rng), load)
    # palm support while the device is turned in the hand (steps 4 and 15)
    for grasp, step in zip(grasps.support, (4, 15), strict=True):
        grip.add(grasp, [_support_schedule(step, rng)])
    # pen grip: takes over in step 4, group levels in 5-13, hands over to the carry grasp in 14
    grip.add(grasps.pen, _pen_schedules(grasps.pen, phases, rng), load * _stroke_pressure(bounds))
    # carrying grasp, back (other faces): takes over in step 14, lets go in step 15
    grip.add(grasps.carry_back, _carry_back_schedules(grasps.carry_back, rng), load)
    # step 15: a low pinch sets the device down (ends at zero when it stands on the desk)
    grip.add(grasps.place, _place_schedules(grasps.place, rng))
    forces = grip.traj.pad_forces(rate)
    return render_log(
        task="writing",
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
            "protocol": "Matsuo 2009 IV-B writing task (16 steps in 8 groups I-VIII)",
            "labels": list(WRITING_GROUPS),
            "groups": {grp: [st_[0] for st_ in WRITING_STEPS if st_[2] == grp] for grp in WRITING_GROUPS},
            "object_mass_kg": PRISM_MASS if is_reference_prism(layout) else grasp_surface(layout).shape.mass_kg,
            "duration_scale": float(duration_scale),
        },
    )


def _phase(step: int) -> int:
    """Phase index of step number ``step`` (1..16)."""
    return step - 1


class _WritingGrasps(NamedTuple):
    """The grasps of one writing demo, on the faces drawn for it."""

    carry_out: Grasp
    carry_back: Grasp
    """The carrying grasp of step 14, on other faces."""
    pen: Grasp
    support: list[Grasp]
    """Palm supports while the device is turned (steps 4 and 15)."""
    place: Grasp
    """The low pinch that sets the device down (step 15)."""


def _draw_grasps(subject: Subject, rng: np.random.Generator) -> _WritingGrasps:
    """Draw the faces and heights of the demo's grasps."""
    carry_face = int(rng.integers(6))
    back_face = (carry_face + int(rng.integers(1, 6))) % 6
    pen_face = int(rng.integers(6))
    support_faces = (int(rng.integers(6)), int(rng.integers(6)))
    place_face = int(rng.integers(6))
    carry_z = subject.hand_z + rng.uniform(-0.01, 0.01)
    pen_z = 0.07 + rng.uniform(-0.008, 0.008)
    carry_out = carry_grasp(subject, carry_z).rotated(carry_face)
    carry_back = carry_grasp(subject, carry_z + rng.uniform(-0.005, 0.005)).rotated(back_face)
    pen = pen_grasp(subject, pen_z).rotated(pen_face)
    support = [
        Grasp(
            "palm_support", (Contact("palm", 0, -0.03 + rng.uniform(-0.01, 0.01), 3.0 * subject.grip, spread=0.012),)
        ).rotated(f)
        for f in support_faces
    ]
    place = carry_grasp(subject, -0.055 + rng.uniform(-0.008, 0.008)).rotated(place_face).scaled(0.8)
    return _WritingGrasps(carry_out, carry_back, pen, support, place)


def _writing_phases(
    grasps: _WritingGrasps, layout: SensorLayout, subject: Subject, duration_scale: float, rng: np.random.Generator
) -> list[Phase]:
    """The 16 steps as phases: durations drawn and scaled by the tempo, the faces touched in ``info``."""
    faces_of = {"carry": grasps.carry_out, "pen": grasps.pen, "carry_back": grasps.carry_back}
    phases: list[Phase] = []
    for step, text, group, (lo, hi) in WRITING_STEPS:
        info: dict[str, object] = {"step": step, "description": text, "group": group}
        g = {3: "carry", 2: "carry", 14: "carry_back"}.get(step, "pen" if 5 <= step <= 13 else None)
        if g is not None:
            info["faces"] = faces_of[g].touched(layout)
        phases.append(Phase(group, rng.uniform(lo, hi) * subject.tempo * duration_scale, info))
    return phases


class _GripWriter:
    """Adds each grasp's contacts to the force trajectory, with a tremor common to the hand and one per contact."""

    def __init__(
        self, layout: SensorLayout, bounds: NDArray[np.int64], rate: float, noise: np.random.Generator, level: float
    ) -> None:
        self.layout, self.bounds, self.rate, self.noise = layout, bounds, rate, noise
        self.n = int(bounds[-1])
        self.traj = ForceTrajectory(self.n, layout.n_sensors)
        self.common = tremor(self.n, rate, noise)
        self.tremor_amp = np.full(self.n, level)
        for step in (7, 9, 11):  # moving the tip: more tremor
            self.tremor_amp[bounds[_phase(step)] : bounds[_phase(step) + 1]] *= 1.6

    def add(self, grasp: Grasp, schedules: list[_Schedule], modulation: NDArray[np.float64] | None = None) -> None:
        """Add ``grasp``'s contacts, one schedule each, their activation times ``modulation`` (the load)."""
        fps = grasp.footprints(self.layout)
        for c, sch in enumerate(schedules):
            act = sch.render(self.bounds)
            if modulation is not None:
                act = act * modulation
            own = tremor(self.n, self.rate, self.noise)
            act = act * (1.0 + self.tremor_amp * (self.common + own) / np.sqrt(2.0))
            self.traj.add(fps[c], act)


def _load_factor(bounds: NDArray[np.int64], rate: float, rng: np.random.Generator) -> NDArray[np.float64]:
    """(T,) grip-load coupling while carrying (steps 3, 14) and moving the tip (7, 9, 11); 1 elsewhere."""
    load = np.ones(int(bounds[-1]))
    for step, dist, lift in ((3, 0.3, 0.05), (14, 0.3, 0.05), (7, 0.05, 0.01), (9, 0.05, 0.01), (11, 0.08, 0.01)):
        i0, i1 = int(bounds[_phase(step)]), int(bounds[_phase(step) + 1])
        d = dist * rng.uniform(0.7, 1.3)
        load[i0:i1] = _transport(i1 - i0, rate, d, lift * rng.uniform(0.5, 1.5))
    return load


def _carry_out_schedules(carry_out: Grasp, rng: np.random.Generator) -> list[_Schedule]:
    """Closes in step 2 (thumb and index first), overshoots at lift-off, settles in 3, lets go in 4."""
    sched = []
    for c in carry_out.contacts:
        first = c.digit in ("thumb_tip", "index_tip")
        on = rng.uniform(0.0, 0.25) if first else rng.uniform(0.25, 0.5)
        off = rng.uniform(0.1, 0.3) if c.digit != "thumb_tip" else rng.uniform(0.3, 0.45)
        sched.append(
            _Schedule(
                [
                    (_phase(2), 1.25 * rng.uniform(0.92, 1.08), on, on + 0.4),
                    (_phase(3), rng.uniform(0.92, 1.08), 0.0, 0.3),
                    (_phase(4), 0.0, off, off + rng.uniform(0.25, 0.4)),
                ]
            )
        )
    return sched


def _support_schedule(step: int, rng: np.random.Generator) -> _Schedule:
    """The palm presses in the first half of ``step`` and lets go in its second half."""
    up = rng.uniform(0.15, 0.35)
    down = rng.uniform(0.55, 0.75)
    return _Schedule([(_phase(step), rng.uniform(0.8, 1.2), up, up + 0.2), (_phase(step), 0.0, down, down + 0.2)])


def _pen_schedules(pen: Grasp, phases: list[Phase], rng: np.random.Generator) -> list[_Schedule]:
    """Takes over in step 4, the group levels (:data:`_PEN_LEVEL` x share) in 5-13, lets go in 14."""
    sched = []
    for c in pen.contacts:
        digit = c.digit.split("_", 1)[0]
        on = rng.uniform(0.4, 0.6)
        entries = [(_phase(4), _PEN_LEVEL["V"] * _PEN_SHARE["V"][digit] * rng.uniform(0.92, 1.08), on, on + 0.35)]
        for step in range(5, 14):
            group = WRITING_STEPS[step - 1][2]
            level = _PEN_LEVEL[group] * _PEN_SHARE[group][digit] * rng.uniform(0.92, 1.08)
            ramp = 0.25 / max(phases[_phase(step)].duration, 1e-9)  # press-on / lift-off in ~0.25 s
            entries.append((_phase(step), level, 0.0, min(ramp, 0.5)))
        entries.append((_phase(14), 0.0, 0.0, rng.uniform(0.15, 0.25)))
        sched.append(_Schedule(entries))
    return sched


def _stroke_pressure(bounds: NDArray[np.int64]) -> NDArray[np.float64]:
    """(T,) pressure along a drawn line (steps 6, 8, 10, 12): rises toward its middle; 1 elsewhere."""
    stroke = np.ones(int(bounds[-1]))
    for step in (6, 8, 10, 12):
        i0, i1 = int(bounds[_phase(step)]), int(bounds[_phase(step) + 1])
        u = (np.arange(i1 - i0) + 0.5) / (i1 - i0)
        stroke[i0:i1] = 1.0 + 0.1 * np.sin(np.pi * u)
    return stroke


def _carry_back_schedules(carry_back: Grasp, rng: np.random.Generator) -> list[_Schedule]:
    """Takes over in step 14, lets go in step 15."""
    sched = []
    for _ in carry_back.contacts:
        off = rng.uniform(0.2, 0.4)
        sched.append(
            _Schedule(
                [
                    (_phase(14), rng.uniform(0.92, 1.08), 0.0, rng.uniform(0.15, 0.3)),
                    (_phase(15), 0.0, off, off + rng.uniform(0.2, 0.3)),
                ]
            )
        )
    return sched


def _place_schedules(place: Grasp, rng: np.random.Generator) -> list[_Schedule]:
    """Presses and lets go within step 15 (zero once the device stands on the desk)."""
    sched = []
    for _ in place.contacts:
        on = rng.uniform(0.3, 0.45)
        sched.append(_Schedule([(_phase(15), 1.0, on, on + 0.2), (_phase(15), 0.0, rng.uniform(0.75, 0.8), 1.0)]))
    return sched
