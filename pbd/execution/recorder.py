"""Preallocated recording buffers of an execution, and their conversion to a :class:`~pbd.logs.DemoLog`.

Two time bases:

* **pad frames** at the demo's rate: the replica's pad readings (the log's ``readings``, so the
  execution is featurized and segmented like the demo) and the full MuJoCo ``qpos`` (channel
  ``"mj_qpos"``, for replay/video);
* **control steps** at the control rate: the robot channels below, each with
  ``channel_time[name]`` = the time of the state the command was computed from.

Robot channels (world frame, control rate)
-----------------------------------------
``q`` (T_c, n) [rad], ``dq`` (T_c, n) [rad/s], ``tau`` (T_c, n) [N m] (hand ``joint_names`` order),
``force_target`` (T_c, M, 3) [N] ramped targets, ``force_cmd`` (T_c, M, 3) [N] the controller's
commanded contact forces, ``force_meas`` (T_c, M, 3) [N] the simulator's contact force of each
fingertip on the object, ``contact_points`` (T_c, M, 3) [m], ``contact_mask`` (T_c, M) bool
(fingertip touching the object), ``force_active`` (T_c, M) bool (fingertip under force control),
``object_pose`` (T_c, 7) position [m] + quaternion (w, x, y, z), ``primitive`` (T_c,) int (the
demo's primitive at that time), ``phase`` (T_c,) int (index into
:data:`pbd.execution.schedule.PHASE_KINDS`), ``qp_status`` (T_c,) int (codes in
``meta["qp_status_codes"]``), ``fallback`` (T_c,) bool.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pbd.logs import DemoLog
from pbd.sensing import SensorLayout

__all__ = ["CONTROL_CHANNELS", "ExecutionRecorder"]

CONTROL_CHANNELS = (
    "q",
    "dq",
    "tau",
    "force_target",
    "force_cmd",
    "force_meas",
    "contact_points",
    "contact_mask",
    "force_active",
    "object_pose",
    "primitive",
    "phase",
    "qp_status",
    "fallback",
)


class ExecutionRecorder:
    """Buffers for ``n_steps`` control steps and the pad frames of ``duration`` seconds at ``pad_rate``.

    The executor writes rows in place (``rec.q[k] = q``) and bumps :attr:`n_steps_done` /
    :attr:`n_frames_done`; nothing is allocated per step.
    """

    def __init__(
        self,
        *,
        n_steps: int,
        control_dt: float,
        n_joints: int,
        n_tips: int,
        n_pads: int,
        n_qpos: int,
        pad_rate: float,
        duration: float,
    ) -> None:
        self.control_dt = float(control_dt)
        self.pad_rate = float(pad_rate)
        n, m = n_joints, n_tips
        self.step_time = np.arange(n_steps, dtype=np.float64) * self.control_dt
        self.q = np.zeros((n_steps, n))
        self.dq = np.zeros((n_steps, n))
        self.tau = np.zeros((n_steps, n))
        self.force_target = np.zeros((n_steps, m, 3))
        self.force_cmd = np.zeros((n_steps, m, 3))
        self.force_meas = np.zeros((n_steps, m, 3))
        self.contact_points = np.zeros((n_steps, m, 3))
        self.contact_mask = np.zeros((n_steps, m), dtype=bool)
        self.force_active = np.zeros((n_steps, m), dtype=bool)
        self.object_pose = np.zeros((n_steps, 7))
        self.primitive = np.zeros(n_steps, dtype=np.int32)
        self.phase = np.zeros(n_steps, dtype=np.int8)
        self.qp_status = np.zeros(n_steps, dtype=np.int8)
        self.fallback = np.zeros(n_steps, dtype=bool)
        n_frames = math.floor(duration * self.pad_rate + 1e-9) + 1
        self.frame_time = np.arange(n_frames, dtype=np.float64) / self.pad_rate
        self.readings = np.zeros((n_frames, n_pads))
        self.mj_qpos = np.zeros((n_frames, n_qpos))
        self.n_steps_done = 0
        self.n_frames_done = 0
        self.status_codes: dict[str, int] = {}

    @property
    def n_steps(self) -> int:
        """Control steps the buffers hold."""
        return int(self.step_time.shape[0])

    @property
    def n_frames(self) -> int:
        """Pad frames the buffers hold."""
        return int(self.frame_time.shape[0])

    def status_code(self, status: str) -> int:
        """Integer code of a QP status string (assigned on first sight)."""
        code = self.status_codes.get(status)
        if code is None:
            code = self.status_codes[status] = len(self.status_codes)
        return code

    def to_log(self, layout: SensorLayout, meta: dict[str, Any]) -> DemoLog:
        """The recorded part as a DemoLog (pad frames as readings, robot channels on ``channel_time``)."""
        k, f = self.n_steps_done, self.n_frames_done
        if f == 0:  # interrupted before the first pad frame: keep one all-zero frame
            f = 1
        readings = np.clip(self.readings[:f], 0.0, layout.saturation if layout.saturation else np.inf)
        channels: dict[str, NDArray[Any]] = {name: getattr(self, name)[:k].copy() for name in CONTROL_CHANNELS}
        ctime = {name: self.step_time[:k].copy() for name in CONTROL_CHANNELS}
        channels["mj_qpos"] = self.mj_qpos[:f].copy()
        ctime["mj_qpos"] = self.frame_time[:f].copy()
        meta = dict(meta)
        meta["qp_status_codes"] = dict(self.status_codes)
        meta["control_rate"] = 1.0 / self.control_dt
        meta["rate"] = self.pad_rate
        return DemoLog(
            time=self.frame_time[:f].copy(),
            readings=readings,
            layout=layout,
            labels=None,
            meta=meta,
            channels=channels,
            channel_time=ctime,
        )
