"""Primitives and primitive sequences: the hand-off from "understand the human" to "drive the robot".

A :class:`PrimitiveSequence` is what segmentation produces and what the target mapping and the
execution consume. It is saved as JSON (schema ``pbd.primitives/1``, no pickle)::

    {"schema": "pbd.primitives/1", "source": "demos/screw.h5", "method": "cfi",
     "params": {...}, "rate": 33.0, "layout": {<pbd.layout/1>},
     "primitives": [{"id": 0, "kind": "noncontact", "n_frames": 120, "label": "noncontact",
                     "cfi_mean": [6], "cfi_std": [6], "U_f": [[3x3]], "U_t": [[3x3]],
                     "force_moment": [[3x3]], "torque_moment": [[3x3]], "mean_forces": [N],
                     "region_levels": {...}, "region_means": {...}, "extra": {...}}, ...],
     "segments": [{"primitive": 0, "start": 0.0, "end": 3.97}, ...],
     "targets": null | {<pbd.targets/1>}}

Segments give the times [s] of their first and last frame (inclusive) and cover every frame in
order. Primitive ids are numbered in order of first appearance.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pbd import _fields
from pbd._io import atomic_write_json, read_json, to_jsonable
from pbd.errors import ModelFormatError, shorten, unknown_choice
from pbd.sensing.layout import SensorLayout

__all__ = [
    "PRIMITIVES_SCHEMA",
    "TARGETS_SCHEMA",
    "Primitive",
    "PrimitiveKind",
    "PrimitiveSequence",
    "Segment",
    "check_targets_document",
    "segments_from_labels",
]

PRIMITIVES_SCHEMA = "pbd.primitives/1"
TARGETS_SCHEMA = "pbd.targets/1"
"""Schema of the force targets a sequence may embed (:class:`pbd.targets.ForceTargets`)."""
TARGETS_KEYS = frozenset({"schema", "robot", "object", "mu", "lam", "torque_origin", "params", "primitives"})
"""Top-level keys of a ``pbd.targets/1`` document."""
PrimitiveKind = Literal["noncontact", "contact", "tactile"]
_KINDS = ("noncontact", "contact", "tactile")
_METHODS = ("cfi", "raw", "tactile", "")
_PRIMITIVE_KEYS = {
    "id",
    "kind",
    "n_frames",
    "label",
    "cfi_mean",
    "cfi_std",
    "U_f",
    "U_t",
    "force_moment",
    "torque_moment",
    "mean_forces",
    "region_levels",
    "region_means",
    "extra",
}
_PRIMITIVE_ARRAYS = (
    ("cfi_mean", (6,)),
    ("cfi_std", (6,)),
    ("U_f", (3, 3)),
    ("U_t", (3, 3)),
    ("force_moment", (3, 3)),
    ("torque_moment", (3, 3)),
    ("mean_forces", (None,)),
)
_SEQUENCE_KEYS = {"schema", "source", "method", "params", "rate", "layout", "primitives", "segments", "targets"}


def check_targets_document(d: Any, where: str = "targets") -> None:
    """Check the envelope of a ``pbd.targets/1`` document (raise :class:`ModelFormatError`).

    A JSON object of that schema with only its keys, ``robot``, ``object``, ``mu`` and a non-empty
    list ``primitives`` of objects. What a sequence checks of the targets it embeds; the per-primitive
    contents are checked where the targets are read (:meth:`pbd.targets.ForceTargets.from_dict`,
    which starts with this check).
    """
    if not isinstance(d, dict):
        raise ModelFormatError(f"{where}: expected a JSON object with schema {TARGETS_SCHEMA!r}, got {shorten(d)}")
    if d.get("schema") != TARGETS_SCHEMA:
        raise ModelFormatError(f"{where}: schema {shorten(d.get('schema'))} is not {TARGETS_SCHEMA!r}")
    unknown = sorted(set(d) - TARGETS_KEYS)
    if unknown:
        raise ModelFormatError(unknown_choice("key", unknown, sorted(TARGETS_KEYS), where=where))
    for key in ("robot", "object", "mu", "primitives"):
        if key not in d:
            raise ModelFormatError(f"{where}: missing key {key!r}")
    if not isinstance(d["primitives"], list):
        raise ModelFormatError(f"{where}: 'primitives' must be a list of per-primitive targets")
    if not d["primitives"]:
        raise ModelFormatError(f"{where}: 'primitives' is empty; expected the targets of each primitive")
    for i, p in enumerate(d["primitives"]):
        if not isinstance(p, dict) or "primitive" not in p:
            raise ModelFormatError(
                f"{where}: primitives[{i}]: expected an object with key 'primitive' (and fingertips, forces, ...), "
                f"got {shorten(p)}"
            )


def _arr(value: Any, shape: tuple[int, ...] | None, what: str) -> NDArray[np.float64] | None:
    if value is None:
        return None
    try:
        a = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ModelFormatError(f"{what}: expected numbers, got {value!r}") from None
    if shape is not None and a.shape != shape:
        raise ModelFormatError(f"{what}: expected shape {shape}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ModelFormatError(f"{what}: contains non-finite values")
    return a


@dataclass
class Primitive:
    """One primitive: a cluster of frames with a common contact-force (or tactile) signature.

    Attributes
    ----------
    id : int
        Primitive id (order of first appearance in the source log).
    kind : {"noncontact", "contact", "tactile"}
        "noncontact": no (or near-zero) contact force: the hand opens.
    n_frames : int
        Frames of the source log assigned to it.
    label : str or None
        Majority ground-truth label of its frames, if the log had labels (for reading only).
    cfi_mean, cfi_std : ndarray (6,) or None
        Mean and standard deviation of the contact force index (σ_f1..3 [N], σ_t1..3 [N]).
    U_f, U_t : ndarray (3, 3) or None
        Principal force/torque directions (columns, object frame) of the representative frame.
    force_moment, torque_moment : ndarray (3, 3) or None
        Second moments S_f = W_f W_fᵀ [N²] and S_t = W_t W_tᵀ [N²] of the representative frame.
    mean_forces : ndarray (N,) or None
        Mean normal force of each sensor over the primitive's frames [N].
    region_levels : dict of str -> str or None
        Tactile: most probable activation level per region (NotActive/LowActive/HighActive).
    region_means : dict of str -> float or None
        Tactile: mean region intensity (reading units).
    extra : dict
        Method-specific additions (JSON-able).
    """

    id: int
    kind: PrimitiveKind
    n_frames: int = 0
    label: str | None = None
    cfi_mean: NDArray[np.float64] | None = None
    cfi_std: NDArray[np.float64] | None = None
    U_f: NDArray[np.float64] | None = None
    U_t: NDArray[np.float64] | None = None
    force_moment: NDArray[np.float64] | None = None
    torque_moment: NDArray[np.float64] | None = None
    mean_forces: NDArray[np.float64] | None = None
    region_levels: dict[str, str] | None = None
    region_means: dict[str, float] | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (``primitives[i]`` of ``pbd.primitives/1``)."""
        d: dict[str, Any] = {"id": int(self.id), "kind": self.kind, "n_frames": int(self.n_frames), "label": self.label}
        for key in ("cfi_mean", "cfi_std", "U_f", "U_t", "force_moment", "torque_moment", "mean_forces"):
            v = getattr(self, key)
            d[key] = None if v is None else np.asarray(v).tolist()
        d["region_levels"] = self.region_levels
        d["region_means"] = self.region_means
        d["extra"] = to_jsonable(self.extra)
        return d

    @classmethod
    def from_dict(cls, d: Any, where: str = "primitive") -> Primitive:
        """Build from its JSON object, checking every field (``where`` names the file and the entry)."""
        if not isinstance(d, dict) or "id" not in d or "kind" not in d:
            raise ModelFormatError(f"{where}: a primitive is an object with at least 'id' and 'kind', got {shorten(d)}")
        unknown = sorted(set(d) - _PRIMITIVE_KEYS)
        if unknown:
            raise ModelFormatError(unknown_choice("key", unknown, sorted(_PRIMITIVE_KEYS), where=where))
        pid = _fields.integer(d["id"], where, "id")
        if d["kind"] not in _KINDS:
            raise ModelFormatError(unknown_choice("kind", d["kind"], _KINDS, where=where))
        arrays = {key: _fields.array(d.get(key), where, key, shape, optional=True) for key, shape in _PRIMITIVE_ARRAYS}
        if arrays["cfi_std"] is not None and np.any(arrays["cfi_std"] < 0):
            raise ModelFormatError(f"{where}: cfi_std: expected standard deviations >= 0, got {shorten(d['cfi_std'])}")
        for key in ("force_moment", "torque_moment"):  # second moments sum_i f_i f_i^T: symmetric, PSD
            m = arrays[key]
            if m is not None:
                scale = max(1.0, float(np.abs(m).max()))
                if np.abs(m - m.T).max() > 1e-6 * scale or np.linalg.eigvalsh(0.5 * (m + m.T)).min() < -1e-6 * scale:
                    raise ModelFormatError(
                        f"{where}: {key}: expected a symmetric positive semi-definite 3 x 3 matrix "
                        f"(a second moment sum f f^T), got {shorten(d[key])}"
                    )
        levels = _fields.mapping(d.get("region_levels"), where, "region_levels", optional=True)
        for region, level in levels.items():
            _fields.text(level, where, f"region_levels.{region}")
        means = _fields.mapping(d.get("region_means"), where, "region_means", optional=True)
        for region, value in means.items():
            _fields.number(value, where, f"region_means.{region}")
        return cls(
            id=int(pid or 0),
            kind=d["kind"],
            n_frames=int(_fields.integer(d.get("n_frames", 0), where, "n_frames") or 0),
            label=_fields.text(d.get("label"), where, "label", optional=True, empty=True),
            cfi_mean=arrays["cfi_mean"],
            cfi_std=arrays["cfi_std"],
            U_f=arrays["U_f"],
            U_t=arrays["U_t"],
            force_moment=arrays["force_moment"],
            torque_moment=arrays["torque_moment"],
            mean_forces=arrays["mean_forces"],
            region_levels=None if d.get("region_levels") is None else dict(levels),
            region_means=None if d.get("region_means") is None else {k: float(v) for k, v in means.items()},
            extra=dict(_fields.mapping(d.get("extra"), where, "extra", optional=True)),
        )


@dataclass(frozen=True)
class Segment:
    """A run of frames of one primitive: times [s] of its first and last frame (inclusive)."""

    primitive: int
    start: float
    end: float

    @property
    def duration(self) -> float:
        """``end - start`` [s]."""
        return self.end - self.start


def segments_from_labels(time: ArrayLike, labels: ArrayLike) -> list[Segment]:
    """Run-length encode per-frame primitive ids (T,) at ``time`` (T,) [s] into segments."""
    t = np.asarray(time, dtype=np.float64)
    lab = np.asarray(labels)
    if t.shape != lab.shape or t.ndim != 1 or t.size == 0:
        raise ModelFormatError(f"time and labels must be equal non-empty 1-D arrays, got {t.shape} and {lab.shape}")
    change = np.flatnonzero(lab[1:] != lab[:-1]) + 1
    starts = np.concatenate(([0], change))
    ends = np.concatenate((change - 1, [t.size - 1]))
    return [Segment(int(lab[s]), float(t[s]), float(t[e])) for s, e in zip(starts, ends, strict=True)]


@dataclass
class PrimitiveSequence:
    """Primitives found in a log and the order/timing in which the demonstrator used them.

    Attributes
    ----------
    primitives : list of Primitive
        Distinct primitives, ids 0..K-1 in order of first appearance.
    segments : list of Segment
        Consecutive segments covering every frame of the source in order.
    source : str
        The source log (path or description).
    method : str
        "cfi", "raw", "tactile", ...
    params : dict
        The method's parameters (JSON-able).
    rate : float
        Frame rate of the source [Hz].
    layout : SensorLayout or None
        Layout of the source log (torque origin and λ = 1/r for CFI comparisons).
    targets : dict or None
        Per-primitive robot force targets (``pbd.targets/1`` JSON), once mapped.
    """

    primitives: list[Primitive]
    segments: list[Segment]
    source: str = ""
    method: str = ""
    params: dict[str, Any] = field(default_factory=dict)
    rate: float = float("nan")
    layout: SensorLayout | None = None
    targets: dict[str, Any] | None = None

    def __post_init__(self) -> None:
        self.check()

    def check(self, where: str = "primitive sequence") -> None:
        """Raise ModelFormatError unless ids are unique and segments are ordered and name known primitives."""
        ids = [p.id for p in self.primitives]
        if len(set(ids)) != len(ids):
            raise ModelFormatError(f"{where}: primitive ids must be unique, got {ids}")
        known = set(ids)
        prev_end = -np.inf
        for i, s in enumerate(self.segments):
            if s.primitive not in known:
                raise ModelFormatError(
                    f"{where}: segment {i} names primitive {s.primitive}, known ids are {sorted(known)}"
                )
            if not (s.start <= s.end) or s.start <= prev_end:
                raise ModelFormatError(
                    f"{where}: segment {i} [{s.start}, {s.end}] s is out of order (previous ended at {prev_end} s)"
                )
            prev_end = s.end

    # ------------------------------------------------------------------ queries
    @property
    def n_primitives(self) -> int:
        """Number of distinct primitives."""
        return len(self.primitives)

    def primitive(self, pid: int) -> Primitive:
        """The primitive with id ``pid`` (ModelFormatError listing the ids if there is none)."""
        for p in self.primitives:
            if p.id == pid:
                return p
        raise ModelFormatError(f"no primitive with id {pid}; ids are {[p.id for p in self.primitives]}")

    @property
    def order(self) -> list[int]:
        """Primitive ids of the segments, in order."""
        return [s.primitive for s in self.segments]

    @property
    def duration(self) -> float:
        """Time from the first segment's start to the last one's end [s] (0 without segments)."""
        return self.segments[-1].end - self.segments[0].start if self.segments else 0.0

    def frame_labels(self, time: ArrayLike) -> NDArray[np.int64]:
        """Primitive id (T,) at each time (T,) [s], any time base.

        Times between two segments (after one's last frame, before the next's first) go to the
        nearer segment; times outside the sequence to the first / last segment.
        """
        t = np.asarray(time, dtype=np.float64)
        if not self.segments:
            raise ModelFormatError("primitive sequence has no segments")
        ends = np.array([s.end for s in self.segments[:-1]])
        starts = np.array([s.start for s in self.segments[1:]])
        bounds = 0.5 * (ends + starts)
        idx = np.searchsorted(bounds, t, side="right")
        seg_ids = np.array([s.primitive for s in self.segments], dtype=np.int64)
        return seg_ids[idx]

    # ------------------------------------------------------------------ JSON
    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (schema ``pbd.primitives/1``)."""
        return {
            "schema": PRIMITIVES_SCHEMA,
            "source": self.source,
            "method": self.method,
            "params": to_jsonable(self.params),
            "rate": None if not np.isfinite(self.rate) else float(self.rate),
            "layout": None if self.layout is None else self.layout.to_dict(),
            "primitives": [p.to_dict() for p in self.primitives],
            "segments": [{"primitive": s.primitive, "start": s.start, "end": s.end} for s in self.segments],
            "targets": self.targets,
        }

    @classmethod
    def from_dict(cls, d: Any, where: str = "primitive sequence") -> PrimitiveSequence:
        """Build from a ``pbd.primitives/1`` JSON object, checking every field (``where`` names the file)."""
        if not isinstance(d, dict):
            raise ModelFormatError(
                f"{where}: expected a JSON object with schema {PRIMITIVES_SCHEMA!r}, got {shorten(d)}"
            )
        if d.get("schema") != PRIMITIVES_SCHEMA:
            raise ModelFormatError(f"{where}: schema {shorten(d.get('schema'))} is not {PRIMITIVES_SCHEMA!r}")
        unknown = sorted(set(d) - _SEQUENCE_KEYS)
        if unknown:
            raise ModelFormatError(unknown_choice("key", unknown, sorted(_SEQUENCE_KEYS), where=where))
        for key in ("primitives", "segments"):
            if key not in d:
                raise ModelFormatError(f"{where}: missing list {key!r}")
            _fields.sequence(d[key], where, key, nonempty=True)
        prims = [Primitive.from_dict(p, f"{where}: primitives[{i}]") for i, p in enumerate(d["primitives"])]
        segs = []
        for i, s in enumerate(d["segments"]):
            here = f"segments[{i}]"
            if not isinstance(s, dict) or set(s) != {"primitive", "start", "end"}:
                raise ModelFormatError(f"{where}: {here} must be {{primitive, start, end}}, got {shorten(s)}")
            segs.append(
                Segment(
                    int(_fields.integer(s["primitive"], where, f"{here}.primitive") or 0),
                    float(_fields.number(s["start"], where, f"{here}.start") or 0.0),
                    float(_fields.number(s["end"], where, f"{here}.end") or 0.0),
                )
            )
        layout = None if d.get("layout") is None else SensorLayout.from_dict(d["layout"], where=f"{where}: layout")
        if layout is not None:
            for i, p in enumerate(prims):
                if p.mean_forces is not None and p.mean_forces.shape != (layout.n_sensors,):
                    raise ModelFormatError(
                        f"{where}: primitives[{i}].mean_forces: expected {layout.n_sensors} numbers (one per sensor "
                        f"of layout {shorten(layout.name)}), got {p.mean_forces.size}"
                    )
        method = d.get("method", "")
        if method not in _METHODS:
            raise ModelFormatError(unknown_choice("method", method, _METHODS, where=where))
        rate = _fields.number(d.get("rate"), where, "rate", optional=True, positive=True)
        targets = d.get("targets")
        if targets is not None:
            check_targets_document(targets, f"{where}: targets")
        seq = cls.__new__(cls)
        seq.primitives, seq.segments = prims, segs
        seq.source = _fields.text(d.get("source", ""), where, "source", optional=True, empty=True) or ""
        seq.method = str(method or "")
        seq.params = dict(_fields.mapping(d.get("params"), where, "params", optional=True))
        seq.rate = float("nan") if rate is None else float(rate)
        seq.layout, seq.targets = layout, targets
        seq.check(where)
        return seq

    def save(self, path: str | os.PathLike[str], *, overwrite: bool = False) -> Path:
        """Write JSON atomically (refuses an existing file unless ``overwrite``)."""
        return atomic_write_json(path, self.to_dict(), overwrite=overwrite)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> PrimitiveSequence:
        """Read ``pbd.primitives/1`` JSON (ModelFormatError naming the file and field when it is malformed)."""
        p = Path(path)
        d = read_json(p, "a primitive sequence (pbd.primitives/1) written by `pbd segment`")
        return cls.from_dict(d, where=str(p))
