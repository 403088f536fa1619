"""CLI: ``pbd export lerobot`` and ``pbd import lerobot`` (thin wrappers over pbd.lerobot).

Heavy modules (numpy, h5py, pyarrow) are imported inside the handlers, so registering these
commands costs nothing at ``pbd`` start-up.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from pbd._command_io import OutDir, command_io
from pbd.errors import ConfigError

__all__ = ["register", "register_import"]

_EXTRA_HINT = "pyarrow is not installed; install the LeRobot extra: pip install 'pbd[lerobot]'"


def _need_pyarrow() -> None:
    try:
        import pyarrow  # noqa: F401
    except ImportError:
        raise ConfigError(_EXTRA_HINT) from None


def _cmd_export_lerobot(args: argparse.Namespace) -> int:
    _need_pyarrow()
    from pbd.lerobot.export import export_lerobot
    from pbd.lerobot.video import MAX_VIDEO_FPS, video_beside
    from pbd.logs.hdf5 import load
    from pbd.primitives import PrimitiveSequence

    logs = [load(p) for p in args.logs]
    prims = None
    if args.primitives:
        if len(args.primitives) not in (1, len(args.logs)):
            raise ConfigError(
                f"--primitives: {len(args.primitives)} files for {len(args.logs)} logs; "
                "give one per log, or one for all"
            )
        loaded = [PrimitiveSequence.load(p) for p in args.primitives]
        prims = loaded * len(args.logs) if len(loaded) == 1 else loaded
    videos = None if args.no_video else [video_beside(p) for p in args.logs]
    res = export_lerobot(
        logs,
        args.dir,
        sources=[str(p) for p in args.logs],
        primitives=prims,
        videos=videos,
        overwrite=args.force,
        validate=False,  # load() has validated each log
    )
    keys = [k for k in res.features if k.startswith(("observation.", "action"))]
    print(
        f"wrote {res.root}: LeRobot v3.0 dataset, {res.n_episodes} episode{'s' if res.n_episodes != 1 else ''}, "
        f"{res.n_frames} frames at {res.fps} fps, {res.n_bytes / 1e6:.3g} MB; features {', '.join(keys)}"
    )
    if videos is not None and not res.video and any(v is not None for v in videos):
        missing = [str(p) for p, v in zip(args.logs, videos, strict=True) if v is None]
        why = f"no MP4 beside {missing[0]}" if missing else f"{res.fps} fps is above {MAX_VIDEO_FPS} fps"
        print(f"no video feature: {why}")
    return 0


def _cmd_import_lerobot(args: argparse.Namespace) -> int:
    _need_pyarrow()
    from pbd._io import check_output_path
    from pbd.lerobot.reader import read_lerobot
    from pbd.lerobot.video import extract_video
    from pbd.logs.hdf5 import save
    from pbd.logs.reference import reference_layout

    layout = reference_layout(args.layout) if args.layout is not None else None
    episodes = read_lerobot(args.dir, layout=layout, feature=args.feature)
    out = Path(args.output)
    if out.exists() and not out.is_dir():
        raise ConfigError(f"{out}: exists and is not a folder; -o takes the folder the logs go to")
    plan = []
    for ep in episodes:
        stem = f"episode_{ep.index:06d}"
        h5 = out / f"{stem}.h5"
        pj = out / f"{stem}.primitives.json" if ep.primitives is not None else None
        vids = {key: out / (f"{stem}.mp4" if len(ep.videos) == 1 else f"{stem}.{key}.mp4") for key in ep.videos}
        for p in (h5, pj, *vids.values()):
            if p is not None:
                check_output_path(p, overwrite=args.force)
        plan.append((ep, h5, pj, vids))
    n_videos = 0
    for ep, h5, pj, vids in plan:
        save(ep.log, h5, overwrite=args.force)
        if pj is not None and ep.primitives is not None:
            ep.primitives.save(pj, overwrite=args.force)
        for key, dst in vids.items():
            v = ep.videos[key]
            extract_video(v.file, dst, v.start, v.end, v.shared)
            n_videos += 1
    n = sum(ep.log.n_frames for ep in episodes)
    print(
        f"wrote {len(plan)} log{'s' if len(plan) != 1 else ''} to {out}/ (episode_XXXXXX.h5): {n} frames x "
        f"{episodes[0].log.n_sensors} sensors ({episodes[0].log.layout.reading_units})"
        + (f", {n_videos} video{'s' if n_videos != 1 else ''} (.mp4)" if n_videos else "")
    )
    return 0


def register_import(import_subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add ``lerobot`` beside ``csv`` / ``tekscan`` under ``pbd import``."""
    p = import_subparsers.add_parser(
        "lerobot",
        help="LeRobot v3 dataset folder: one .h5 log per episode",
        description="Read a LeRobot v3 dataset (meta/info.json, meta/episodes, data/*.parquet) into demo logs, one "
        "episode_XXXXXX.h5 per episode in OUT_DIR. A dataset written by `pbd export lerobot` comes back exactly; "
        "for another dataset, --layout says where the sensors of its tactile feature (a vector or a pressure "
        "grid) are (cell mapping: docs/lerobot.md).",
    )
    p.add_argument("dir", metavar="DIR", help="the dataset folder")
    p.add_argument(
        "--layout",
        metavar="L.json",
        help="pbd.layout/1 JSON (or prism / glove) of the tactile feature; optional for datasets pbd wrote",
    )
    p.add_argument("--feature", metavar="KEY", help="the tactile feature (default: pbd's, or the only observation.*)")
    p.add_argument("-o", "--output", required=True, metavar="OUT_DIR", help="folder for the .h5 logs")
    p.add_argument("--force", action="store_true", help="overwrite existing logs in OUT_DIR")
    p.set_defaults(
        func=command_io(
            _cmd_import_lerobot, inputs=("dir",), out_dirs=(OutDir("output", ("*.h5",)),), positional=("dir",)
        )
    )


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add ``export`` (with its ``lerobot`` format) to the ``pbd`` parser."""
    exp = subparsers.add_parser("export", help="export logs to another ecosystem's format (LeRobot v3)")
    esub = exp.add_subparsers(dest="export_format", metavar="FORMAT", required=True)
    p = esub.add_parser(
        "lerobot",
        help="LeRobot v3 dataset: one episode per log (Parquet + meta/info.json)",
        description="Write the logs as a LeRobot v3.0 dataset in DIR, one episode per log: readings as "
        "observation.tactile (sensor names), an execution log's q/forces as observation.state and torques as "
        "action, each frame's primitive as subtask_index, ground-truth labels as label_index, the layout and "
        "units in meta/pbd.json, the MP4 beside a log (LOG.mp4) as its video. Mapping: docs/lerobot.md.",
    )
    p.add_argument("dir", metavar="DIR", help="the dataset folder to create")
    p.add_argument("logs", nargs="+", metavar="LOG.h5", help="demo or execution logs, one episode each")
    p.add_argument(
        "--primitives",
        nargs="+",
        metavar="P.json",
        help="primitive sequences (pbd segment): one per log, or one for all; each frame's primitive is its subtask",
    )
    p.add_argument("--no-video", action="store_true", help="do not add the MP4 beside a log as its video")
    p.add_argument("--force", action="store_true", help="replace an existing dataset in DIR")
    p.set_defaults(
        func=command_io(
            _cmd_export_lerobot, inputs=("logs",), out_dirs=(OutDir("dir", ("*",)),), positional=("dir", "logs")
        )
    )
