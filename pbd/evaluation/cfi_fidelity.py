r"""CFI fidelity: the contact force index the robot produced, against the target and the human's.

Two measurements of the robot's CFI (Matsuo 2009, eq. 1-8), both in the object frame, with the
demo layout's torque origin and its λ = 1/r (like with like, as the targets were computed):

* **fingertips**: the simulator's contact force of each fingertip (``force_meas``) at its contact
  point, rotated into the object frame with the recorded object pose;
* **pads**: the replica's pad readings (normal forces only, ``f_i = −F_i n_i``), exactly as the
  human's CFI was computed from the instrumented object.

Per contact primitive, over its steady-state frames (pad rate), the mean CFI of each is compared
with the primitive's target (``targets.for_primitive(pid).cfi_target``) and with the human's
(``primitive.cfi_mean``): relative error :math:`\|c - c^\ast\| / \|c^\ast\|` (the targets'
``cfi_relative_error``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pbd.evaluation.windows import hold_windows
from pbd.features import contact_force_index, log_cfi
from pbd.objects.mug import cfi_frame

if TYPE_CHECKING:
    from pbd.logs import DemoLog
    from pbd.primitives import PrimitiveSequence
    from pbd.targets import ForceTargets


__all__ = ["cfi_fidelity", "cfi_relative_error", "fingertip_cfi", "quat_to_matrix"]


def cfi_relative_error(achieved: ArrayLike, target: ArrayLike) -> float:
    """``‖achieved − target‖ / ‖target‖`` of two CFIs (6,) (NaN if the target is zero)."""
    a = np.asarray(achieved, dtype=np.float64)
    b = np.asarray(target, dtype=np.float64)
    nb = float(np.linalg.norm(b))
    return float(np.linalg.norm(a - b) / nb) if nb > 0 else float("nan")


def quat_to_matrix(quat: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rotation matrices (..., 3, 3) from unit quaternions (..., 4) (w, x, y, z)."""
    q = np.asarray(quat, dtype=np.float64)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    r = np.empty((*q.shape[:-1], 3, 3))
    r[..., 0, 0] = 1 - 2 * (y * y + z * z)
    r[..., 0, 1] = 2 * (x * y - z * w)
    r[..., 0, 2] = 2 * (x * z + y * w)
    r[..., 1, 0] = 2 * (x * y + z * w)
    r[..., 1, 1] = 1 - 2 * (x * x + z * z)
    r[..., 1, 2] = 2 * (y * z - x * w)
    r[..., 2, 0] = 2 * (x * z - y * w)
    r[..., 2, 1] = 2 * (y * z + x * w)
    r[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return r


def fingertip_cfi(
    forces: NDArray[np.float64],
    points: NDArray[np.float64],
    object_pose: NDArray[np.float64],
    layout: Any,
) -> NDArray[np.float64]:
    """CFI (T, 6) [N] of the fingertips' world forces (T, M, 3) at world points (T, M, 3).

    Forces and points are rotated into the object frame with ``object_pose`` (T, 7); tips without
    contact (zero force, NaN point) contribute nothing. λ and the torque origin are the layout's.
    """
    rot = quat_to_matrix(object_pose[:, 3:7])  # (T, 3, 3) object -> world
    f_obj = np.einsum("tmi,tij->tmj", forces, rot)  # R^T f, row form
    p = np.where(np.isfinite(points), points, 0.0) - object_pose[:, None, :3]
    p_obj = np.einsum("tmi,tij->tmj", p, rot)
    if f_obj.shape[1] < 3:  # pad with zero-force contacts (they add nothing to W_f W_fᵀ, W_t W_tᵀ)
        pad = 3 - f_obj.shape[1]
        f_obj = np.concatenate([f_obj, np.zeros((f_obj.shape[0], pad, 3))], axis=1)
        p_obj = np.concatenate([p_obj, np.zeros((p_obj.shape[0], pad, 3))], axis=1)
    out = np.empty((forces.shape[0], 6))
    for k in range(forces.shape[0]):
        out[k] = contact_force_index(f_obj[k], p_obj[k], torque_origin=layout.torque_origin, radius=layout.radius)
    return out


def cfi_fidelity(
    log: DemoLog, sequence: PrimitiveSequence, targets: ForceTargets | None, *, settle_window: float = 0.25
) -> dict[str, Any]:
    """Per contact primitive: robot CFI (fingertips, pads) vs target and vs human.

    Parameters
    ----------
    log : DemoLog
        Execution log.
    sequence : PrimitiveSequence
        The demo's primitives (``cfi_mean`` = the human's CFI).
    targets : ForceTargets or None
        ``for_primitive(pid).cfi_target``; without targets only the human comparison is made.

    Returns
    -------
    dict
        ``per_primitive`` {pid: {cfi_fingertips, cfi_pads, cfi_target, cfi_human, rel_error_*}},
        ``cfi_rel_error_max`` (worst fingertip-CFI error vs target over primitives),
        ``cfi_rel_error_pads_max``, ``cfi_rel_error_human_max``, ``cfi_rel_error_pads_normal_max``
        (pads vs the CFI of the targets' normal components, ``cfi_normal``: what the pads can see).
    """
    t_frames = log.time
    frame = cfi_frame(log.layout)  # the layout; for a glove (sensors on the hand) the mug's centre and r
    pads = log_cfi(log) if frame is log.layout else np.full((t_frames.shape[0], 6), np.nan)
    tc = log.channel_times("force_meas")
    idx = np.clip(np.searchsorted(tc, t_frames, side="left"), 0, max(tc.shape[0] - 1, 0))
    idx = np.minimum(idx, tc.shape[0] - 1)
    holds = hold_windows(log, settle_window=settle_window)
    per: dict[str, Any] = {}
    for pid in sorted({w.primitive for w in holds}):
        mk = np.zeros(t_frames.shape, dtype=bool)
        for w in holds:
            if w.primitive == pid:
                mk |= w.mask(t_frames)
        mk &= t_frames <= tc[-1]
        if not mk.any():
            continue
        sel = idx[mk]
        tips = fingertip_cfi(
            log.channels["force_meas"][sel],
            log.channels["contact_points"][sel],
            log.channels["object_pose"][sel],
            frame,
        )
        cmd = fingertip_cfi(
            log.channels["force_cmd"][sel],
            log.channels["contact_points"][sel],
            log.channels["object_pose"][sel],
            frame,
        )
        entry: dict[str, Any] = {
            "n_frames": int(mk.sum()),
            "cfi_fingertips": tips.mean(axis=0).tolist(),
            "cfi_fingertips_std": tips.std(axis=0).tolist(),
            "cfi_commanded": cmd.mean(axis=0).tolist(),
            "cfi_pads": pads[mk].mean(axis=0).tolist(),
            "cfi_pads_std": pads[mk].std(axis=0).tolist(),
        }
        try:
            human = sequence.primitive(pid).cfi_mean
        except Exception:  # primitive unknown to the sequence: no human reference
            human = None
        if human is not None:
            entry["cfi_human"] = np.asarray(human).tolist()
            entry["rel_error_fingertips_vs_human"] = cfi_relative_error(entry["cfi_fingertips"], human)
            entry["rel_error_pads_vs_human"] = cfi_relative_error(entry["cfi_pads"], human)
        if targets is not None:
            pt = targets.for_primitive(pid)
            if getattr(pt, "cfi_target", None) is not None:
                tgt = np.asarray(pt.cfi_target, dtype=np.float64)
                entry["cfi_target"] = tgt.tolist()
                if getattr(pt, "cfi_achieved", None) is not None:
                    entry["cfi_planned"] = np.asarray(pt.cfi_achieved, dtype=np.float64).tolist()
                entry["rel_error_fingertips_vs_target"] = cfi_relative_error(entry["cfi_fingertips"], tgt)
                entry["rel_error_pads_vs_target"] = cfi_relative_error(entry["cfi_pads"], tgt)
                entry["rel_error_commanded_vs_target"] = cfi_relative_error(entry["cfi_commanded"], tgt)
            normal = getattr(pt, "cfi_normal", None)
            if normal is not None and np.any(np.asarray(normal) != 0):
                # what the pads should read if the targets' normal components were met on the pads
                entry["cfi_planned_normal"] = np.asarray(normal, dtype=np.float64).tolist()
                entry["rel_error_pads_vs_planned_normal"] = cfi_relative_error(entry["cfi_pads"], normal)
        per[str(pid)] = entry

    def worst(key: str) -> float:
        vals = [e[key] for e in per.values() if key in e and np.isfinite(e[key])]
        return float(max(vals)) if vals else float("nan")

    return {
        "settle_window_s": settle_window,
        "per_primitive": per,
        "cfi_rel_error_max": worst("rel_error_fingertips_vs_target"),
        "cfi_rel_error_pads_max": worst("rel_error_pads_vs_target"),
        "cfi_rel_error_human_max": worst("rel_error_fingertips_vs_human"),
        "cfi_rel_error_pads_human_max": worst("rel_error_pads_vs_human"),
        "cfi_rel_error_pads_normal_max": worst("rel_error_pads_vs_planned_normal"),
    }
