"""The MuJoCo scene an execution log was recorded in, rebuilt from the log's meta (for replay and renders).

The executor writes ``meta["scene_params"]`` with :func:`scene_params`; :func:`scene_for_log`
reads it back (with ``meta["robot"]`` and the log's layout) and builds the same scene.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from pbd.errors import LogFormatError, shorten

if TYPE_CHECKING:
    from pbd.logs import DemoLog
    from pbd.robot.scene import Scene

__all__ = ["SCENE_PARAMS", "scene_for_log", "scene_params"]

SCENE_PARAMS = frozenset({"fixture", "hinge_damping"})
"""Keys of ``meta["scene_params"]``: the keyword arguments of :func:`pbd.robot.scene.build_scene` it keeps."""


def scene_params(scene: Scene) -> dict[str, Any]:
    """Keyword arguments that rebuild the scene's object fixture (kept in the log for replay)."""
    out: dict[str, Any] = {"fixture": getattr(scene, "fixture", "hinge")}
    joint = getattr(scene.replica, "joint", None)
    if out["fixture"] == "hinge" and joint:
        out["hinge_damping"] = float(scene.model.joint(joint).damping[0])
    return out


def scene_for_log(log: DemoLog) -> Scene:
    """Rebuild the MuJoCo scene an execution log was recorded in (robot, fixture, layout from meta)."""
    from pbd.robot.config import known_robots
    from pbd.robot.scene import build_scene

    robot = log.meta.get("robot")
    if not robot:
        raise LogFormatError("log meta has no 'robot': not an execution log (record one with `pbd execute`)")
    if not isinstance(robot, str) or robot not in known_robots():
        # a name inside a file is never taken as a path (relative to the working directory or anywhere)
        raise LogFormatError(
            f"log meta 'robot' {shorten(robot)} is not a shipped robot ({', '.join(known_robots())}); "
            "the scene of this log cannot be rebuilt"
        )
    params = log.meta.get("scene_params") or {"fixture": log.meta.get("fixture", "hinge")}
    if not isinstance(params, dict) or not set(params) <= SCENE_PARAMS:
        raise LogFormatError(
            f"log meta 'scene_params' {shorten(params)}: expected an object with keys {sorted(SCENE_PARAMS)}"
        )
    return build_scene(robot, log.layout, **params)
