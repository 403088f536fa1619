"""Offscreen rendering of a Scene to PNG (software EGL by default: no GPU, no display needed).

The OpenGL backend is chosen here, per call, from ``MUJOCO_GL`` ("egl" when unset; "osmesa"
and "glfw" also work), independently of what ``import mujoco`` picked, so rendering works in
a process that imported MuJoCo before setting the variable.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from numpy.typing import NDArray

from pbd.errors import SceneError
from pbd.robot.scene import Scene

__all__ = ["gl_context", "render_frame", "render_scene"]


def gl_context(width: int, height: int) -> Any:
    """An offscreen OpenGL context for ``MUJOCO_GL`` (egl, the default; osmesa; glfw); SceneError if none."""
    backend = os.environ.get("MUJOCO_GL", "egl").strip().lower() or "egl"
    try:
        if backend == "egl":
            from mujoco.egl import GLContext
        elif backend == "osmesa":
            from mujoco.osmesa import GLContext
        elif backend == "glfw":
            from mujoco.glfw import GLContext
        else:
            raise SceneError(f"MUJOCO_GL={backend!r} is not a rendering backend; use 'egl', 'osmesa' or 'glfw'")
        ctx = GLContext(width, height)
    except (ImportError, RuntimeError, OSError) as exc:
        raise SceneError(f"cannot create an OpenGL context with MUJOCO_GL={backend!r}: {exc}") from exc
    return ctx


def render_frame(
    scene: Scene,
    *,
    camera: str | int = "overview",
    width: int = 960,
    height: int = 720,
    show_pads: bool = True,
) -> NDArray[np.uint8]:
    """Render the scene's current state, shape (height, width, 3) uint8 RGB.

    Parameters
    ----------
    camera : str or int
        Camera name or id (every scene has "overview"); -1 for MuJoCo's free camera.
    show_pads : bool
        Draw the pads (visual discs, geom group 2).
    """
    m, d = scene.model, scene.data
    if int(width) < 1 or int(height) < 1:
        raise SceneError(f"image size must be positive, got {width}x{height} (width x height in pixels)")
    if width > m.vis.global_.offwidth or height > m.vis.global_.offheight:
        raise SceneError(
            f"image {width}x{height} exceeds the offscreen buffer {m.vis.global_.offwidth}x{m.vis.global_.offheight}"
        )
    if isinstance(camera, str):
        cam_id = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_CAMERA, camera)
        if cam_id < 0:
            names = [m.camera(i).name for i in range(m.ncam)]
            raise SceneError(f"scene has no camera {camera!r}; cameras: {names}")
    else:
        cam_id = int(camera)
    cam = mujoco.MjvCamera()
    if cam_id >= 0:
        cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
        cam.fixedcamid = cam_id
    else:
        mujoco.mjv_defaultFreeCamera(m, cam)
    opt = mujoco.MjvOption()
    opt.geomgroup[2] = 1 if show_pads else 0
    opt.sitegroup[:] = 0
    ctx = gl_context(width, height)
    ctx.make_current()
    try:
        con = mujoco.MjrContext(m, mujoco.mjtFontScale.mjFONTSCALE_150)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, con)
        vscene = mujoco.MjvScene(m, maxgeom=10000)
        mujoco.mjv_updateScene(m, d, opt, None, cam, mujoco.mjtCatBit.mjCAT_ALL, vscene)
        rect = mujoco.MjrRect(0, 0, width, height)
        mujoco.mjr_render(rect, vscene, con)
        rgb = np.empty((height, width, 3), dtype=np.uint8)
        mujoco.mjr_readPixels(rgb, None, rect, con)
        con.free()
    finally:
        ctx.free()
    return np.ascontiguousarray(np.flipud(rgb))


def render_scene(
    scene: Scene,
    path: str | Path,
    *,
    camera: str | int = "overview",
    width: int = 960,
    height: int = 720,
    show_pads: bool = True,
    overwrite: bool = False,
) -> Path:
    """Render the scene's current state to a PNG file at ``path`` (written atomically); returns the path.

    Raises OutputExistsError if ``path`` exists and ``overwrite`` is false.
    """
    import imageio.v3 as iio

    from pbd._io import atomic_path, check_output_path

    check_output_path(path, overwrite=overwrite)  # before spending a render
    if Path(path).suffix.lower() != ".png":
        raise SceneError(f"{path}: the image is written as PNG; give a path ending in .png")
    image = render_frame(scene, camera=camera, width=width, height=height, show_pads=show_pads)
    out = Path(path)
    with atomic_path(out, overwrite=overwrite) as tmp:
        iio.imwrite(tmp, image, extension=".png")
    return out
