"""pbd.objects: shapes (closed forms), inference from generated layouts of many objects, hostile layouts."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from object_layouts import box_layout, cylinder_layout, prism_layout, random_rotation

from pbd.errors import LayoutError
from pbd.objects import (
    Box,
    ConvexPrism,
    Cylinder,
    convex_hull,
    infer_object,
    is_hand_mounted,
    object_from_dict,
    object_of_layout,
    sensor_mount,
)
from pbd.sensing import SensorLayout, matsuo_prism, tekscan_grip_glove


# ----------------------------------------------------------------- shapes: closed forms
def test_box_inertia_closest_point_and_sampling() -> None:
    b = Box(dims=[0.1, 0.2, 0.3], mass=2.0)
    np.testing.assert_allclose(np.diag(b.inertia), 2.0 / 12 * np.array([0.04 + 0.09, 0.01 + 0.09, 0.01 + 0.04]))
    np.testing.assert_allclose(b.volume, 0.006)
    q, n = b.closest_point([[0.3, 0.01, 0.02], [0.0, 0.0, 0.1], [0.2, 0.3, 0.0]])
    np.testing.assert_allclose(q[0], [0.05, 0.01, 0.02], atol=1e-12)  # outside, in front of face +x
    np.testing.assert_allclose(n[0], [1, 0, 0], atol=1e-12)
    np.testing.assert_allclose(q[1], [0.0, 0.0, 0.15], atol=1e-12)  # inside: nearest face is the top
    np.testing.assert_allclose(q[2], [0.05, 0.1, 0.0], atol=1e-12)  # outside an edge: the edge point
    pts, nrm = b.sample_surface(4000, np.random.default_rng(0))
    np.testing.assert_allclose(b.signed_distance(pts), 0.0, atol=1e-12)
    top = np.mean(nrm[:, 2] > 0.5)
    assert abs(top - 0.02 / 0.22) < 0.015  # area share of the top face: 0.1*0.2 / total 0.22 m^2


def test_regular_prism_closed_forms() -> None:
    # solid regular hexagonal prism of side s: I_zz = 5/12 m s^2, I_xx = I_zz/2 + m L^2/12
    s, length, m = 0.025, 0.2, 0.253
    p = ConvexPrism.regular(6, s * math.cos(math.pi / 6), length, mass=m)
    np.testing.assert_allclose(np.diag(p.inertia), [5 / 24 * m * s**2 + m * length**2 / 12] * 2 + [5 / 12 * m * s**2])
    np.testing.assert_allclose(p.volume, 1.5 * math.sqrt(3) * s**2 * length)
    for n in (3, 4, 5, 8, 11):
        a = 0.017
        q = ConvexPrism.regular(n, a, 0.1, phase=0.3)
        np.testing.assert_allclose(q.apothems, a)
        np.testing.assert_allclose(np.diff(np.unwrap(q.face_azimuths)), 2 * math.pi / n)
        np.testing.assert_allclose(q.volume, n * a**2 * math.tan(math.pi / n) * 0.1)  # area = n a^2 tan(pi/n)
        pt, nr = q.surface_point(0.3 + 2 * math.pi * 2 / n, 0.01)  # along face 2's normal
        np.testing.assert_allclose(np.dot(pt, nr), a, atol=1e-12)
        np.testing.assert_allclose(
            nr, [math.cos(0.3 + 4 * math.pi / n), math.sin(0.3 + 4 * math.pi / n), 0], atol=1e-12
        )


def test_cylinder_closed_forms_and_pose() -> None:
    rot = random_rotation(np.random.default_rng(3))
    c = Cylinder(radius=0.03, height=0.1, mass=0.5, centre=[0.1, -0.2, 0.3], rotation=rot)
    np.testing.assert_allclose(
        np.linalg.eigvalsh(c.inertia),
        sorted([0.5 * 0.5 * 0.03**2, 0.5 * (3 * 0.03**2 + 0.01) / 12] * 1 + [0.5 * (3 * 0.03**2 + 0.01) / 12]),
    )
    p = c.centre + rot @ [0.08, 0.0, 0.02]
    q, n = c.closest_point(p)
    np.testing.assert_allclose(q, c.centre + rot @ [0.03, 0.0, 0.02], atol=1e-12)
    np.testing.assert_allclose(n, rot[:, 0], atol=1e-12)
    pts, _ = c.sample_surface(2000, np.random.default_rng(1))
    np.testing.assert_allclose(c.signed_distance(pts), 0.0, atol=1e-12)
    assert c.r_max == pytest.approx(math.hypot(0.03, 0.05))


def test_hull_of_cube_corners_is_the_cube() -> None:
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float) * 0.02
    h = convex_hull(corners, mass=1.0)
    assert len(h.face_names) == 6
    np.testing.assert_allclose(h.volume, 0.04**3)
    np.testing.assert_allclose(np.diag(h.inertia), 1.0 * (2 * 0.04**2) / 12)


# ----------------------------------------------------------------- inference on generated objects
def _cases(seed: int, n: int):
    rng = np.random.default_rng(seed)
    for trial in range(n):
        kind = ("prism", "box", "cylinder", "box_ends")[trial % 4]
        rot, shift = random_rotation(rng), rng.uniform(-0.1, 0.1, 3)
        n_pads = int(rng.integers(40, 81))
        noise = {"pos_noise": rng.uniform(0, 0.0005), "angle_noise": math.radians(rng.uniform(0, 2.5))}
        if kind == "prism":
            nf, a = int(rng.choice([3, 4, 5, 6, 8])), float(rng.uniform(0.012, 0.025))
            lay = prism_layout(
                nf, a, n_pads, rng=rng, rot=rot, shift=shift, lateral_cols=int(rng.integers(1, 3)), **noise
            )
            yield kind, lay, {"n_faces": nf, "apothem": a}, rot
        elif kind.startswith("box"):
            dims = rng.uniform(0.03, 0.12, 3)
            dims[1] = dims[0] * rng.uniform(1.3, 2.0)
            lay = box_layout(dims, n_pads, rng=rng, rot=rot, shift=shift, ends=kind == "box_ends", **noise)
            yield "box", lay, {"dims": dims}, rot
        else:
            r, h = float(rng.uniform(0.015, 0.04)), float(rng.uniform(0.08, 0.2))
            cols = int(rng.choice([6, 8, 12]))
            lay = cylinder_layout(
                r, h, n_pads, rng=rng, columns=cols, rot=rot, shift=shift, helix=bool(rng.integers(2)), **noise
            )
            yield kind, lay, {"radius": r}, rot


@pytest.mark.parametrize("seed", [11, 12, 13])
def test_infer_object_recognises_generated_objects(seed: int) -> None:
    for kind, lay, truth, rot in _cases(seed, 40):
        shape = infer_object(lay)
        if kind == "prism":
            assert shape.kind == "prism" and shape.n_faces == truth["n_faces"], (lay.name, shape)
            np.testing.assert_allclose(shape.apothems, truth["apothem"], atol=0.001)
            assert abs(np.dot(shape.axis, rot[:, 2])) > math.cos(math.radians(3))
        elif kind == "box":
            assert shape.kind in ("box", "prism"), shape
            assert shape.kind == "box" or shape.n_faces == 4
            want = sorted(truth["dims"][:2])
            got = sorted(shape.size)
            # the two lateral widths appear among the box's three extents (within 2 mm)
            assert sum(any(abs(g - w) < 0.002 for g in got) for w in want) == 2, (got, want)
        else:
            assert shape.kind == "cylinder", shape
            assert shape.radius == pytest.approx(truth["radius"], abs=0.001)
            assert abs(np.dot(shape.axis, rot[:, 2])) > math.cos(math.radians(3))
        assert set(shape.pads) == set(lay.names)
        assert np.all(np.abs(shape.signed_distance(lay.positions)) < 0.003)


def test_reference_prism_inferred_without_its_object_entry() -> None:
    lay = matsuo_prism()
    bare = SensorLayout.from_dict({k: v for k, v in lay.to_dict().items() if k != "object"})
    shape = infer_object(bare)
    assert shape.kind == "prism" and shape.n_faces == 6 and shape.is_regular()
    np.testing.assert_allclose(shape.apothems, 0.025 * math.cos(math.pi / 6), atol=1e-9)
    # face 0 is the face of the first pad; pads f{k}p{j} on face k
    assert all(shape.pads[n] == f"face{n[1]}" for n in lay.names)
    explicit = object_of_layout(lay)
    assert explicit.mass_kg == pytest.approx(0.253) and explicit.size[2] == pytest.approx(0.2)


def test_explicit_objects_round_trip_through_to_dict() -> None:
    rng = np.random.default_rng(5)
    shapes = [
        ConvexPrism.regular(5, 0.02, 0.12, phase=0.2, mass=0.2, centre=[0.01, 0, 0], rotation=random_rotation(rng)),
        ConvexPrism(polygon=[[0.02, 0.0], [0.0, 0.03], [-0.02, 0.0], [0.0, -0.01]], height=0.05),
        Box(dims=[0.02, 0.05, 0.07], mass=0.1),
        Cylinder(radius=0.02, height=0.07, mass=0.1, rotation=random_rotation(rng)),
    ]
    for s in shapes:
        again = object_from_dict(json.loads(json.dumps(s.to_dict())))
        pts, _ = s.sample_surface(200, rng)
        np.testing.assert_allclose(again.signed_distance(pts), 0.0, atol=1e-9)
        assert again.mass_kg == pytest.approx(s.mass_kg)


def test_mesh_object_from_a_file_relative_to_the_layout(tmp_path) -> None:
    trimesh = pytest.importorskip("trimesh")
    (tmp_path / "meshes").mkdir()
    trimesh.creation.icosphere(subdivisions=3, radius=30.0).export(tmp_path / "meshes" / "ball.stl")  # mm
    rng = np.random.default_rng(2)
    d = rng.normal(size=(50, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    pos = 0.03 * d
    layout = {
        "name": "ball",
        "object": {"kind": "mesh", "file": "meshes/ball.stl", "scale": 0.001, "mass": 0.1},
        "sensors": [
            {"name": f"b{i}", "position": p.tolist(), "normal": n.tolist()}
            for i, (p, n) in enumerate(zip(pos, d, strict=True))
        ],
    }
    (tmp_path / "ball.json").write_text(json.dumps(layout))
    lay = SensorLayout.load_json(tmp_path / "ball.json")
    shape = object_of_layout(lay)
    assert shape.kind == "mesh" and shape.mass_kg == pytest.approx(0.1)
    assert shape.volume == pytest.approx(4 / 3 * math.pi * 0.03**3, rel=0.02)  # the icosphere is a bit smaller
    # the mesh is embedded: the layout works without the file (as in a demo log)
    (tmp_path / "meshes" / "ball.stl").unlink()
    assert object_of_layout(SensorLayout.from_dict(lay.to_dict())).kind == "mesh"


# ----------------------------------------------------------------- hostile layouts
def _layout(pos, nrm, names=None) -> SensorLayout:
    names = names or tuple(f"p{i}" for i in range(len(pos)))
    return SensorLayout(name="hostile", names=names, positions=np.asarray(pos), normals=np.asarray(nrm))


def test_pads_on_no_surface_are_named() -> None:
    rng = np.random.default_rng(0)
    lay = prism_layout(6, 0.02, 60, rng=rng)
    nrm = np.array(lay.normals)
    nrm[7] = -nrm[7]  # a pad whose normal points into the object
    pos = np.array(lay.positions)
    pos[30] *= 0.4  # a pad inside the object
    with pytest.raises(LayoutError, match=r"'s08'.*'s31'|'s31'.*'s08'"):
        infer_object(_layout(pos, nrm, lay.names))


def test_concave_object_is_refused_with_the_inner_pads_named() -> None:
    # an L-shaped block: pads on its inner corner faces are inside the hull of the others
    pos, nrm = [], []
    for z in np.linspace(-0.03, 0.03, 5):
        for y in np.linspace(0.0, 0.04, 4):
            pos += [[0.0, y, z], [0.04, y - 0.04, z]]
            nrm += [[-1, 0, 0], [1, 0, 0]]
        for x in np.linspace(0.0, 0.04, 4):
            pos += [[x, 0.04, z], [x - 0.02, 0.0, z]]
            nrm += [[0, 1, 0], [0, -1, 0]]
    lay = _layout(pos, nrm)
    with pytest.raises(LayoutError, match="lie on no surface"):
        infer_object(lay)


def test_flat_and_tiny_layouts_are_refused() -> None:
    flat = _layout([[x, y, 0.0] for x in range(4) for y in range(4)], [[0, 0, 1.0]] * 16)
    with pytest.raises(LayoutError, match="one plane"):
        infer_object(flat)
    with pytest.raises(LayoutError, match="too few"):
        infer_object(_layout([[0, 0, 0], [1, 0, 0], [0, 1, 0.0]], [[0, 0, 1.0]] * 3))


def test_explicit_object_that_misses_the_pads_is_refused() -> None:
    d = matsuo_prism().to_dict()
    d["object"] = {"kind": "cylinder", "radius": 0.03, "height": 0.2}
    with pytest.raises(LayoutError, match="not on the surface"):
        object_of_layout(SensorLayout.from_dict(d))
    d["object"] = {"kind": "torus"}
    with pytest.raises(LayoutError, match=r"unknown object kind 'torus'; valid: prism, hexagonal_prism, .*mesh"):
        object_of_layout(SensorLayout.from_dict(d))


def test_sensor_mount_from_regions_and_explicit_keys() -> None:
    glove = tekscan_grip_glove()
    assert sensor_mount(glove) == "hand"
    d = glove.to_dict()
    d.pop("object")
    assert sensor_mount(SensorLayout.from_dict(d)) == "hand"  # recognised from the regions alone
    assert sensor_mount(matsuo_prism()) == "object"
    d["sensors"][0]["region"] = "palm_thenar"
    d["sensors"][1]["region"] = "knuckle"
    with pytest.raises(LayoutError, match=r"unknown hand region 'knuckle'; valid: thumb_"):
        sensor_mount(SensorLayout.from_dict(d))
    assert is_hand_mounted(SensorLayout.from_dict(d))
    # a glove whose object entry describes the held mug stays hand-mounted
    d3 = tekscan_grip_glove().to_dict()
    d3["object"] = {"kind": "mug", "radius": 0.035, "height": 0.1}
    assert sensor_mount(SensorLayout.from_dict(d3)) == "hand"
    from pbd.targets.demo_setup import DemoSetup

    assert DemoSetup.of(SensorLayout.from_dict(d3)).shape.radius == 0.035
    d2 = matsuo_prism().to_dict()
    d2["object"] = {"mount": "wrist"}
    with pytest.raises(LayoutError, match="valid"):
        sensor_mount(SensorLayout.from_dict(d2))


def test_closest_point_on_a_fine_mesh_equals_brute_force() -> None:
    trimesh = pytest.importorskip("trimesh")
    from pbd.objects import MeshShape
    from pbd.objects.triangles import closest_on_triangles

    m = trimesh.creation.icosphere(subdivisions=4, radius=0.04)  # 5120 triangles: the k-d tree path
    shape = MeshShape(vertices=m.vertices, faces=m.faces, mass=0.1)
    p = np.random.default_rng(1).normal(size=(40, 3)) * 0.05
    q, _ = shape.closest_point(p)
    brute, _, _ = closest_on_triangles(p, shape.vertices, shape.faces, chunk=4)
    np.testing.assert_allclose(q, brute, atol=1e-15)
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 0.04, atol=2e-4)  # on the sphere (chordal error)
