"""An episode's video: the MP4 beside a log (``exec.h5`` -> ``exec.mp4``), at the dataset's frame rate.

LeRobot decodes the video frame of each data frame at ``from_timestamp + timestamp``, so the
video must have a frame at every frame time. pbd's renders run at their own rate (e.g. half
the pad rate), so the video is re-encoded with ffmpeg (imageio-ffmpeg's binary) at the
dataset's fps, repeating frames where needed (H.264, yuv420p).
"""

from __future__ import annotations

import subprocess
from pathlib import Path
from typing import Any

from pbd.errors import ConfigError, LogFormatError
from pbd.lerobot.stats import FeatureStats

__all__ = ["MAX_VIDEO_FPS", "VIDEO_KEY", "encode_video", "extract_video", "video_beside", "video_stats"]

_STATS_FRAMES = 100
"""Frames sampled (evenly) for a video's statistics."""

VIDEO_KEY = "observation.images.scene"
"""Feature key of the rendered scene video."""

MAX_VIDEO_FPS = 120
"""Datasets faster than this (e.g. a 500 Hz glove) get no video feature: a 500 fps video of a
16 fps render would be mostly repeated frames."""


def video_beside(log_path: str | Path) -> Path | None:
    """The MP4 with the log's stem in the log's folder, if there is one."""
    p = Path(log_path).with_suffix(".mp4")
    return p if p.is_file() else None


def _ffmpeg(args: list[str], what: str, *, failure: str | None = None, hint: str = "") -> None:
    """Run ffmpeg quietly with ``args``; a failure is a one-line error about ``what``.

    ``failure`` replaces the default "``what``: ffmpeg failed" text; ``hint`` ends the message given
    when ffmpeg cannot be started at all.
    """
    import imageio_ffmpeg

    cmd = [imageio_ffmpeg.get_ffmpeg_exe(), "-hide_banner", "-loglevel", "error", "-y", *args]
    try:
        run = subprocess.run(cmd, capture_output=True, text=True, check=False)
    except OSError as exc:
        raise ConfigError(f"cannot run ffmpeg for {what} ({exc}){hint}") from None
    if run.returncode != 0:
        detail = (run.stderr.strip().splitlines() or ["unknown error"])[-1]
        raise LogFormatError(f"{failure or f'{what}: ffmpeg failed'} ({detail})")


def extract_video(src: Path, dst: Path, start: float, end: float, shared: bool) -> Path:
    """An episode's video ``[start, end)`` [s] of ``src`` as its own MP4 ``dst``.

    A file that holds this episode only (pbd's datasets) is copied byte for byte; a file shared
    with other episodes (LeRobot concatenates them) is cut and re-encoded (H.264).
    """
    import shutil

    dst.parent.mkdir(parents=True, exist_ok=True)
    if not shared and start == 0.0:
        shutil.copyfile(src, dst)
        return dst
    _ffmpeg(
        ["-ss", f"{start:.6f}", "-to", f"{end:.6f}", "-i", str(src), "-c:v", "libx264", "-preset", "veryfast",
         "-pix_fmt", "yuv420p", "-an", str(dst)],
        str(src),
    )  # fmt: skip
    return dst


def video_stats(path: Path, n_frames: int) -> FeatureStats:
    """Per-channel pixel statistics of the video at ``path``, LeRobot's way for images.

    Up to :data:`_STATS_FRAMES` frames, evenly spaced over the ``n_frames`` of the episode, as
    float values in [0, 1]; each statistic has shape (3, 1, 1) (channel-first), ``count`` is
    the number of frames sampled.
    """
    import imageio.v3 as iio
    import numpy as np

    step = max(1, n_frames // _STATS_FRAMES)
    frames = [f for i, f in enumerate(iio.imiter(path, plugin="FFMPEG")) if i % step == 0]
    if not frames:
        raise LogFormatError(f"{path}: the video has no frames")
    x = np.stack(frames).astype(np.float64) / 255.0  # (F, H, W, 3)
    axes = (0, 1, 2)

    def chw(a: Any) -> Any:
        return np.asarray(a).reshape(3, 1, 1)

    return FeatureStats(
        min=chw(x.min(axis=axes)),
        max=chw(x.max(axis=axes)),
        mean=chw(x.mean(axis=axes)),
        std=chw(x.std(axis=axes)),
        count=len(frames),
    )


def encode_video(src: Path, dst: Path, rate: float, n_frames: int) -> dict[str, Any]:
    """Re-encode ``src`` at the log's frame ``rate`` [Hz] into ``dst``; return the video's feature declaration.

    The rate is kept as a fraction (e.g. 100/3 for a 33.33 Hz log), so frame ``k`` of the video
    sits at ``k / rate``, the ``timestamp`` of data frame ``k`` (the MP4 is taken to start at the
    log's first frame, as pbd's renders do); frames past the episode's ``n_frames`` are dropped.

    Raises
    ------
    LogFormatError
        ``src`` cannot be decoded.
    """
    from fractions import Fraction

    import imageio.v3 as iio

    fps = Fraction(rate).limit_denominator(1001)
    try:
        meta = iio.immeta(src, plugin="FFMPEG")
    except Exception as exc:  # imageio raises many types for a broken file
        raise LogFormatError(f"{src}: not a readable video ({type(exc).__name__}: {exc})") from None
    width, height = (int(x) for x in meta.get("size", (0, 0)))
    dst.parent.mkdir(parents=True, exist_ok=True)
    _ffmpeg(
        [
            "-i",
            str(src),
            "-vf",
            f"fps={fps.numerator}/{fps.denominator}",
            "-frames:v",
            str(int(n_frames)),
            "-c:v",
            "libx264",
            "-preset",
            "veryfast",
            "-pix_fmt",
            "yuv420p",
            "-an",
            str(dst),
        ],
        f"encoding {src}",
        failure=f"{src}: ffmpeg could not re-encode it at {float(fps):g} fps",
        hint="; pass --no-video",
    )
    return {
        "dtype": "video",
        "shape": [height, width, 3],
        "names": ["height", "width", "channels"],
        "info": {
            "video.height": height,
            "video.width": width,
            "video.codec": "h264",
            "video.pix_fmt": "yuv420p",
            "video.is_depth_map": False,
            "video.fps": round(float(fps)),
            "video.channels": 3,
            "has_audio": False,
        },
    }
