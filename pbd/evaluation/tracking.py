r"""Force tracking: measured, commanded and target contact force per contact (finger), three pairs.

Three forces are recorded per contact j and control step k (world frame, [N]): the **target**
:math:`f^*` (the plan's force for the primitive, ramped at transitions), the **commanded** force
:math:`f^\mathrm{cmd}` (the grasp QP's output under torque limits and friction cones) and the
**measured** force :math:`f^\mathrm{meas}` (the simulator's contact force on the object). Three
pairs, each an error :math:`e_{jk} = \|a_{jk} - b_{jk}\|` of a force ``a`` against a reference ``b``:

* ``measured_vs_target`` (the headline, ``force_rms_rel_target``): what the whole robot side costs;
* ``commanded_vs_target``: what the plan and the torque limits cost (the QP could not ask for the target);
* ``measured_vs_commanded`` (``force_rms_rel_steady``, the pre-``pbd.report/2`` headline): what the
  controller costs (the simulator did not deliver the command).

Over a window of K samples where the contact is under force control and its reference exceeds
``min_force``:

.. math::

    \mathrm{RMS}_j = \sqrt{\tfrac1K \textstyle\sum_k e_{jk}^2},\qquad
    \mathrm{RMS}^\mathrm{rel}_j = \mathrm{RMS}_j \,/\, \sqrt{\tfrac1K \textstyle\sum_k \|b_{jk}\|^2},

and the maximum error, absolute and relative to the window's RMS reference magnitude. The
settling time of a transition is the time from the start of the hold until every active
contact's measured-vs-commanded error stays within ``band`` × its commanded magnitude for the
rest of the hold's steady window.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from pbd.evaluation.windows import Window, hold_windows, transition_windows

if TYPE_CHECKING:
    from pbd.logs import DemoLog


__all__ = ["PAIRS", "contact_names", "force_tracking", "tracking_errors", "window_stats"]

PAIRS = {
    "measured_vs_target": ("force_meas", "force_target"),
    "commanded_vs_target": ("force_cmd", "force_target"),
    "measured_vs_commanded": ("force_meas", "force_cmd"),
}
"""Compared pairs: name -> (channel compared, reference channel)."""


def contact_names(log: DemoLog, m: int) -> list[str]:
    """Names of the log's M contacts: the robot config's ``fingers`` (index, middle, ...) if known.

    From ``meta["fingers"]`` (execution logs record it), else the robot config named by
    ``meta["robot"]`` when its fingertip frames are the log's, else the fingertip link names
    (``meta["fingertips"]``), else ``tip0``, ``tip1``, ...
    """
    meta = log.meta if isinstance(log.meta, dict) else {}
    fingers = meta.get("fingers")
    if isinstance(fingers, list) and len(fingers) == m and all(isinstance(f, str) for f in fingers):
        return list(fingers)
    tips = meta.get("fingertips")
    tips = list(tips) if isinstance(tips, list) and len(tips) == m else None
    robot = meta.get("robot")
    if tips and isinstance(robot, str):
        try:
            from pbd.robot.config import load_robot_config

            cfg = load_robot_config(robot)
            frames = list(cfg.fingertip_frames)
            if all(tip in frames for tip in tips) and len(set(tips)) == len(tips):
                return [cfg.fingers[frames.index(tip)] for tip in tips]
        except Exception:  # an unknown or unreadable robot: fall back to the link names
            pass
    return [str(x) for x in tips] if tips else [f"tip{j}" for j in range(m)]


def tracking_errors(
    reference: NDArray[np.float64], force: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Error norms ``‖force − reference‖`` (T, M) [N] and reference magnitudes (T, M) [N].

    ``reference``, ``force``: (T, M, 3) [N], e.g. ``(f_cmd, f_meas)`` for measured vs commanded.
    """
    ref = np.asarray(reference)
    err = np.linalg.norm(np.asarray(force) - ref, axis=-1)
    mag = np.linalg.norm(ref, axis=-1)
    return err, mag


def window_stats(err: NDArray[np.float64], mag: NDArray[np.float64]) -> dict[str, float | int]:
    """RMS / max error, absolute [N] and relative to the RMS reference magnitude, of samples (K,).

    ``err`` (K,) error norms [N], ``mag`` (K,) reference magnitudes [N]; ``cmd_rms`` (the name of
    the reference RMS before ``pbd.report/2``) is kept beside ``ref_rms``.
    """
    k = int(err.shape[0])
    if k == 0:
        return {"n_samples": 0}
    rms = float(np.sqrt(np.mean(err**2)))
    cmd_rms = float(np.sqrt(np.mean(mag**2)))
    ref = cmd_rms if cmd_rms > 0 else float("nan")
    return {
        "n_samples": k,
        "rms_abs": rms,
        "max_abs": float(np.max(err)),
        "ref_rms": cmd_rms,
        "cmd_rms": cmd_rms,
        "rms_rel": rms / ref,
        "max_rel": float(np.max(err)) / ref,
    }


def _settling_time(
    t: NDArray[np.float64],
    err: NDArray[np.float64],
    mag: NDArray[np.float64],
    used: NDArray[np.bool_],
    anchor: float,
    band: float,
    floor: float,
) -> float:
    """First time ≥ anchor after which all used samples satisfy err ≤ band·mag + floor (NaN: never)."""
    ok = (err <= band * mag + floor) | ~used  # (K, M)
    all_ok = np.asarray(ok.all(axis=1))
    if all_ok.size == 0 or not all_ok[-1]:
        return float("nan")
    bad = np.flatnonzero(~all_ok)
    first_good = 0 if bad.size == 0 else bad[-1] + 1
    return max(float(t[first_good] - anchor), 0.0)


def _group(
    windows: list[Window],
    t: NDArray[np.float64],
    err: NDArray[np.float64],
    mag: NDArray[np.float64],
    use: NDArray[np.bool_],
    names: list[str],
) -> dict[str, Any]:
    by_prim: dict[int, NDArray[np.bool_]] = {}
    for w in windows:
        mk = w.mask(t)
        by_prim[w.primitive] = by_prim.get(w.primitive, np.zeros_like(mk)) | mk
    out: dict[str, Any] = {}
    for pid, mk in sorted(by_prim.items()):
        tips = {}
        for j, name in enumerate(names):
            sel = mk & use[:, j]
            if sel.any():
                tips[name] = window_stats(err[sel, j], mag[sel, j])
        worst = max((s["rms_rel"] for s in tips.values()), default=float("nan"))
        out[str(pid)] = {"contacts": tips, "fingertips": tips, "worst_rms_rel": worst}
    return out


def _pair(
    holds: list[Window],
    t: NDArray[np.float64],
    force: NDArray[np.float64],
    reference: NDArray[np.float64],
    active: NDArray[np.bool_],
    names: list[str],
    min_force: float,
) -> dict[str, Any]:
    """Steady figures of one pair: per primitive x contact, per contact overall, worst."""
    err, mag = tracking_errors(reference, force)
    use = active & (mag > min_force)
    steady = _group(holds, t, err, mag, use, names)
    steady_mask = np.zeros(t.shape, dtype=bool)
    for w in holds:
        steady_mask |= w.mask(t)
    overall = {}
    for j, name in enumerate(names):
        sel = steady_mask & use[:, j]
        if sel.any():
            overall[name] = window_stats(err[sel, j], mag[sel, j])
    rels = [float(s["rms_rel"]) for p in steady.values() for s in p["contacts"].values()]
    abss = [float(s["rms_abs"]) for p in steady.values() for s in p["contacts"].values()]
    worst_at = None
    if rels:
        i = int(np.nanargmax(rels)) if np.isfinite(rels).any() else 0
        pairs = [(pid, c) for pid, p in steady.items() for c in p["contacts"]]
        worst_at = {"primitive": pairs[i][0], "contact": pairs[i][1]}
    return {
        "steady": steady,
        "steady_overall": overall,
        "worst_rms_rel": max(rels) if rels else float("nan"),
        "worst_rms_abs": max(abss) if abss else float("nan"),
        "worst_at": worst_at,
    }


def force_tracking(
    log: DemoLog, *, settle_window: float = 0.25, band: float = 0.05, min_force: float = 0.05
) -> dict[str, Any]:
    """Force-tracking figures of an execution log, for the three pairs of :data:`PAIRS`.

    Parameters
    ----------
    log : DemoLog
        Execution log with channels ``force_cmd``, ``force_meas``, ``force_active``, (normally)
        ``force_target`` (T_c, M, 3) [N], and a schedule.
    settle_window : float
        Start of each hold excluded from the steady state [s].
    band : float
        Relative error band of the settling time.
    min_force : float
        Reference magnitudes below this [N] do not count as tracking (also the band's floor).

    Returns
    -------
    dict
        ``contacts`` (M names, the robot's fingers), ``fingertips`` (M link names), ``pairs``
        (pair name -> ``steady`` per primitive id -> per contact stats + ``worst_rms_rel``,
        ``steady_overall``, ``worst_rms_rel``, ``worst_rms_abs``, ``worst_at``), the headline
        ``force_rms_rel_target`` / ``force_rms_abs_target`` (measured vs target, worst over
        contacts and primitives), ``force_rms_rel_cmd_target`` (commanded vs target),
        ``force_rms_rel_steady`` / ``force_rms_abs_steady`` (measured vs commanded); and, as
        before ``pbd.report/2``, ``steady`` / ``steady_overall`` (measured vs commanded),
        ``cmd_vs_target`` (commanded vs target, per contact), ``transitions`` (window, stats,
        settling time). Without a ``force_target`` channel the target pairs are absent and their
        headline figures NaN.
    """
    t = log.channel_times("force_cmd")
    ch = log.channels
    active = ch["force_active"].astype(bool)
    m = int(ch["force_cmd"].shape[1])
    names = contact_names(log, m)
    links = list(log.meta.get("fingertips") or [f"tip{j}" for j in range(m)])
    holds = hold_windows(log, settle_window=settle_window)
    pairs = {
        name: _pair(holds, t, ch[a], ch[b], active, names, min_force)
        for name, (a, b) in PAIRS.items()
        if a in ch and b in ch
    }
    mvc = pairs["measured_vs_commanded"]
    err, mag = tracking_errors(ch["force_cmd"], ch["force_meas"])
    use = active & (mag > min_force)

    transitions: list[dict[str, Any]] = []
    for w in transition_windows(log, settle_window=settle_window):
        mk = w.mask(t)
        stats = {}
        for j, name in enumerate(names):
            sel = mk & use[:, j]
            if sel.any():
                stats[name] = window_stats(err[sel, j], mag[sel, j])
        # settling: from hold start to the end of that hold's steady window
        hold = next((h for h in holds if h.anchor == w.anchor), None)
        span = (t >= w.anchor) & (t < (hold.end if hold else w.end))
        settle = _settling_time(t[span], err[span], mag[span], use[span], w.anchor, band, min_force)
        transitions.append(
            {
                "primitive": w.primitive,
                "start": w.start,
                "hold_start": w.anchor,
                "end": w.end,
                "contacts": stats,
                "fingertips": stats,
                "settling_time_s": settle,
                "settled": bool(np.isfinite(settle)),
            }
        )

    nan = float("nan")
    mvt = pairs.get("measured_vs_target", {})
    cvt = pairs.get("commanded_vs_target", {})
    settles: list[float] = [float(tr["settling_time_s"]) for tr in transitions]
    return {
        "settle_window_s": settle_window,
        "band": band,
        "min_force_n": min_force,
        "contacts": names,
        "fingertips": links,
        "pairs": pairs,
        "force_rms_rel_target": mvt.get("worst_rms_rel", nan),
        "force_rms_abs_target": mvt.get("worst_rms_abs", nan),
        "force_rms_rel_cmd_target": cvt.get("worst_rms_rel", nan),
        "force_rms_abs_cmd_target": cvt.get("worst_rms_abs", nan),
        "force_rms_rel_steady": mvc["worst_rms_rel"],
        "force_rms_abs_steady": mvc["worst_rms_abs"],
        "steady": mvc["steady"],
        "steady_overall": mvc["steady_overall"],
        "cmd_vs_target": cvt.get("steady_overall", {}),
        "transitions": transitions,
        "settling_time_max_s": float(np.max(settles))
        if settles and np.all(np.isfinite(settles))
        else (nan if settles else 0.0),
        "n_unsettled": int(sum(not tr["settled"] for tr in transitions)),
    }
