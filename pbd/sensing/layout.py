"""Sensor layouts: where each sensor sits on the instrumented object or hand, and what it reads.

A :class:`SensorLayout` is stored as JSON (schema ``pbd.layout/1``) with exactly these keys, so
users can write their own::

    {"schema": "pbd.layout/1",                       # optional on input
     "name": "my-device", "reading_units": "N",
     "saturation": 110.0,                            # optional, in reading units
     "torque_origin": [0, 0, 0],                     # optional [m], default origin
     "calibration": {"gain": 1.0, "offset": 0.0},    # optional: newtons = gain * reading + offset
     "object": {"kind": "hexagonal_prism", ...},     # optional geometry of the instrumented object
     "sensors": [{"name": "s01", "position": [x, y, z], "normal": [nx, ny, nz], "region": "..."}]}

``position`` is in metres, ``normal`` is the outward unit normal of the sensing surface
(normalised on load if within 1e-3 of unit length), ``region`` is optional.
"""

from __future__ import annotations

import builtins
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pbd import _fields
from pbd._io import atomic_write_json, read_json
from pbd.errors import LayoutError, shorten, unknown_choice

__all__ = ["LAYOUT_SCHEMA", "Calibration", "SensorLayout"]

LAYOUT_SCHEMA = "pbd.layout/1"
_KNOWN_KEYS = {"schema", "name", "reading_units", "saturation", "torque_origin", "calibration", "object", "sensors"}
_SENSOR_KEYS = {"name", "position", "normal", "region"}


@dataclass(frozen=True)
class Calibration:
    """Linear map from readings to newtons: ``F = gain * reading + offset`` (per sensor or scalar).

    Attributes
    ----------
    gain : ndarray, shape () or (N,)
        [N per reading unit].
    offset : ndarray, shape () or (N,)
        [N].
    """

    gain: NDArray[np.float64]
    offset: NDArray[np.float64]

    def apply(self, readings: NDArray[np.float64]) -> NDArray[np.float64]:
        """Readings (..., N) -> newtons (..., N)."""
        return readings * self.gain + self.offset

    def to_dict(self) -> dict[str, Any]:
        """The ``calibration`` object of a ``pbd.layout/1`` JSON."""
        return {"gain": self.gain.tolist(), "offset": self.offset.tolist()}


def _vec3(value: Any, what: str) -> NDArray[np.float64]:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise LayoutError(f"{what}: expected 3 numbers [x, y, z], got {shorten(value)}") from exc
    typed = not isinstance(value, list | tuple) or all(_fields._is_number(v) for v in value)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)) or not typed:
        raise LayoutError(f"{what}: expected 3 finite numbers [x, y, z], got {shorten(value)}")
    return arr


_POSITIVE_OBJECT_KEYS = ("circumradius", "apothem", "height", "mass", "pad_diameter", "radius", "diameter")


def _check_object(obj: Any, where: str) -> None:
    """``object``: null, or an object with a string ``kind``; its sizes and mass positive, its numbers finite."""
    if obj is None:
        return
    if not isinstance(obj, dict):
        return  # reported by from_dict with the expected form
    if "kind" in obj:
        _fields.text(obj["kind"], where, "object.kind", error=LayoutError)
    for key, value in obj.items():
        if key in _POSITIVE_OBJECT_KEYS:
            _fields.number(value, where, f"object.{key}", error=LayoutError, positive=True)
        elif isinstance(value, float) and not np.isfinite(value):
            _fields.number(value, where, f"object.{key}", error=LayoutError)


@dataclass(frozen=True, eq=False)
class SensorLayout:
    """Geometry and units of N sensors.

    Attributes
    ----------
    name : str
        Device name.
    names : tuple of str, (N,)
        Unique sensor names (column names of a log).
    positions : ndarray, (N, 3)
        Sensor centres [m], object (or hand) frame.
    normals : ndarray, (N, 3)
        Outward unit normals of the sensing surfaces.
    regions : tuple of (str or None), (N,)
        Optional region of each sensor (a prism face, a hand region).
    reading_units : str
        Units of the readings ("N", "raw", "kPa", ...).
    saturation : float or None
        Largest valid reading, in reading units.
    torque_origin : ndarray, (3,)
        Origin of the contact torques of the CFI [m].
    calibration : Calibration or None
        Readings -> newtons; ``None`` means readings are newtons already (units "N").
    object : dict or None
        Optional geometry of the instrumented object (used to build its simulated replica).
    """

    name: str
    names: tuple[str, ...]
    positions: NDArray[np.float64]
    normals: NDArray[np.float64]
    regions: tuple[str | None, ...] = ()
    reading_units: str = "N"
    saturation: float | None = None
    torque_origin: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))
    calibration: Calibration | None = None
    object: dict[str, Any] | None = None

    def __post_init__(self) -> None:
        names = tuple(str(n) for n in self.names)
        n = len(names)
        if n == 0:
            raise LayoutError(f"layout {self.name!r}: has no sensors; give at least one")
        seen: dict[str, int] = {}
        for i, nm in enumerate(names):
            if not nm or nm != nm.strip():
                raise LayoutError(
                    f"layout {self.name!r}: sensor {i} has name {nm!r}; names must be non-empty, without "
                    "leading or trailing spaces (CSV columns are matched to them)"
                )
            if nm in seen:
                raise LayoutError(f"layout {self.name!r}: sensor name {nm!r} used twice (sensors {seen[nm]} and {i})")
            seen[nm] = i
        pos = np.array(self.positions, dtype=np.float64).reshape(-1, 3) if np.size(self.positions) else None
        nor = np.array(self.normals, dtype=np.float64).reshape(-1, 3) if np.size(self.normals) else None
        if pos is None or pos.shape != (n, 3):
            raise LayoutError(f"layout {self.name!r}: positions must be ({n}, 3), got {np.shape(self.positions)}")
        if nor is None or nor.shape != (n, 3):
            raise LayoutError(f"layout {self.name!r}: normals must be ({n}, 3), got {np.shape(self.normals)}")
        bad = np.flatnonzero(~np.all(np.isfinite(pos), axis=1))
        if bad.size:
            raise LayoutError(f"layout {self.name!r}: sensor {names[bad[0]]!r} has a non-finite position")
        norm = np.linalg.norm(nor, axis=1)
        bad = np.flatnonzero(np.abs(norm - 1.0) > 1e-3)
        if bad.size:
            i = bad[0]
            raise LayoutError(
                f"layout {self.name!r}: sensor {names[i]!r} normal {nor[i].tolist()} has length {norm[i]:.4g}; "
                "give a unit vector"
            )
        nor = nor / norm[:, None]
        regions = tuple(self.regions) if len(self.regions) else (None,) * n
        if len(regions) != n:
            raise LayoutError(f"layout {self.name!r}: {len(regions)} regions for {n} sensors")
        regions = tuple(None if r is None else str(r) for r in regions)
        if self.saturation is not None and not (np.isfinite(self.saturation) and self.saturation > 0):
            raise LayoutError(f"layout {self.name!r}: saturation must be a positive number, got {self.saturation!r}")
        origin = _vec3(self.torque_origin, f"layout {self.name!r}: torque_origin")
        pos.setflags(write=False)
        nor.setflags(write=False)
        origin.setflags(write=False)
        object.__setattr__(self, "names", names)
        object.__setattr__(self, "positions", pos)
        object.__setattr__(self, "normals", nor)
        object.__setattr__(self, "regions", regions)
        object.__setattr__(self, "torque_origin", origin)
        object.__setattr__(self, "saturation", None if self.saturation is None else float(self.saturation))
        object.__setattr__(self, "_index", {nm: i for i, nm in enumerate(names)})

    # ------------------------------------------------------------------ queries
    @property
    def n_sensors(self) -> int:
        """Number of sensors N."""
        return len(self.names)

    @property
    def radius(self) -> float:
        """Largest sensor distance from the torque origin, r [m] (Matsuo eq. 3: λ = 1/r)."""
        return float(np.max(np.linalg.norm(self.positions - self.torque_origin, axis=1)))

    def index(self, name: str) -> int:
        """Column of sensor ``name``; LayoutError listing valid names if unknown."""
        try:
            return self._index[name]  # type: ignore[attr-defined]
        except KeyError:
            shown = ", ".join(self.names[:8]) + (", ..." if self.n_sensors > 8 else "")
            raise LayoutError(f"layout {self.name!r}: no sensor named {name!r}; sensors are {shown}") from None

    @property
    def region_names(self) -> tuple[str, ...]:
        """Distinct regions in order of first appearance (sensors without a region are skipped)."""
        out: dict[str, None] = {}
        for r in self.regions:
            if r is not None:
                out.setdefault(r, None)
        return tuple(out)

    def region_indices(self) -> dict[str, NDArray[np.intp]]:
        """Region name -> indices of its sensors."""
        regions = np.array([r if r is not None else "" for r in self.regions], dtype=object)
        return {r: np.flatnonzero(regions == r) for r in self.region_names}

    # ------------------------------------------------------------------ physics
    def to_newtons(self, readings: ArrayLike) -> NDArray[np.float64]:
        """Readings (..., N) in ``reading_units`` -> normal forces (..., N) [N]."""
        arr = np.asarray(readings, dtype=np.float64)
        if arr.shape[-1:] != (self.n_sensors,):
            raise LayoutError(
                f"layout {self.name!r}: readings have {arr.shape[-1] if arr.ndim else 0} columns, "
                f"layout has {self.n_sensors} sensors"
            )
        if self.calibration is not None:
            return self.calibration.apply(arr)
        if self.reading_units != "N":
            raise LayoutError(
                f"layout {self.name!r}: readings are in {self.reading_units!r} and the layout has no calibration; "
                "add a calibration {gain, offset} to convert them to newtons"
            )
        return arr

    def force_vectors(self, readings: ArrayLike) -> NDArray[np.float64]:
        """Normal-force readings (..., N) -> contact force vectors (..., N, 3) [N].

        Sensors measure the normal force only (Matsuo 2009, Sec. III), so the force the hand
        applies at sensor i is ``f_i = -F_i n_i`` with ``n_i`` the outward normal.
        """
        forces = self.to_newtons(readings)
        return -forces[..., None] * self.normals

    # ------------------------------------------------------------------ JSON
    def to_dict(self) -> dict[str, Any]:
        """The ``pbd.layout/1`` JSON object."""
        sensors = []
        for nm, p, nrm, r in zip(self.names, self.positions, self.normals, self.regions, strict=True):
            s: dict[str, Any] = {"name": nm, "position": p.tolist(), "normal": nrm.tolist()}
            if r is not None:
                s["region"] = r
            sensors.append(s)
        d: dict[str, Any] = {
            "schema": LAYOUT_SCHEMA,
            "name": self.name,
            "reading_units": self.reading_units,
            "saturation": self.saturation,
            "torque_origin": self.torque_origin.tolist(),
        }
        if self.calibration is not None:
            d["calibration"] = self.calibration.to_dict()
        if self.object is not None:
            d["object"] = self.object
        d["sensors"] = sensors
        return d

    @classmethod
    def from_dict(cls, d: Any, *, where: str = "layout") -> SensorLayout:
        """Build from a ``pbd.layout/1`` JSON object; ``where`` names the source in errors."""
        if not isinstance(d, dict):
            raise LayoutError(
                f"{where}: a layout is a JSON object with keys name, reading_units, sensors, got {shorten(d)}"
            )
        schema = d.get("schema", LAYOUT_SCHEMA)
        if schema != LAYOUT_SCHEMA:
            raise LayoutError(f"{where}: schema {shorten(schema)} is not supported; expected {LAYOUT_SCHEMA!r}")
        unknown = set(d) - _KNOWN_KEYS
        if unknown:
            raise LayoutError(unknown_choice("key", sorted(unknown), sorted(_KNOWN_KEYS), where=where))
        for key in ("name", "sensors"):
            if key not in d:
                raise LayoutError(f"{where}: missing key {key!r}")
        sensors = d["sensors"]
        if not isinstance(sensors, list) or not sensors:
            raise LayoutError(f"{where}: 'sensors' must be a non-empty list of sensor objects")
        names, positions, normals, regions = _read_sensors(sensors, where)
        calibration = _read_calibration(d.get("calibration"), len(names), where)
        if d.get("object") is not None and not isinstance(d["object"], dict):
            raise LayoutError(
                f"{where}: object must be a JSON object describing the instrumented object "
                f'(e.g. {{"kind": "hexagonal_prism", ...}}) or null, got {shorten(d["object"])}'
            )
        _check_object(d.get("object"), where)
        sat = _fields.number(d.get("saturation"), where, "saturation", error=LayoutError, optional=True, positive=True)
        layout_name = _fields.text(d["name"], where, "name", error=LayoutError, max_len=_fields.NAME_LENGTH)
        units = _fields.text(
            d.get("reading_units", "N"), where, "reading_units", error=LayoutError, max_len=_fields.NAME_LENGTH
        )
        try:  # the checks of __post_init__ (duplicate names, unit normals) say which file they concern
            return cls(
                name=str(layout_name),
                names=tuple(names),
                positions=np.array(positions),
                normals=np.array(normals),
                regions=tuple(regions),
                reading_units=str(units),
                saturation=sat,
                torque_origin=_vec3(d.get("torque_origin", [0.0, 0.0, 0.0]), f"{where}: torque_origin"),
                calibration=calibration,
                object=d.get("object"),
            )
        except LayoutError as exc:
            if str(exc).startswith(where):
                raise
            raise LayoutError(f"{where}: {exc}") from None

    def save_json(self, path: str | os.PathLike[str], *, overwrite: bool = False) -> Path:
        """Write the layout as ``pbd.layout/1`` JSON (atomic)."""
        return atomic_write_json(path, self.to_dict(), overwrite=overwrite)

    @classmethod
    def load_json(cls, path: str | os.PathLike[str]) -> SensorLayout:
        """Read a ``pbd.layout/1`` JSON file."""
        p = Path(path)
        d = read_json(
            p, "a pbd.layout/1 JSON file (write one with `pbd layout prism -o layout.json`)", error=LayoutError
        )
        if isinstance(d, dict) and isinstance(d.get("object"), dict) and d["object"].get("kind") == "mesh":
            from pbd.sensing.mesh_file import embed_mesh  # a mesh file is read once, relative to the layout

            d = {**d, "object": embed_mesh(d["object"], p.parent, str(p))}
        return cls.from_dict(d, where=str(p))

    def __eq__(self, other: builtins.object) -> bool:
        if not isinstance(other, SensorLayout):
            return NotImplemented
        return self.to_dict() == other.to_dict()

    def __repr__(self) -> str:
        return f"SensorLayout({self.name!r}, {self.n_sensors} sensors, units={self.reading_units!r})"


def _read_sensors(
    sensors: list[Any], where: str
) -> tuple[list[str], list[NDArray[np.float64]], list[NDArray[np.float64]], list[str | None]]:
    """Names, positions, normals and regions of a layout's ``sensors`` objects, each checked."""
    names: list[str] = []
    positions, normals, regions = [], [], []
    for i, s in enumerate(sensors):
        here = f"{where}: sensors[{i}]"
        if not isinstance(s, dict):
            raise LayoutError(f"{here}: expected an object with keys name, position, normal[, region]")
        unknown = set(s) - _SENSOR_KEYS
        if unknown:
            raise LayoutError(unknown_choice("key", sorted(unknown), sorted(_SENSOR_KEYS), where=here))
        for key in ("name", "position", "normal"):
            if key not in s:
                raise LayoutError(f"{here}: missing key {key!r}")
        name = _fields.text(s["name"], where, f"sensors[{i}].name", error=LayoutError, max_len=_fields.NAME_LENGTH)
        names.append(str(name))
        here = f"{where}: sensor {shorten(name)}"
        positions.append(_vec3(s["position"], f"{here} position"))
        normals.append(_vec3(s["normal"], f"{here} normal"))
        regions.append(
            _fields.text(
                s.get("region"),
                where,
                f"sensors[{i}].region",
                error=LayoutError,
                optional=True,
                max_len=_fields.NAME_LENGTH,
            )
        )
    return names, positions, normals, regions


def _read_calibration(cal: Any, n_sensors: int, where: str) -> Calibration | None:
    """The ``calibration`` object of a layout (None if absent): gain and offset, one or one per sensor."""
    if cal is None:
        return None
    if not isinstance(cal, dict) or "gain" not in cal:
        raise LayoutError(f"{where}: calibration must be {{'gain': g, 'offset': o}} (newtons = g*reading + o)")
    unknown = set(cal) - {"gain", "offset"}
    if unknown:
        raise LayoutError(unknown_choice("key", sorted(unknown), ("gain", "offset"), where=f"{where}: calibration"))
    try:
        gain = np.asarray(cal["gain"], dtype=np.float64)
        offset = np.asarray(cal.get("offset", 0.0), dtype=np.float64)
    except (TypeError, ValueError):
        raise LayoutError(
            f"{where}: calibration gain and offset must be numbers (one, or one per sensor), "
            f"got {cal['gain']!r}, {cal.get('offset', 0.0)!r}"
        ) from None
    for arr, key in ((gain, "gain"), (offset, "offset")):
        if arr.shape not in ((), (n_sensors,)) or not np.all(np.isfinite(arr)):
            raise LayoutError(
                f"{where}: calibration {key} must be one number or {n_sensors} numbers, got shape {arr.shape}"
            )
    return Calibration(gain=gain, offset=offset)
