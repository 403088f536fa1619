"""The manipulated object as its own concept: geometry, pads on its surface, mass.

Shapes (one per file, common interface :class:`ObjectShape`): :class:`ConvexPrism` (any number of
faces), :class:`Box`, :class:`Cylinder`, the convex hull (:func:`convex_hull`), :class:`MeshShape`
(STL/OBJ). :func:`object_of_layout` gives the object of a sensor layout (explicit ``object`` entry,
else :func:`infer_object`); :func:`sensor_mount` says whether the sensors are on the object or on
the hand; the glove tasks' mug is :data:`MUG` (:mod:`pbd.objects.mug`).

This package imports nothing of ``pbd.robot``, ``pbd.targets`` or the simulator: both halves use it.
"""

from pbd.objects.box import Box
from pbd.objects.cylinder import Cylinder, cylinder_inertia
from pbd.objects.hull import ConvexHullShape, convex_hull
from pbd.objects.inference import infer_object, pad_radius, pads_off_surface
from pbd.objects.layout_object import OBJECT_KINDS, embed_mesh, object_from_dict, object_of_layout
from pbd.objects.mesh import MeshShape, read_mesh
from pbd.objects.mount import is_hand_mounted, sensor_mount
from pbd.objects.mug import (
    HELD_OBJECTS,
    MUG,
    CfiFrame,
    MugGeometry,
    cfi_frame,
    handle_angle,
    held_object_name,
    support_feet,
)
from pbd.objects.polytope import Polytope
from pbd.objects.prism import ConvexPrism, regular_polygon
from pbd.objects.shape import DEFAULT_DENSITY, ObjectShape, frame_from_axis

__all__ = [
    "DEFAULT_DENSITY",
    "HELD_OBJECTS",
    "MUG",
    "OBJECT_KINDS",
    "Box",
    "CfiFrame",
    "ConvexHullShape",
    "ConvexPrism",
    "Cylinder",
    "MeshShape",
    "MugGeometry",
    "ObjectShape",
    "Polytope",
    "cfi_frame",
    "convex_hull",
    "cylinder_inertia",
    "embed_mesh",
    "frame_from_axis",
    "handle_angle",
    "held_object_name",
    "infer_object",
    "is_hand_mounted",
    "object_from_dict",
    "object_of_layout",
    "pad_radius",
    "pads_off_surface",
    "read_mesh",
    "regular_polygon",
    "sensor_mount",
    "support_feet",
]
