"""The object of a layout: its explicit ``object`` entry, else inferred from the pads.

``object`` entries (all lengths in metres, optional pose keys ``centre`` (3,), ``axis`` (3,) and
``x_axis`` (3,) in the layout frame, optional ``mass`` [kg], ``name``)::

    {"kind": "prism", "n_faces": 8, "apothem": 0.02, "height": 0.15, "phase": 0.0}
    {"kind": "prism", "polygon": [[x, y], ...], "height": 0.1}       # convex, counter-clockwise
    {"kind": "hexagonal_prism", "circumradius": 0.025, "height": 0.2}   # Matsuo's device (n = 6)
    {"kind": "box", "size": [0.05, 0.03, 0.12]}
    {"kind": "cylinder", "radius": 0.03, "height": 0.1}                 # also "mug"
    {"kind": "hull", "pad_thickness": 0.0005}                            # convex hull of the pads
    {"kind": "mesh", "file": "cup.stl", "scale": 0.001}                 # STL/OBJ, relative to the layout file
    {"kind": "mesh", "vertices": [[x, y, z], ...], "faces": [[i, j, k], ...]}

A layout loaded from a file reads a mesh file once and keeps its vertices and faces inline
(:func:`embed_mesh`), so a demo log that carries the layout carries the mesh. Without an entry
(or with only non-geometric keys such as ``rate_hz``, ``pad_diameter``),
:func:`pbd.objects.infer_object` recognises the object.
"""

from __future__ import annotations

import math
from typing import Any, TypedDict

import numpy as np
from numpy.typing import NDArray

from pbd.errors import LayoutError, unknown_choice
from pbd.objects.box import Box
from pbd.objects.cylinder import Cylinder
from pbd.objects.hull import convex_hull
from pbd.objects.inference import infer_object, label_pads, pads_off_surface
from pbd.objects.mesh import MeshShape
from pbd.objects.prism import ConvexPrism
from pbd.objects.shape import ObjectShape, frame_from_axis
from pbd.sensing.layout import SensorLayout
from pbd.sensing.mesh_file import embed_mesh

__all__ = ["OBJECT_KINDS", "embed_mesh", "object_from_dict", "object_of_layout"]

OBJECT_KINDS = ("prism", "hexagonal_prism", "box", "cylinder", "mug", "hull", "mesh")
"""``object.kind`` values that describe a solid."""


def _num(obj: dict[str, Any], key: str, where: str, default: float | None = None) -> float:
    if key not in obj:
        if default is None:
            raise LayoutError(f"{where}: object of kind {obj.get('kind')!r} needs {key!r} [SI units]")
        return default
    try:
        v = float(obj[key])
    except (TypeError, ValueError):
        raise LayoutError(f"{where}: object {key} must be a number, got {obj[key]!r}") from None
    if not (math.isfinite(v) and v > 0):
        raise LayoutError(f"{where}: object {key} must be a positive number, got {obj[key]!r}")
    return v


class _Pose(TypedDict):
    centre: NDArray[np.float64]
    rotation: NDArray[np.float64]


def _vec(obj: dict[str, Any], key: str, where: str) -> NDArray[np.float64] | None:
    """The 3-vector ``obj[key]`` (non-zero but for the centre); None when the key is absent."""
    if key not in obj:
        return None
    try:
        v = np.asarray(obj[key], dtype=np.float64)
    except (TypeError, ValueError):
        v = np.zeros(0)
    if v.shape != (3,) or not np.all(np.isfinite(v)) or (key != "centre" and np.linalg.norm(v) < 1e-9):
        raise LayoutError(f"{where}: object {key} must be 3 finite numbers [x, y, z], got {obj[key]!r}")
    return v


def _pose(obj: dict[str, Any], where: str) -> _Pose:
    """Centre (3,) [m] (default the origin) and rotation (3, 3) (axis default z) of the shape in the layout frame."""
    centre = _vec(obj, "centre", where)
    axis = _vec(obj, "axis", where)
    x_axis = _vec(obj, "x_axis", where)
    return _Pose(
        centre=np.zeros(3) if centre is None else centre,
        rotation=frame_from_axis(np.array([0.0, 0.0, 1.0]) if axis is None else axis, x_axis),
    )


def object_from_dict(obj: dict[str, Any], layout: SensorLayout | None = None, *, where: str = "layout") -> ObjectShape:
    """The shape of an explicit ``object`` entry (see the module docstring); ``layout`` for ``hull``."""
    kind = obj.get("kind")
    mass = _num(obj, "mass", where) if "mass" in obj else None
    name = str(obj.get("name", getattr(layout, "name", "object")))
    if kind in ("prism", "hexagonal_prism"):
        pose = _pose(obj, where)
        height = _num(obj, "height", where)
        if "polygon" in obj:
            try:
                poly = np.asarray(obj["polygon"], dtype=np.float64)
            except (TypeError, ValueError):
                raise LayoutError(f"{where}: object polygon must be a list of [x, y] pairs [m]") from None
            if poly.ndim != 2 or poly.shape[1] != 2:
                raise LayoutError(f"{where}: object polygon must be a list of [x, y] pairs [m], got shape {poly.shape}")
            return ConvexPrism(polygon=poly, height=height, **pose, mass=mass, name=name)
        n = obj.get("n_faces", 6)
        if kind == "hexagonal_prism":
            n = 6
        if isinstance(n, bool) or not isinstance(n, int) or n < 3:
            raise LayoutError(f"{where}: object n_faces must be an integer >= 3, got {n!r}")
        if "apothem" in obj:
            apothem = _num(obj, "apothem", where)
        else:
            apothem = _num(obj, "circumradius", where) * math.cos(math.pi / n)
        phase = float(obj.get("phase", 0.0))
        return ConvexPrism.regular(n, apothem, height, phase=phase, **pose, mass=mass, name=name)
    if kind == "box":
        size = obj.get("size")
        try:
            dims = np.asarray(size, dtype=np.float64)
        except (TypeError, ValueError):
            dims = np.zeros(0)
        if dims.shape != (3,):
            raise LayoutError(f"{where}: object of kind 'box' needs size [x, y, z] [m], got {size!r}")
        return Box(dims=dims, **_pose(obj, where), mass=mass, name=name)
    if kind in ("cylinder", "mug"):
        return Cylinder(
            radius=_num(obj, "radius", where),
            height=_num(obj, "height", where),
            **_pose(obj, where),
            mass=mass,
            name=name,
        )
    if kind == "hull":
        if layout is None:
            raise LayoutError(f"{where}: an object of kind 'hull' is the hull of the layout's pads: give the layout")
        t = float(obj.get("pad_thickness", 0.0))
        return convex_hull(np.asarray(layout.positions) - t * np.asarray(layout.normals), mass=mass, name=name)
    if kind == "mesh":
        if "vertices" not in obj:
            raise LayoutError(
                f"{where}: object mesh file {obj.get('file')!r} was not read (load the layout with "
                "SensorLayout.load_json, which resolves it relative to the layout file)"
            )
        try:
            v = np.asarray(obj["vertices"], dtype=np.float64) * float(obj.get("scale", 1.0))
            f = np.asarray(obj["faces"], dtype=np.int64)
        except (KeyError, TypeError, ValueError):
            raise LayoutError(
                f"{where}: object mesh needs vertices [[x, y, z], ...] and faces [[i, j, k], ...]"
            ) from None
        if v.ndim != 2 or v.shape[1] != 3 or f.ndim != 2 or f.shape[1] != 3 or f.min() < 0 or f.max() >= len(v):
            raise LayoutError(f"{where}: object mesh vertices must be (V, 3) and faces (F, 3) indices into them")
        return MeshShape(vertices=v, faces=f, file=obj.get("file"), mass=mass, name=name)
    raise LayoutError(unknown_choice("object kind", kind, OBJECT_KINDS, where=where))


def object_of_layout(layout: SensorLayout, *, check: bool = True) -> ObjectShape:
    """The object the layout's pads are on: its ``object`` entry when that names a solid, else inferred.

    With ``check``, every pad must lie on the surface (LayoutError naming those that do not).
    """
    obj = getattr(layout, "object", None) or {}
    where = f"layout {layout.name!r}"
    kind = obj.get("kind")
    if kind is None:
        return infer_object(layout)
    if kind not in OBJECT_KINDS:
        raise LayoutError(
            f"{unknown_choice('object kind', kind, OBJECT_KINDS, where=where)} "
            "(or no kind: the object is inferred from the pads)"
        )
    shape = object_from_dict(obj, layout, where=where)
    pos, nrm = np.asarray(layout.positions), np.asarray(layout.normals)
    if check:
        off = pads_off_surface(shape, pos, nrm)
        if off.any():
            bad = [layout.names[i] for i in np.flatnonzero(off)]
            raise LayoutError(
                f"{where}: {len(bad)} pad(s) are not on the surface of its object ({shape.describe()}): "
                f"{', '.join(map(repr, bad[:8]))}{' ...' if len(bad) > 8 else ''}; fix them or the object"
            )
    shape.pads = label_pads(shape, layout.names, pos)
    return shape
