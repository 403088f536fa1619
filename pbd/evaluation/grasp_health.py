"""Grasp health of an execution: object drift and slip, lost contacts, QP fallbacks, torque saturation.

* **object drift**: over each steady hold, the largest displacement [m] and rotation [rad] of the
  object from its pose at the hold's start; and over the whole run from the initial pose;
* **slip**: over each steady hold, the largest motion [m] of a fingertip's contact point in the
  object frame (the tip sliding or rolling on the surface);
* **lost contacts**: samples and events (touching → not touching) of a force-controlled
  fingertip without contact during holds;
* **fallbacks**: control steps where the QP failed and the documented fallback was used;
* **torque saturation**: control steps with a joint torque at its limit; non-finite torques.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from pbd.evaluation.cfi_fidelity import quat_to_matrix
from pbd.evaluation.windows import hold_windows

if TYPE_CHECKING:
    from pbd.logs import DemoLog


__all__ = ["grasp_health", "rotation_angle"]


def rotation_angle(r_a: NDArray[np.float64], r_b: NDArray[np.float64]) -> NDArray[np.float64]:
    """Angles (...,) [rad] of the relative rotations ``r_aᵀ r_b`` of (..., 3, 3) matrices."""
    tr = np.einsum("...ij,...ij->...", r_a, r_b)
    return np.arccos(np.clip((tr - 1.0) * 0.5, -1.0, 1.0))


def grasp_health(log: DemoLog, *, settle_window: float = 0.25, saturation_tol: float = 1e-6) -> dict[str, Any]:
    """Grasp-health figures of an execution log (see module docstring).

    Returns
    -------
    dict
        ``object_drift_m``, ``object_rotation_rad`` (worst over holds), ``object_drift_total_m``,
        ``object_rotation_total_rad``, ``slip_m`` (worst over holds and fingertips), ``per_hold``,
        ``lost_contact_samples``, ``lost_contact_events``, ``fallbacks``, ``qp_status_counts``,
        ``torque_saturation_steps`` (and fraction, per joint), ``nonfinite_torques``.
    """
    ch = log.channels
    t = log.channel_times("tau")
    tau = ch["tau"]
    pose = ch["object_pose"]
    rot = quat_to_matrix(pose[:, 3:7])
    names = list(log.meta.get("fingertips") or [f"tip{j}" for j in range(ch["contact_mask"].shape[1])])
    active = ch["force_active"].astype(bool)
    touching = ch["contact_mask"].astype(bool)
    points = ch["contact_points"]
    per_hold: list[dict[str, Any]] = []
    lost_samples = 0
    lost_events = 0
    for w in hold_windows(log, settle_window=settle_window):
        mk = w.mask(t)
        if not mk.any():
            continue
        i = np.flatnonzero(mk)
        p0, r0 = pose[i[0], :3], rot[i[0]]
        disp = float(np.max(np.linalg.norm(pose[i, :3] - p0, axis=1)))
        ang = float(np.max(rotation_angle(r0[None], rot[i])))
        # contact points in the object frame
        p_obj = np.einsum("tmi,tij->tmj", points[i] - pose[i, None, :3], rot[i])
        slip = {}
        for j, name in enumerate(names):
            ok = active[i, j] & touching[i, j]
            if ok.sum() >= 2:
                pj = p_obj[ok, j]
                slip[name] = float(np.max(np.linalg.norm(pj - pj[0], axis=1)))
        lost = active[i] & ~touching[i]
        lost_samples += int(lost.sum())
        was = active[i] & touching[i]
        lost_events += int(np.sum(was[:-1] & lost[1:]))
        per_hold.append(
            {
                "primitive": w.primitive,
                "start": w.start,
                "end": w.end,
                "object_drift_m": disp,
                "object_rotation_rad": ang,
                "slip_m": slip,
                "lost_contact_samples": int(lost.sum()),
            }
        )
    limit = np.asarray(log.meta.get("torque_limit") or np.full(tau.shape[1], np.inf), dtype=np.float64)
    finite = np.isfinite(tau)
    at_limit = np.abs(np.where(finite, tau, 0.0)) >= limit * (1.0 - saturation_tol)
    sat_steps = int(np.count_nonzero(at_limit.any(axis=1)))
    codes = {int(v): k for k, v in (log.meta.get("qp_status_codes") or {}).items()}
    status = ch.get("qp_status")
    counts: dict[str, int] = {}
    if status is not None:
        vals, cnt = np.unique(status, return_counts=True)
        counts = {codes.get(int(v), str(int(v))): int(c) for v, c in zip(vals, cnt, strict=True)}
    n = max(int(tau.shape[0]), 1)
    joint_names = list(log.meta.get("joint_names") or [f"j{i}" for i in range(tau.shape[1])])
    slips = [s for h in per_hold for s in h["slip_m"].values()]
    return {
        "object_drift_m": max((h["object_drift_m"] for h in per_hold), default=0.0),
        "object_rotation_rad": max((h["object_rotation_rad"] for h in per_hold), default=0.0),
        "object_drift_total_m": float(np.max(np.linalg.norm(pose[:, :3] - pose[0, :3], axis=1))) if len(pose) else 0.0,
        "object_rotation_total_rad": float(np.max(rotation_angle(rot[:1], rot))) if len(pose) else 0.0,
        "slip_m": max(slips, default=0.0),
        "per_hold": per_hold,
        "lost_contact_samples": lost_samples,
        "lost_contact_events": lost_events,
        "fallbacks": int(np.count_nonzero(ch["fallback"])) if "fallback" in ch else 0,
        "qp_status_counts": counts,
        "torque_saturation_steps": sat_steps,
        "torque_saturation_fraction": sat_steps / n,
        "torque_saturation_per_joint": {
            jn: int(c) for jn, c in zip(joint_names, at_limit.sum(axis=0).tolist(), strict=True) if c
        },
        "nonfinite_torques": int(np.count_nonzero(~finite)),
    }
