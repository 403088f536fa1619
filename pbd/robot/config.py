"""Robot configurations: one TOML file per hand in the repository's ``robots/`` folder.

A config says where the URDF comes from, which frames are the fingertips, the joint
parameters that replace the URDF's (torque limit, damping, armature, friction loss), named
postures, the map from the 15 glove regions of Faria's Tekscan Grip to robot links, and where
the palm and the object sit in the scene. The keys are documented in ``docs/robots.md``::

    name = "allegro_right"
    urdf = { package = "example-robot-data", path = "robots/.../allegro_right_hand.urdf" }
    # or: urdf = "trifinger/trifinger.urdf"   (relative to the TOML file)
    fingers = ["index", "middle", "ring", "thumb"]
    fingertip_frames = ["link_3.0_tip", "link_7.0_tip", "link_11.0_tip", "link_15.0_tip"]
    tip_radius = 0.012                       # [m]
    [joints]
    torque_limit = 0.7                       # [N m], scalar or table joint -> value
    damping = 0.1                            # [N m s / rad]
    armature = 0.001                         # [kg m^2]
    frictionloss = 0.01                      # [N m]
    [postures.open]                          # joint name -> angle [rad]; missing joints: 0 clipped to limits
    [regions]                                # glove region -> link name
    [scene]
    palm_pos = [0, 0, 0]                     # [m] palm (URDF root link) in the world
    palm_rpy = [0, 0, 0]                     # [rad] URDF roll-pitch-yaw
    object_pos = [0.07, 0, 0.06]             # [m] object centre in the world
    object_rpy = [-1.5708, 0, 0]             # [rad] object frame (prism axis = its z)
    floor_z = -0.25                          # [m] height of the catching floor
    camera_offset = [0.2, -0.22, 0.12]       # [m] overview camera, relative to the object
"""

from __future__ import annotations

import importlib.metadata
import math
import os
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypedDict

import numpy as np
from numpy.typing import NDArray

from pbd import _fields
from pbd.errors import ConfigError, RobotModelError, shorten, unknown_choice
from pbd.resources import ROBOTS_ENV
from pbd.resources import robots_dir as _robots_dir
from pbd.sensing.glove import FARIA_REGIONS
from pbd.sensing.regions import canonical_region, vocabulary_text

__all__ = [
    "FARIA_REGIONS",
    "RobotConfig",
    "known_robots",
    "load_robot_config",
    "no_robots_message",
    "parse_robot_config",
    "robots_dir",
]


def robots_dir() -> Path:
    """The folder with the robot TOML files (:func:`pbd.resources.robots_dir`)."""
    return _robots_dir()


def _config_paths() -> dict[str, Path]:
    root = robots_dir()
    if not root.is_dir():
        return {}
    found: dict[str, Path] = {}
    for path in sorted(root.glob("*.toml")) + sorted(root.glob("*/*.toml")):
        found.setdefault(path.stem, path)
    return found


def no_robots_message() -> str:
    """One line saying that no robot config was found, where it was looked for and how to fix it."""
    root = robots_dir()
    where = f"${ROBOTS_ENV}={os.environ[ROBOTS_ENV]}" if os.environ.get(ROBOTS_ENV) else "the shipped robots folder"
    state = "is not a folder" if not root.is_dir() else "holds no *.toml robot config"
    return (
        f"no robot found: {root} ({where}) {state}; set {ROBOTS_ENV} to a folder of robot TOML files "
        "(see docs/robots.md) or reinstall pbd"
    )


def known_robots() -> list[str]:
    """Names of the robots shipped in ``robots/`` (TOML file stems), sorted."""
    return sorted(_config_paths())


@dataclass(frozen=True)
class RobotConfig:
    """A parsed robot TOML (see the module docstring for the keys).

    Attributes
    ----------
    name : str
    source : Path
        The TOML file.
    urdf_path : Path
        Resolved URDF file.
    mesh_dirs : tuple of Path
        Folders tried for ``package://`` meshes (the package share folder and the URDF's).
    fingers : tuple of str, (M,)
        Finger names, e.g. ("index", "middle", "ring", "thumb").
    fingertip_frames : tuple of str, (M,)
        Frame (link) whose origin is the centre of each tip sphere.
    tip_radius : float
        Tip sphere radius [m].
    torque_limit : float or dict
        [N m], scalar for every joint or per joint name.
    damping, armature, frictionloss : float
        Joint damping [N m s/rad], rotor armature [kg m^2], dry friction [N m], every joint.
    postures : dict[str, dict[str, float]]
        Named postures: joint name -> angle [rad].
    regions : dict[str, str]
        Glove region -> link name.
    palm_pos, palm_rpy : ndarray (3,)
        Pose of the URDF root link in the world [m], [rad].
    object_pos, object_rpy : ndarray (3,)
        Pose of the object frame in the world [m], [rad].
    floor_z : float
        Height of the floor that catches a released object [m].
    camera_offset : ndarray (3,)
        Position of the "overview" camera relative to the object [m] (it looks at the object).
    """

    name: str
    source: Path
    urdf_path: Path
    mesh_dirs: tuple[Path, ...]
    fingers: tuple[str, ...]
    fingertip_frames: tuple[str, ...]
    tip_radius: float
    torque_limit: float | dict[str, float]
    damping: float
    armature: float
    frictionloss: float
    postures: dict[str, dict[str, float]]
    regions: dict[str, str]
    palm_pos: NDArray[np.float64]
    palm_rpy: NDArray[np.float64]
    object_pos: NDArray[np.float64]
    object_rpy: NDArray[np.float64]
    floor_z: float
    camera_offset: NDArray[np.float64]
    raw: dict[str, Any] = field(default_factory=dict, repr=False)


def _package_share(package: str, where: str) -> Path:
    try:
        dist = importlib.metadata.distribution(package)
    except importlib.metadata.PackageNotFoundError as exc:
        raise RobotModelError(f"{where}: urdf package {package!r} is not installed (pip install {package})") from exc
    for candidate in ("cmeel.prefix/share", "share"):
        path = Path(str(dist.locate_file(candidate)))
        if path.is_dir():
            return path
    raise RobotModelError(f"{where}: package {package!r} has no 'share' folder with robot descriptions")


def _resolve_urdf(value: Any, toml_path: Path) -> tuple[Path, tuple[Path, ...]]:
    where = f"{toml_path}: key 'urdf'"
    if isinstance(value, str) and value.strip() and len(value) < 4096 and "\x00" not in value:
        path = (toml_path.parent / value).resolve()
        dirs: tuple[Path, ...] = (path.parent,)
    elif (
        isinstance(value, dict)
        and set(value) == {"package", "path"}
        and all(isinstance(v, str) and v and len(v) < 1024 for v in value.values())
    ):
        share = _package_share(str(value["package"]), where)
        path = share / str(value["package"]) / str(value["path"])
        if not path.is_file():
            path = share / str(value["path"])
        if share.resolve() not in path.resolve().parents:
            raise ConfigError(f"{where}: path {shorten(value['path'])} leaves the package's share folder {share}")
        dirs = (share, path.parent.parent / "meshes", path.parent)
    else:
        raise ConfigError(
            f"{where}: expected a path relative to the TOML or {{ package = ..., path = ... }}, got {shorten(value)}"
        )
    if not path.is_file():
        raise RobotModelError(f"{where}: URDF file {path} does not exist")
    return path, dirs


_MAX_TOML_BYTES = 4 * 2**20
_TOP_KEYS = {
    "name",
    "description",
    "urdf",
    "fingers",
    "fingertip_frames",
    "tip_radius",
    "joints",
    "postures",
    "regions",
    "scene",
    "grasp",
}
_POSITIVE_KEYS = {"tip_radius", "torque_limit"}
_TABLE_KEYS = {
    "joints": {"torque_limit", "damping", "armature", "frictionloss"},
    "scene": {"palm_pos", "palm_rpy", "object_pos", "object_rpy", "floor_z", "camera_offset"},
    "grasp": {"default_contacts", "torque_aware_selection"},
}


def _vec3(raw: dict[str, Any], key: str, default: list[float], where: str) -> NDArray[np.float64]:
    value = raw.get(key, default)
    numbers = isinstance(value, list) and all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)
    arr = np.asarray(value, dtype=np.float64) if numbers else np.array([math.nan])
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise ConfigError(f"{where}: key {key!r} must be 3 numbers, got {shorten(value)}")
    return arr


def _float(raw: dict[str, Any], key: str, where: str, default: float | None = None) -> float:
    if key not in raw:
        if default is None:
            raise ConfigError(f"{where}: missing key {key!r}")
        return default
    value = raw[key]
    positive = key in _POSITIVE_KEYS
    if (
        isinstance(value, bool)
        or not isinstance(value, int | float)
        or not math.isfinite(value)
        or value < 0
        or (positive and value == 0)
    ):
        kind = "a positive" if positive else "a non-negative"
        raise ConfigError(f"{where}: key {key!r} must be {kind} number, got {shorten(value)}")
    return float(value)


def _float_any(raw: dict[str, Any], key: str, default: float, where: str) -> float:
    value = raw.get(key, default)
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ConfigError(f"{where}: key {key!r} must be a number, got {shorten(value)}")
    return float(value)


def _read_toml(path: Path) -> dict[str, Any]:
    """The TOML table of the robot config at ``path``; ConfigError / RobotModelError saying why it cannot be read."""
    try:
        if path.is_file() and path.stat().st_size > _MAX_TOML_BYTES:
            raise ConfigError(f"{path}: {path.stat().st_size} bytes is too large for a robot config")
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise RobotModelError(f"robot config {path} does not exist") from None
    except IsADirectoryError:
        raise RobotModelError(f"robot config {path} is a directory; give a robot .toml file") from None
    except UnicodeDecodeError:
        raise ConfigError(f"{path}: not a text file; expected a robot config (.toml, see docs/robots.md)") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML: {shorten(str(exc), 160)}") from None
    except RecursionError:
        raise ConfigError(f"{path}: TOML nested too deeply to read; expected a robot config") from None
    except OSError as exc:
        raise RobotModelError(f"robot config {path}: cannot be read ({exc.strerror})") from None


def _one_or_all(names: list[str]) -> str | list[str]:
    """The one unknown name, or all of them (how :func:`pbd.errors.unknown_choice` shows either)."""
    return names[0] if len(names) == 1 else names


def _check_tables(raw: dict[str, Any], where: str) -> None:
    """Only known top-level keys and tables, each table with only its known keys; name and description text."""
    unknown_keys = sorted(set(raw) - _TOP_KEYS)
    if unknown_keys:
        raise ConfigError(unknown_choice("key", _one_or_all(unknown_keys), sorted(_TOP_KEYS), where=where))
    for table in ("joints", "postures", "regions", "scene", "grasp"):
        if table in raw and not isinstance(raw[table], dict):
            raise ConfigError(f"{where}: [{table}] must be a table, got {shorten(raw[table])}")
        extra = sorted(set(raw.get(table, {})) - _TABLE_KEYS.get(table, set(raw.get(table, {}))))
        if extra:
            valid = sorted(_TABLE_KEYS[table])
            raise ConfigError(unknown_choice("key", _one_or_all(extra), valid, where=f"{where} [{table}]"))
    if "name" in raw:
        _fields.text(raw["name"], where, "key 'name'", error=ConfigError, max_len=_fields.NAME_LENGTH)
    if "description" in raw:
        _fields.text(raw["description"], where, "key 'description'", error=ConfigError, empty=True)
    if "urdf" not in raw:
        raise ConfigError(f"{where}: missing key 'urdf'")


def _fingers(raw: dict[str, Any], where: str) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """``fingers`` and ``fingertip_frames`` (M,): non-empty lists of names of equal length."""
    fingers = raw.get("fingers")
    frames = raw.get("fingertip_frames")
    if (
        not isinstance(fingers, list)
        or not isinstance(frames, list)
        or len(fingers) != len(frames)
        or not fingers
        or not all(isinstance(x, str) for x in fingers + frames)
    ):
        raise ConfigError(
            f"{where}: 'fingers' and 'fingertip_frames' must be lists of names of equal length, got "
            f"{shorten(fingers)} and {shorten(frames)}"
        )
    return tuple(fingers), tuple(frames)


def _torque_limit(joints: dict[str, Any], where: str) -> float | dict[str, float]:
    """``[joints] torque_limit`` [N m]: one positive number, or a table joint name -> positive number."""
    tl = joints.get("torque_limit")
    if isinstance(tl, dict):
        return {str(k): _float(tl, k, where) for k in tl}
    return _float(joints, "torque_limit", where)


def _postures(raw: dict[str, Any], where: str) -> dict[str, dict[str, float]]:
    """``[postures.NAME]`` tables: posture name -> joint name -> angle [rad]."""
    postures: dict[str, dict[str, float]] = {}
    for pname, table in raw.get("postures", {}).items():
        if not isinstance(table, dict):
            raise ConfigError(f"{where} [postures.{pname}]: expected a table joint name -> angle [rad]")
        postures[str(pname)] = {}
        for jn, val in table.items():
            if isinstance(val, bool) or not isinstance(val, int | float) or not math.isfinite(val):
                raise ConfigError(f"{where} [postures.{pname}]: {jn} must be an angle [rad], got {shorten(val)}")
            postures[str(pname)][str(jn)] = float(val)
    return postures


def _regions(raw: dict[str, Any], where: str) -> dict[str, str]:
    """``[regions]``: glove region (of the hand-region vocabulary) -> link name."""
    regions = raw.get("regions", {})
    if not isinstance(regions, dict) or not all(isinstance(v, str) for v in regions.values()):
        raise ConfigError(f"{where} [regions]: expected a table glove region -> link name")
    unknown = sorted(r for r in regions if canonical_region(r) is None)
    if unknown:
        raise ConfigError(unknown_choice("hand region", unknown, [vocabulary_text()], where=f"{where} [regions]"))
    return {str(k): str(v) for k, v in regions.items()}


class _JointParameters(TypedDict):
    tip_radius: float
    damping: float
    armature: float
    frictionloss: float


class _ScenePose(TypedDict):
    palm_pos: NDArray[np.float64]
    palm_rpy: NDArray[np.float64]
    object_pos: NDArray[np.float64]
    object_rpy: NDArray[np.float64]
    floor_z: float
    camera_offset: NDArray[np.float64]


def _joint_parameters(raw: dict[str, Any], where: str) -> _JointParameters:
    """``tip_radius`` [m] and the ``[joints]`` damping, armature, friction loss (default 0) of the config."""
    joints = raw.get("joints", {})
    jwhere = f"{where} [joints]"
    return _JointParameters(
        tip_radius=_float(raw, "tip_radius", where),
        damping=_float(joints, "damping", jwhere, 0.0),
        armature=_float(joints, "armature", jwhere, 0.0),
        frictionloss=_float(joints, "frictionloss", jwhere, 0.0),
    )


def _scene_pose(raw: dict[str, Any], where: str) -> _ScenePose:
    """The ``[scene]`` table: palm and object poses, floor height, camera offset (with their defaults)."""
    scene = raw.get("scene", {})
    swhere = f"{where} [scene]"
    return _ScenePose(
        palm_pos=_vec3(scene, "palm_pos", [0.0, 0.0, 0.0], swhere),
        palm_rpy=_vec3(scene, "palm_rpy", [0.0, 0.0, 0.0], swhere),
        object_pos=_vec3(scene, "object_pos", [0.0, 0.0, 0.0], swhere),
        object_rpy=_vec3(scene, "object_rpy", [0.0, 0.0, 0.0], swhere),
        floor_z=_float_any(scene, "floor_z", -0.3, swhere),
        camera_offset=_vec3(scene, "camera_offset", [0.28, -0.30, 0.20], swhere),
    )


def parse_robot_config(path: Path) -> RobotConfig:
    """Read and check one robot TOML (frames are checked against the URDF by ``load_hand``)."""
    path = Path(path)
    raw = _read_toml(path)
    where = str(path)
    _check_tables(raw, where)
    urdf_path, mesh_dirs = _resolve_urdf(raw["urdf"], path)
    fingers, frames = _fingers(raw, where)
    torque_limit = _torque_limit(raw.get("joints", {}), f"{where} [joints]")
    postures = _postures(raw, where)
    regions = _regions(raw, where)
    return RobotConfig(
        name=str(raw.get("name", path.stem)),
        source=path,
        urdf_path=urdf_path,
        mesh_dirs=mesh_dirs,
        fingers=fingers,
        fingertip_frames=frames,
        torque_limit=torque_limit,
        postures=postures,
        regions=regions,
        **_joint_parameters(raw, where),
        **_scene_pose(raw, where),
        raw=raw,
    )


def load_robot_config(name_or_path: str | Path) -> RobotConfig:
    """Config of a shipped robot (by name, e.g. ``"allegro_right"``) or of a TOML file.

    Raises
    ------
    RobotModelError
        Unknown robot name (the message lists the known ones).
    """
    text = str(name_or_path)
    if text.endswith(".toml") or Path(text).is_file():
        return parse_robot_config(Path(text))
    paths = _config_paths()
    if not paths:
        raise RobotModelError(f"unknown robot {text!r}: {no_robots_message()}")
    if text not in paths:
        raise RobotModelError(f"{unknown_choice('robot', text, sorted(paths))} (or give a path to a .toml)")
    return parse_robot_config(paths[text])
