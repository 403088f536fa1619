r"""Object creep during holds: how fast the held object moves while the grasp should keep it still.

Over each steady hold window (:func:`pbd.evaluation.windows.hold_windows`) the recorded object
pose (channel ``object_pose``, (T, 7): position [m] + quaternion (w, x, y, z)) is reduced to

* the **translation** :math:`p(t) - p(t_0)` [m] (world frame) and
* the **rotation vector** :math:`\log(R(t_0)^\top R(t))` [rad] (object frame at the hold's start),

and each is fitted by least squares with a straight line in time. The creep speed is the norm of
the fitted slope: :math:`\|\dot p\|` [m/s] and :math:`\|\dot\theta\|` [rad/s]. A line fit, not the
end-to-end difference, so that a settling wobble at the start of the hold does not count as creep
and a constant creep is measured exactly whatever the window length.

MuJoCo's soft contacts let a pinched object creep slowly even with elliptic cones and a high
``impratio``; ``opt.noslip_iterations`` adds a post-processing pass that removes it
(``bench/creep.py`` measures both, docs/execution.md gives the figures).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from pbd.evaluation.windows import hold_windows

if TYPE_CHECKING:
    from pbd.logs import DemoLog


__all__ = ["line_slope", "object_creep", "rotation_vectors"]

_MIN_SAMPLES = 3


def line_slope(t: NDArray[np.float64], x: NDArray[np.float64]) -> NDArray[np.float64]:
    """Least-squares slope (D,) of samples ``x`` (K, D) against times ``t`` (K,) [units of x per s]."""
    t = np.asarray(t, dtype=np.float64)
    x = np.asarray(x, dtype=np.float64).reshape(t.shape[0], -1)
    tc = t - t.mean()
    den = float(tc @ tc)
    if den <= 0.0:
        return np.zeros(x.shape[1])
    return np.asarray(tc @ (x - x.mean(axis=0)) / den)


def rotation_vectors(quat_wxyz: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rotation vectors (K, 3) [rad] of each orientation relative to the first, in the first's frame.

    ``quat_wxyz`` (K, 4): unit quaternions (w, x, y, z), as MuJoCo and the execution log store them.
    """
    from scipy.spatial.transform import Rotation

    q = np.asarray(quat_wxyz, dtype=np.float64)
    rot = Rotation.from_quat(q[:, [1, 2, 3, 0]])
    return np.asarray((rot[0].inv() * rot).as_rotvec())


def object_creep(log: DemoLog, *, settle_window: float = 0.25) -> dict[str, Any]:
    """Creep speed of the object over each steady hold of an execution log.

    Parameters
    ----------
    log : DemoLog
        Execution log with channel ``object_pose`` (T_c, 7) and a schedule in its meta.
    settle_window : float
        Start of each hold left out [s] (as for the force-tracking figures).

    Returns
    -------
    dict
        ``per_hold``: list of ``{"primitive", "start", "end", "speed_m_s", "rate_rad_s"}``;
        ``speed_m_s`` / ``rate_rad_s``: the worst over holds (0.0 without holds);
        ``speed_mean_m_s`` / ``rate_mean_rad_s``: the mean over holds.
    """
    pose = np.asarray(log.channels["object_pose"], dtype=np.float64)
    t = log.channel_times("object_pose")
    per_hold: list[dict[str, Any]] = []
    for w in hold_windows(log, settle_window=settle_window):
        i = np.flatnonzero(w.mask(t))
        if i.size < _MIN_SAMPLES or not np.isfinite(pose[i]).all():
            continue
        ti = t[i]
        lin = line_slope(ti, pose[i, :3] - pose[i[0], :3])
        ang = line_slope(ti, rotation_vectors(pose[i, 3:7]))
        per_hold.append(
            {
                "primitive": w.primitive,
                "start": w.start,
                "end": w.end,
                "speed_m_s": float(np.linalg.norm(lin)),
                "rate_rad_s": float(np.linalg.norm(ang)),
            }
        )
    speeds = [h["speed_m_s"] for h in per_hold]
    rates = [h["rate_rad_s"] for h in per_hold]
    return {
        "settle_window_s": settle_window,
        "per_hold": per_hold,
        "speed_m_s": max(speeds, default=0.0),
        "rate_rad_s": max(rates, default=0.0),
        "speed_mean_m_s": float(np.mean(speeds)) if speeds else 0.0,
        "rate_mean_rad_s": float(np.mean(rates)) if rates else 0.0,
    }
