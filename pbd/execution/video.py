"""Offscreen MP4 of an execution log (software EGL by default: no GPU, no display needed).

The log keeps MuJoCo's full ``qpos`` at every pad frame (channel ``"mj_qpos"``, the demo's rate),
so an execution is replayed exactly: rebuild the scene from ``meta`` (robot, fixture, layout),
set each recorded state, render, encode with imageio-ffmpeg. One OpenGL context is kept for all
frames; the backend comes from ``MUJOCO_GL`` ("egl" when unset, "osmesa" and "glfw" also work),
independently of what ``import mujoco`` picked.
"""

from __future__ import annotations

import os
from pathlib import Path

import mujoco
import numpy as np
from numpy.typing import NDArray

from pbd._io import atomic_path
from pbd.errors import LogFormatError, SceneError
from pbd.logs import DemoLog
from pbd.progress import ProgressBar
from pbd.robot import Scene
from pbd.robot.log_scene import scene_for_log
from pbd.robot.render import gl_context

__all__ = ["FrameRenderer", "render_log_video", "scene_for_log"]


class FrameRenderer:
    """Renders frames of one MuJoCo model offscreen, reusing its GL context (close() when done)."""

    def __init__(
        self, model: mujoco.MjModel, *, width: int = 640, height: int = 480, camera: str | int = "overview"
    ) -> None:
        if width > model.vis.global_.offwidth or height > model.vis.global_.offheight:
            raise SceneError(
                f"video {width}x{height} exceeds the offscreen buffer "
                f"{model.vis.global_.offwidth}x{model.vis.global_.offheight}"
            )
        self.model, self.width, self.height = model, width, height
        self.cam = mujoco.MjvCamera()
        cam_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera) if isinstance(camera, str) else camera
        if isinstance(camera, str) and cam_id < 0:
            raise SceneError(
                f"scene has no camera {camera!r}; cameras: {[model.camera(i).name for i in range(model.ncam)]}"
            )
        if cam_id >= 0:
            self.cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
            self.cam.fixedcamid = cam_id
        else:
            mujoco.mjv_defaultFreeCamera(model, self.cam)
        self.opt = mujoco.MjvOption()
        self.opt.sitegroup[:] = 0
        self.opt.sitegroup[2] = 1
        self.ctx = gl_context(width, height)
        self.ctx.make_current()
        self.con = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_150)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self.con)
        self.vscene = mujoco.MjvScene(model, maxgeom=10000)
        # shadows and reflections cost ~5x the frame time in software rendering
        self.vscene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
        self.vscene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False
        self.rect = mujoco.MjrRect(0, 0, width, height)
        self._rgb = np.empty((height, width, 3), dtype=np.uint8)

    def render(self, data: mujoco.MjData, text: str = "") -> NDArray[np.uint8]:
        """RGB image (height, width, 3) uint8 of ``data``'s current state (after mj_forward)."""
        mujoco.mjv_updateScene(self.model, data, self.opt, None, self.cam, mujoco.mjtCatBit.mjCAT_ALL, self.vscene)
        mujoco.mjr_render(self.rect, self.vscene, self.con)
        if text:
            mujoco.mjr_overlay(
                mujoco.mjtFont.mjFONT_NORMAL, mujoco.mjtGridPos.mjGRID_TOPLEFT, self.rect, text, "", self.con
            )
        mujoco.mjr_readPixels(self._rgb, None, self.rect, self.con)
        return np.ascontiguousarray(np.flipud(self._rgb))

    def close(self) -> None:
        """Free the GL context and MuJoCo's render context."""
        self.con.free()
        self.ctx.free()


def render_log_video(
    log: DemoLog,
    path: str | os.PathLike[str],
    *,
    scene: Scene | None = None,
    width: int = 640,
    height: int = 480,
    camera: str | int = "overview",
    fps: float = 16.5,
    overwrite: bool = False,
    progress: bool = True,
) -> Path:
    """Replay an execution log offscreen into an MP4 at ``path`` (atomic); returns the path.

    Frames are the log's pad frames (``mj_qpos`` channel), every k-th one for a frame rate close
    to ``fps`` [Hz] (the video always runs in execution time). Software rendering costs ~35 ms a
    frame at 640x480 here. The overlay shows time, phase and primitive.
    """
    import imageio_ffmpeg

    if "mj_qpos" not in log.channels:
        raise LogFormatError("log has no 'mj_qpos' channel: only execution logs recorded by pbd can be replayed")
    scene = scene_for_log(log) if scene is None else scene
    qpos = log.channels["mj_qpos"]
    times = log.channel_times("mj_qpos")
    if qpos.shape[1] != scene.model.nq:
        raise LogFormatError(
            f"log's mj_qpos has {qpos.shape[1]} values per frame, the rebuilt scene has nq={scene.model.nq}"
        )
    kinds = log.meta.get("phase_kinds") or []
    phase_ch = log.channels.get("phase")
    prim_ch = log.channels.get("primitive")
    tc = log.channel_times("phase") if phase_ch is not None else None
    log_rate = float(log.rate) if np.isfinite(log.rate) and log.rate > 0 else 30.0
    stride = max(1, round(log_rate / fps)) if fps and fps > 0 else 1
    rate = log_rate / stride
    renderer = FrameRenderer(scene.model, width=width, height=height, camera=camera)
    data = mujoco.MjData(scene.model)
    bar = ProgressBar(float(times[-1]) if times.size else 0.0, "video   ", enabled=progress)
    try:
        with atomic_path(path, overwrite=overwrite) as tmp:
            writer = imageio_ffmpeg.write_frames(
                str(tmp),
                (width, height),
                fps=rate,
                codec="libx264",
                quality=7,
                macro_block_size=8,
                pix_fmt_out="yuv420p",
                ffmpeg_log_level="error",
                output_params=["-f", "mp4"],
            )
            writer.send(None)  # start the encoder
            try:
                for i in range(0, qpos.shape[0], stride):
                    data.qpos[:] = qpos[i]
                    mujoco.mj_forward(scene.model, data)
                    text = f"t = {times[i]:6.2f} s"
                    if tc is not None and tc.size and phase_ch is not None:
                        k = min(int(np.searchsorted(tc, times[i])), tc.size - 1)
                        ph = int(phase_ch[k])
                        text += f"   {kinds[ph] if ph < len(kinds) else ph}"
                        if prim_ch is not None:
                            text += f"   primitive {int(prim_ch[k])}"
                    writer.send(renderer.render(data, text))
                    bar.update(float(times[i]))
            finally:
                writer.close()
    finally:
        renderer.close()
        bar.close()
    return Path(path)
