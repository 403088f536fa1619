"""ForceTargets: per-primitive contact-force targets for one robot and object (JSON ``pbd.targets/1``).

Saved on its own or embedded in a primitive sequence (``PrimitiveSequence.targets``), so a user
can inspect and edit it::

    {"schema": "pbd.targets/1", "robot": "allegro_right", "object": "matsuo-prism", "mu": 0.8,
     "lam": 10.43, "torque_origin": [0, 0, 0], "params": {...},
     "primitives": [{"primitive": 1, "kind": "contact",
                     "fingertips": ["link_3.0_tip", ...],      # M names, hand order
                     "fingers": ["index", ...],                 # the same, finger names
                     "active": [true, ...], "sensors": ["f4p7", ...] | null per entry,
                     "points": [[x, y, z], ...],                # (M, 3) [m] object frame
                     "normals": [[nx, ny, nz], ...],            # (M, 3) INWARD unit normals
                     "forces": [[fx, fy, fz], ...],             # (M, 3) [N] ON the object, object frame
                     "wrench": [6], "cfi_target": [6], "cfi_achieved": [6], "cfi_rel_error": 0.012,
                     "cfi_normal": [6],                         # CFI of the forces' normal parts (pads)
                     "posture": [n] | null,                     # hand.joint_names order [rad]
                     "extra": {...}}, ...]}
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pbd import _fields
from pbd._io import atomic_write_json, read_json, to_jsonable
from pbd.errors import ModelFormatError, shorten, unknown_choice
from pbd.primitives import TARGETS_SCHEMA, PrimitiveSequence, check_targets_document

__all__ = ["TARGETS_SCHEMA", "ForceTargets", "PrimitiveTargets", "weight_wrench"]


def weight_wrench(mass: float, rotation: ArrayLike, gravity: float = 9.81) -> NDArray[np.float64]:
    """Wrench (6,) the contacts must apply to hold an object of ``mass`` [kg] against gravity.

    Object frame (rotation (3, 3) of the object frame in the world, world z up), centre of mass at
    the torque origin: force ``m g R^T e_z`` [N], torque zero [N·m].
    """
    rot = np.asarray(rotation, dtype=np.float64).reshape(3, 3)
    out = np.zeros(6)
    out[:3] = mass * gravity * rot.T @ np.array([0.0, 0.0, 1.0])
    return out


_PRIMITIVE_TARGET_KEYS = {
    "primitive",
    "kind",
    "fingertips",
    "fingers",
    "active",
    "sensors",
    "points",
    "normals",
    "forces",
    "wrench",
    "cfi_target",
    "cfi_achieved",
    "cfi_rel_error",
    "cfi_normal",
    "posture",
    "extra",
}
MAX_FORCE = 1e4
"""Largest fingertip force a targets file may hold [N] (a robot hand's are a few tens of newtons)."""


def _array(d: dict[str, Any], key: str, shape: tuple[int, ...], where: str) -> NDArray[np.float64]:
    if key not in d:
        raise ModelFormatError(f"{where}: missing key {key!r}")
    arr = _fields.array(d[key], where, key, shape)
    assert arr is not None
    return arr


@dataclass
class PrimitiveTargets:
    """Targets of one primitive for the M fingertips of a hand (see the module docstring).

    Attributes
    ----------
    primitive : int
    kind : str
        "contact", "tactile" or "noncontact".
    fingertips : tuple of str, (M,)
        Fingertip frame names, hand order.
    active : ndarray of bool, (M,)
    sensors : tuple of (str or None), (M,)
        Pad each fingertip presses (None: not on a pad, or inactive).
    points : ndarray (M, 3) [m]
        Contact points on the object surface, object frame.
    normals : ndarray (M, 3)
        Inward unit normals (direction of a pushing finger's force).
    forces : ndarray (M, 3) [N]
        Target contact forces applied ON the object, object frame (zero when inactive).
    wrench : ndarray (6,)
        Net wrench the task needs [N, N·m] (force, torque about the layout's torque origin).
    cfi_target, cfi_achieved : ndarray (6,) [N]
        CFI of the primitive (target) and of ``forces`` (with the demo's λ and torque origin).
    cfi_rel_error : float
        ``‖cfi_achieved − cfi_target‖ / ‖cfi_target‖`` (0 for a noncontact primitive).
    posture : ndarray (n,) or None
        Joint angles [rad] (hand.joint_names order) that put the tips on ``points``; None: open hand.
    cfi_normal : ndarray (6,) [N]
        CFI of the normal components of ``forces`` (what the object's pads measure).
    fingers : tuple of str, (M,)
        Finger names (hand.fingers), same order as ``fingertips``.
    extra : dict
        Method details (JSON-able): match mode, search statistics, ...
    """

    primitive: int
    kind: str
    fingertips: tuple[str, ...]
    active: NDArray[np.bool_]
    sensors: tuple[str | None, ...]
    points: NDArray[np.float64]
    normals: NDArray[np.float64]
    forces: NDArray[np.float64]
    wrench: NDArray[np.float64]
    cfi_target: NDArray[np.float64]
    cfi_achieved: NDArray[np.float64]
    cfi_rel_error: float
    posture: NDArray[np.float64] | None
    cfi_normal: NDArray[np.float64] = field(default_factory=lambda: np.zeros(6))
    fingers: tuple[str, ...] = ()
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def n_contacts(self) -> int:
        """Number of fingertips M."""
        return len(self.fingertips)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (one entry of ``primitives`` in ``pbd.targets/1``)."""
        return {
            "primitive": int(self.primitive),
            "kind": self.kind,
            "fingertips": list(self.fingertips),
            "fingers": list(self.fingers),
            "active": [bool(a) for a in self.active],
            "sensors": [None if s is None else str(s) for s in self.sensors],
            "points": np.asarray(self.points).tolist(),
            "normals": np.asarray(self.normals).tolist(),
            "forces": np.asarray(self.forces).tolist(),
            "wrench": np.asarray(self.wrench).tolist(),
            "cfi_target": np.asarray(self.cfi_target).tolist(),
            "cfi_achieved": np.asarray(self.cfi_achieved).tolist(),
            "cfi_rel_error": float(self.cfi_rel_error) if math.isfinite(self.cfi_rel_error) else None,
            "cfi_normal": np.asarray(self.cfi_normal).tolist(),
            "posture": None if self.posture is None else np.asarray(self.posture).tolist(),
            "extra": to_jsonable(self.extra),
        }

    @classmethod
    def from_dict(cls, d: Any, where: str = "targets") -> PrimitiveTargets:
        """From one entry of ``primitives`` (ModelFormatError naming ``where`` and the field)."""
        if not isinstance(d, dict) or "primitive" not in d:
            raise ModelFormatError(
                f"{where}: expected an object with key 'primitive' (and fingertips, forces, ...), got {shorten(d)}"
            )
        unknown = sorted(set(d) - _PRIMITIVE_TARGET_KEYS)
        if unknown:
            raise ModelFormatError(
                unknown_choice(
                    "key", unknown if len(unknown) > 1 else unknown[0], sorted(_PRIMITIVE_TARGET_KEYS), where=where
                )
            )
        pid = _fields.integer(d["primitive"], where, "primitive")
        kind = d.get("kind", "contact")
        if kind not in ("noncontact", "contact", "tactile"):
            raise ModelFormatError(unknown_choice("kind", kind, ("noncontact", "contact", "tactile"), where=where))
        tips = d.get("fingertips")
        if not isinstance(tips, list) or not tips or not all(isinstance(t, str) for t in tips):
            raise ModelFormatError(f"{where}: 'fingertips' must be a non-empty list of names")
        m = len(tips)
        active = d.get("active")
        if not isinstance(active, list) or len(active) != m or not all(isinstance(a, bool) for a in active):
            raise ModelFormatError(f"{where}: 'active' must be {m} booleans (one per fingertip)")
        sensors = d.get("sensors")
        if sensors is None:
            sensors = [None] * m
        if not isinstance(sensors, list) or len(sensors) != m:
            raise ModelFormatError(f"{where}: 'sensors' must be {m} pad names or null")
        normals = _array(d, "normals", (m, 3), where)
        norm = np.linalg.norm(normals, axis=1)
        if np.any(np.abs(norm - 1.0) > 1e-3):
            j = int(np.argmax(np.abs(norm - 1.0)))
            raise ModelFormatError(f"{where}.normals[{j}]: length {norm[j]:.4g}, expected a unit vector")
        if not all(s is None or (isinstance(s, str) and s) for s in sensors):
            raise ModelFormatError(f"{where}: 'sensors' must be {m} pad names or null, got {shorten(sensors)}")
        forces = _array(d, "forces", (m, 3), where)
        if np.abs(forces).max(initial=0.0) > MAX_FORCE:
            raise ModelFormatError(
                f"{where}: forces: {np.abs(forces).max():.3g} N is beyond the {MAX_FORCE:g} N a fingertip target may be"
            )
        posture = d.get("posture")
        if posture is not None:
            _fields.array(posture, where, "posture", (None,))
        err = _fields.number(d.get("cfi_rel_error", 0.0), where, "cfi_rel_error", optional=True, nonnegative=True)
        fingers = d.get("fingers") or []
        if not isinstance(fingers, list) or not all(isinstance(f, str) for f in fingers):
            raise ModelFormatError(f"{where}: 'fingers' must be a list of finger names, got {shorten(fingers)}")
        return cls(
            primitive=int(pid or 0),
            kind=str(kind),
            fingertips=tuple(tips),
            active=np.array(active, dtype=bool),
            sensors=tuple(None if s is None else str(s) for s in sensors),
            points=_array(d, "points", (m, 3), where),
            normals=normals / norm[:, None],
            forces=forces,
            wrench=_array(d, "wrench", (6,), where),
            cfi_target=_array(d, "cfi_target", (6,), where),
            cfi_achieved=_array(d, "cfi_achieved", (6,), where),
            cfi_rel_error=math.inf if err is None else float(err),
            posture=None if posture is None else _array(d, "posture", (len(posture),), where),
            cfi_normal=_array(d, "cfi_normal", (6,), where) if "cfi_normal" in d else np.zeros(6),
            fingers=tuple(str(f) for f in fingers),
            extra=dict(_fields.mapping(d.get("extra"), where, "extra", optional=True)),
        )


@dataclass
class ForceTargets:
    """Force targets of every primitive of a sequence, for one robot and object.

    Attributes
    ----------
    robot : str
        Robot name (``pbd.robot.load_hand`` argument).
    object : str
        Name of the object's layout (e.g. "matsuo-prism").
    mu : float
        Friction coefficient the targets respect.
    primitives : dict of int -> PrimitiveTargets
        By primitive id.
    lam : float [1/m]
        λ = 1/r of the demonstration's layout (the CFI of the targets uses it).
    torque_origin : ndarray (3,) [m]
    params : dict
        Parameters of :func:`pbd.targets.make_targets` (JSON-able).
    """

    robot: str
    object: str
    mu: float
    primitives: dict[int, PrimitiveTargets]
    lam: float = float("nan")
    torque_origin: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))
    params: dict[str, Any] = field(default_factory=dict)

    def for_primitive(self, pid: int) -> PrimitiveTargets:
        """Targets of primitive ``pid``; ModelFormatError listing the ids that have targets."""
        try:
            return self.primitives[int(pid)]
        except KeyError:
            raise ModelFormatError(
                f"force targets for robot {self.robot!r} have no primitive {pid}; ids: {sorted(self.primitives)}"
            ) from None

    @property
    def ids(self) -> list[int]:
        """Primitive ids that have targets, ascending."""
        return sorted(self.primitives)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (schema ``pbd.targets/1``)."""
        return {
            "schema": TARGETS_SCHEMA,
            "robot": self.robot,
            "object": self.object,
            "mu": float(self.mu),
            "lam": None if not math.isfinite(self.lam) else float(self.lam),
            "torque_origin": np.asarray(self.torque_origin).tolist(),
            "params": to_jsonable(self.params),
            "primitives": [self.primitives[k].to_dict() for k in sorted(self.primitives)],
        }

    @classmethod
    def from_dict(cls, d: Any, where: str = "targets") -> ForceTargets:
        """From a ``pbd.targets/1`` document (ModelFormatError naming ``where`` and the field)."""
        check_targets_document(d, where)
        prims: dict[int, PrimitiveTargets] = {}
        for i, p in enumerate(d["primitives"]):
            pt = PrimitiveTargets.from_dict(p, f"{where}: primitives[{i}]")
            if pt.primitive in prims:
                raise ModelFormatError(f"{where}: primitives[{i}] repeats primitive id {pt.primitive}")
            prims[pt.primitive] = pt
        mu = float(_fields.number(d["mu"], where, "mu", positive=True) or 0.0)
        lam = _fields.number(d.get("lam"), where, "lam", optional=True, positive=True)
        robot = _fields.text(d["robot"], where, "robot")
        obj = _fields.text(d["object"], where, "object")
        _fields.mapping(d.get("params"), where, "params", optional=True)
        return cls(
            robot=str(robot),
            object=str(obj),
            mu=mu,
            primitives=prims,
            lam=float("nan") if lam is None else float(lam),
            torque_origin=_array(d, "torque_origin", (3,), where) if "torque_origin" in d else np.zeros(3),
            params=dict(d.get("params") or {}),
        )

    def save(self, path: str | os.PathLike[str], *, overwrite: bool = False) -> Path:
        """Write JSON atomically (refuses an existing file unless ``overwrite``)."""
        return atomic_write_json(path, self.to_dict(), overwrite=overwrite)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> ForceTargets:
        """Read ``pbd.targets/1`` JSON, or the targets embedded in a ``pbd.primitives/1`` file."""
        p = Path(path)
        d = read_json(p, "force targets (pbd.targets/1) written by `pbd targets`")
        if isinstance(d, dict) and d.get("schema") == "pbd.primitives/1":
            if d.get("targets") is None:
                raise ModelFormatError(f"{p}: primitive sequence has no embedded targets; run `pbd targets` first")
            return cls.from_dict(d["targets"], where=f"{p}: targets")
        return cls.from_dict(d, where=str(p))

    @classmethod
    def from_sequence(cls, sequence: PrimitiveSequence) -> ForceTargets:
        """The targets embedded in ``sequence.targets``."""
        if sequence.targets is None:
            raise ModelFormatError("primitive sequence has no embedded targets; run make_targets and embed first")
        return cls.from_dict(sequence.targets, where="primitive sequence: targets")

    def embed(self, sequence: PrimitiveSequence) -> PrimitiveSequence:
        """A copy of ``sequence`` with these targets in ``.targets``."""
        known = {p.id for p in sequence.primitives}
        unknown = sorted(set(self.primitives) - known)
        if unknown:
            choice = unknown_choice("primitive id", unknown, sorted(known), where="targets")
            raise ModelFormatError(f"{choice} (the targets name primitives the sequence does not have)")
        return replace(sequence, targets=self.to_dict())
