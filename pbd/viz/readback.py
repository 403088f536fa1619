"""Read a rerun recording (.rrd) back into numpy: what was logged where, on which time, with which values.

Used by the tests and by anyone checking a recording without a viewer; it goes through rerun's own
reader (:class:`rerun.chunk.RrdReader`), so a file it reads is a file the viewer reads.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pbd.errors import LogFormatError
from pbd.viz._rerun import import_rerun

__all__ = ["RecordingContents", "blueprint_views", "read_recording"]

_CONTROL = "rerun.controls.RowId"


@dataclass
class RecordingContents:
    """Everything of one recording, per entity path and component.

    Attributes
    ----------
    application_id : str
    static : dict of (entity, component) -> list
        The static value of each component (a Python list of its instances).
    temporal : dict of (entity, component) -> (ndarray (K,) [s], list of K lists)
        Times [s] on the ``time`` timeline (sorted) and the instances logged at each.
    """

    application_id: str
    static: dict[tuple[str, str], list[Any]] = field(default_factory=dict)
    temporal: dict[tuple[str, str], tuple[NDArray[np.float64], list[Any]]] = field(default_factory=dict)

    @property
    def entities(self) -> set[str]:
        """Every entity path that holds data (without rerun's own ``/__properties``)."""
        keys = set(self.static) | set(self.temporal)
        return {e for e, _ in keys if not e.startswith("/__")}

    def components(self, entity: str) -> set[str]:
        """Components (``Archetype:field``) logged on ``entity``."""
        return {c for e, c in set(self.static) | set(self.temporal) if e == entity}

    def static_value(self, entity: str, component: str) -> list[Any]:
        """The static instances of ``component`` on ``entity``."""
        try:
            return self.static[(entity, component)]
        except KeyError:
            raise KeyError(f"no static {component!r} on {entity!r}; it has {sorted(self.components(entity))}") from None

    def series(self, entity: str, component: str) -> tuple[NDArray[np.float64], list[Any]]:
        """Times (K,) [s] and the K logged instance lists of ``component`` on ``entity``."""
        try:
            return self.temporal[(entity, component)]
        except KeyError:
            raise KeyError(
                f"no temporal {component!r} on {entity!r}; it has {sorted(self.components(entity))}"
            ) from None

    def array(self, entity: str, component: str) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Times (K,) [s] and values as one array (K, n, ...) (every row with the same instance count)."""
        t, rows = self.series(entity, component)
        return t, np.asarray(rows, dtype=np.float64)


def read_recording(path: str | os.PathLike[str]) -> RecordingContents:
    """Read the first recording of an .rrd file (its ``time`` timeline) into a :class:`RecordingContents`."""
    import_rerun()
    from rerun.chunk import RrdReader

    p = Path(path)
    if not p.is_file():
        raise LogFormatError(f"{p}: no such recording file")
    try:
        reader = RrdReader(p)
        recordings = reader.recordings()
        if not recordings:
            raise LogFormatError(f"{p}: holds no rerun recording")
        chunks = list(reader.stream(store=recordings[0]))
    except (ValueError, OSError) as exc:
        raise LogFormatError(f"{p}: not a readable rerun recording ({exc})") from None
    out = RecordingContents(application_id=recordings[0].application_id)
    pieces: dict[tuple[str, str], list[tuple[NDArray[np.int64], list[Any]]]] = {}
    for chunk in chunks:
        batch = chunk.to_record_batch()
        names = batch.schema.names
        entity = chunk.entity_path
        if chunk.is_static:
            for name in names:
                if name != _CONTROL:
                    col = batch.column(name).to_pylist()
                    out.static[(entity, name)] = col[-1]
            continue
        if "time" not in names:
            continue
        t_ns = np.asarray(batch.column("time").cast("int64").to_numpy(zero_copy_only=False), dtype=np.int64)
        for name in names:
            if name in (_CONTROL, "time") or name in chunk.timeline_names:
                continue
            col = batch.column(name).to_pylist()
            keep = [i for i, v in enumerate(col) if v is not None]
            pieces.setdefault((entity, name), []).append((t_ns[keep], [col[i] for i in keep]))
    for key, parts in pieces.items():
        t_all = np.concatenate([t for t, _ in parts])
        rows = [r for _, rs in parts for r in rs]
        order = np.argsort(t_all, kind="stable")
        out.temporal[key] = (t_all[order] * 1e-9, [rows[i] for i in order])
    return out


def blueprint_views(path: str | os.PathLike[str]) -> dict[str, str]:
    """The views of the recording's blueprint: space origin -> view class ("3D", "TimeSeries", ...)."""
    import_rerun()
    from rerun.chunk import RrdReader

    reader = RrdReader(Path(path))
    views: dict[str, str] = {}
    for store in reader.blueprints():
        for chunk in reader.stream(store=store):
            parts = chunk.entity_path.strip("/").split("/")
            if len(parts) != 2 or parts[0] != "view":
                continue
            batch = chunk.to_record_batch()
            names = batch.schema.names
            if "ViewBlueprint:space_origin" in names and "ViewBlueprint:class_identifier" in names:
                origin = batch.column("ViewBlueprint:space_origin").to_pylist()[-1][0]
                views[origin] = batch.column("ViewBlueprint:class_identifier").to_pylist()[-1][0]
    return views
