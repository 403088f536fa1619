"""Placement and grasp planning: surface queries, planned placement, one grasp through a sequence."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pbd.primitives import Primitive, PrimitiveSequence, Segment
from pbd.sensing import SensorLayout, matsuo_prism
from pbd.targets._layout_surface import LayoutSurface
from pbd.targets.contact_selection import ContactSet
from pbd.targets.placement import Placement, object_axis, placement_of, plan_placement, quat_to_matrix


def _box_layout(half: tuple[float, float, float], n: int, rng: np.random.Generator) -> SensorLayout:
    """Pads on the six faces of a box of half-sizes ``half`` [m], ``n`` per face, names not ours."""
    sensors = []
    for axis in range(3):
        for sign in (-1.0, 1.0):
            normal = np.zeros(3)
            normal[axis] = sign
            others = [a for a in range(3) if a != axis]
            for _ in range(n):
                p = np.zeros(3)
                p[axis] = sign * half[axis]
                for a in others:
                    p[a] = rng.uniform(-0.8, 0.8) * half[a]
                sensors.append({"name": f"s{len(sensors):03d}", "position": p.tolist(), "normal": normal.tolist()})
    return SensorLayout.from_dict({"name": "box", "reading_units": "N", "sensors": sensors})


def test_prism_faces_and_closest_points_are_the_hexagon() -> None:
    lay = matsuo_prism()
    surf = LayoutSurface.from_layout(lay)
    assert surf.n_faces == 6
    apothem = lay.object["apothem"]
    np.testing.assert_allclose(surf.offsets, apothem, atol=1e-9)
    rng = np.random.default_rng(3)
    # a point straight out from a face centre line projects onto that face at the apothem
    for f in range(6):
        n = surf.normals[f]
        z = rng.uniform(-0.05, 0.05)
        p = n * (apothem + rng.uniform(0.005, 0.05)) + np.array([0.0, 0.0, z])
        q, nq = surf.closest_point(p)
        np.testing.assert_allclose(q, n * apothem + np.array([0.0, 0.0, z]), atol=1e-9)
        np.testing.assert_allclose(nq, n, atol=1e-12)
    # sampled surface points are their own closest points, with their normals
    pts, nrm = surf.sample_surface(200, rng)
    q, nq = surf.closest_point(pts)
    np.testing.assert_allclose(q, pts, atol=1e-9)
    np.testing.assert_allclose(np.abs(np.einsum("ij,ij->i", nq, nrm)), 1.0, atol=1e-9)


@pytest.mark.parametrize("half", [(0.02, 0.03, 0.06), (0.015, 0.015, 0.04), (0.03, 0.02, 0.025)])
def test_box_layout_gives_six_faces_at_its_half_sizes(half: tuple[float, float, float]) -> None:
    lay = _box_layout(half, 8, np.random.default_rng(int(1e4 * sum(half))))
    surf = LayoutSurface.from_layout(lay)
    assert surf.n_faces == 6
    for f in range(6):
        axis = int(np.argmax(np.abs(surf.normals[f])))
        assert surf.offsets[f] == pytest.approx(half[axis], abs=1e-9)
    # a far point along +x lands on the +x face, normal +x
    q, n = surf.closest_point(np.array([1.0, 0.0, 0.0]))
    assert q[0] == pytest.approx(half[0], abs=1e-9)
    np.testing.assert_allclose(n, [1.0, 0.0, 0.0], atol=1e-12)


def test_object_axis_of_the_prism_is_z() -> None:
    np.testing.assert_allclose(object_axis(matsuo_prism()), [0.0, 0.0, 1.0], atol=1e-9)


def test_quaternion_matrix_round_trip() -> None:
    rng = np.random.default_rng(0)
    for _ in range(20):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        r = quat_to_matrix(q)
        np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-12)
        assert np.linalg.det(r) == pytest.approx(1.0, abs=1e-12)
        p = Placement(np.zeros(3), q)
        back = Placement.from_dict(p.to_dict())
        np.testing.assert_allclose(quat_to_matrix(back.quat), r, atol=1e-12)


def test_placement_of_reads_targets_params() -> None:
    assert placement_of(None) is None
    assert placement_of({"params": {}}) is None
    d = {"params": {"placement": {"pos": [0.1, 0.0, 0.2], "quat_wxyz": [2.0, 0.0, 0.0, 0.0]}}}
    pl = placement_of(d)
    np.testing.assert_allclose(pl.pos, [0.1, 0.0, 0.2])
    np.testing.assert_allclose(pl.quat, [1.0, 0.0, 0.0, 0.0])


@pytest.mark.parametrize("robot", ["trifinger", "allegro_right"])
def test_planned_placement_is_reachable_and_deterministic(robot: str) -> None:
    from pbd.robot import load_hand
    from pbd.robot.grasp_posture import check_grasp, grasp_posture
    from pbd.robot.scene import build_scene
    from pbd.targets.contact_selection import contact_specs

    hand = load_hand(robot)
    lay = matsuo_prism()
    a = plan_placement(hand, lay, seed=0)
    b = plan_placement(hand, lay, seed=0)
    np.testing.assert_array_equal(a.pos, b.pos)
    np.testing.assert_array_equal(a.quat, b.quat)
    np.testing.assert_array_equal(a.contacts.points, b.contacts.points)
    # every contact point lies on the object's surface, the inward normal opposite the face's
    surf = LayoutSurface.from_layout(lay)
    q, n_out = surf.closest_point(a.contacts.points)
    np.testing.assert_allclose(q, a.contacts.points, atol=1e-9)
    np.testing.assert_allclose(a.contacts.normals, -n_out, atol=1e-9)
    # the scene puts the object at the planned pose and the grasp posture reaches the points
    scene = build_scene(hand, lay, fixture="fixed", object_pose=a.object_pose)
    np.testing.assert_allclose(scene.object_pose[:3], a.pos, atol=1e-12)
    np.testing.assert_allclose(np.abs(scene.object_pose[3:] @ a.quat), 1.0, atol=1e-9)
    specs = contact_specs(hand, a.contacts)
    q_grasp = grasp_posture(hand, scene, specs)
    check = check_grasp(scene, q_grasp, specs)
    assert check.ok and np.all(check.tip_errors < 1e-3)


def test_build_scene_rejects_a_bad_object_pose() -> None:
    from pbd.errors import SceneError
    from pbd.robot.scene import build_scene

    with pytest.raises(SceneError, match="object_pose"):
        build_scene("trifinger", matsuo_prism(), object_pose=([0.0, 0.0], [1.0, 0.0, 0.0, 0.0]))
    with pytest.raises(SceneError, match="non-zero quaternion"):
        build_scene("trifinger", matsuo_prism(), object_pose=([0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0]))


def test_robot_configs_describe_the_hand_only() -> None:
    from pbd.robot.config import load_robot_config

    for name in ("allegro_right", "allegro_left", "trifinger"):
        raw = load_robot_config(name).raw
        assert "object_pos" not in raw.get("scene", {}) and "object_rpy" not in raw.get("scene", {})
        assert "default_contacts" not in raw.get("grasp", {})
        assert "cage_pos" in raw["grasp"]


def _prim(pid: int, forces: np.ndarray, frames: int = 10) -> Primitive:
    return Primitive(id=pid, kind="contact", n_frames=frames, mean_forces=forces)


def test_human_grasps_group_primitives_that_loaded_the_same_pads() -> None:
    from pbd.targets.mapping import _Choice, _human_grasps

    n = 30
    carry = np.zeros(n)
    carry[[1, 2, 3]] = [3.0, 2.0, 2.5]
    pen = np.zeros(n)
    pen[[10, 11, 12, 13]] = [2.0, 2.0, 1.5, 1.0]
    pen_heavy = pen * 1.7
    pen_heavy[13] = 0.1  # one pad below 20 % of the largest: still 3 of 4 shared
    prims = {1: _prim(1, carry), 2: _prim(2, pen), 3: _prim(3, pen_heavy), 4: _prim(4, carry * 0.5)}
    chosen = {pid: _Choice(p, None, None, None, None, None, None, {}) for pid, p in prims.items()}  # type: ignore[arg-type]
    assert _human_grasps(chosen, [1, 2, 3, 4]) == [[1, 4], [2, 3]]
    assert _human_grasps(chosen, [2, 1, 4, 3]) == [[2, 3], [1, 4]]


def test_grasp_plan_keeps_the_held_grasp_and_regrasps_where_it_cannot() -> None:
    """Three primitives, human grasps {1, 2} and {3}: grasp A serves 1 and 2 within tolerance,
    3 only on grasp B (its own): segments 1 2 1 3 1 give exactly two regrasps, 1->3 and 3->1,
    each with the held grasp's error as the reason."""
    from pbd.targets.mapping import _Choice, _plan_grasps

    n = 12
    f12 = np.zeros(n)
    f12[[0, 1, 2]] = 1.0
    f3 = np.zeros(n)
    f3[[6, 7, 8]] = 1.0
    prims = [_prim(1, f12, 50), _prim(2, f12 * 2, 30), _prim(3, f3, 20)]
    seq = PrimitiveSequence(
        primitives=prims,
        segments=[Segment(p, float(k), float(k) + 0.9) for k, p in enumerate([1, 2, 1, 3, 1])],
    )
    pts = np.zeros((2, 3))
    grasp_a = ContactSet(("t0", "t1"), ("a0", "a1"), pts, np.array([[1.0, 0, 0], [-1.0, 0, 0]]))
    grasp_b = ContactSet(("t0", "t1"), ("b0", "b1"), pts, np.array([[0, 1.0, 0], [0, -1.0, 0]]))
    error = {("a", 1): 0.01, ("a", 2): 0.05, ("a", 3): 0.4, ("b", 1): 0.3, ("b", 2): 0.3, ("b", 3): 0.02}

    class _Match:
        def __init__(self, e: float) -> None:
            self.rel_error = e

    def match_on(c: _Choice, cs: ContactSet, quick: bool = False) -> _Match:
        return _Match(error[(cs.sensors[0][0], c.primitive.id)])

    selected: list[list[int]] = []

    def select_group(group: list[_Choice], start: ContactSet) -> tuple[ContactSet, None]:
        selected.append([g.primitive.id for g in group])
        return (grasp_a if group[0].primitive.id in (1, 2) else grasp_b), None

    chosen = {p.id: _Choice(p, None, None, None, None, None, None, {}) for p in prims}  # type: ignore[arg-type]
    plan = _plan_grasps(seq, chosen, grasp_a, select_group, match_on, None, keep_tolerance=0.08)
    assert selected == [[1, 2], [3]]
    assert plan["human_grasps"] == [[1, 2], [3]]
    assert plan["n_regrasps"] == 2
    assert [(r["from_primitive"], r["to_primitive"]) for r in plan["regrasps"]] == [(1, 3), (3, 1)]
    assert plan["regrasps"][0]["held_grasp_cfi_error"] == pytest.approx(0.4)
    assert "40.0 %" in plan["regrasps"][0]["reason"]
    assert chosen[1].contacts is grasp_a and chosen[2].contacts is grasp_a and chosen[3].contacts is grasp_b
    assert plan["segment_grasp"] == [0, 0, 0, 1, 0]
    assert math.isclose(plan["keep_tolerance"], 0.08)


def test_report_section_lists_contacts_and_regrasps() -> None:
    from pbd.evaluation.grasp_plan import plan_markdown, plan_summary

    params = {
        "placement": {
            "pos": [0.075, -0.01, 0.025],
            "quat_wxyz": [1.0, 0.0, 0.0, 0.0],
            "info": {"kind": "searched", "where": {"index": "face 4 at (u +51.9, v -0.0) mm (pad f4p7)"}},
        },
        "grasp_plan": {
            "human_grasps": [[1], [2]],
            "grasps": {"0": [1], "1": [2]},
            "n_regrasps": 1,
            "regrasps": [{"time_s": 3.5, "from_primitive": 1, "to_primitive": 2, "reason": "CFI error 18.9 % > 8 %"}],
        },
    }
    plan = plan_summary({"params": params})
    md = "\n".join(plan_markdown(plan))
    assert "| index | face 4 at (u +51.9, v -0.0) mm (pad f4p7) |" in md
    assert "**1 planned regrasps**" in md and "| 3.50 | 1 → 2 | CFI error 18.9 % > 8 % |" in md
    assert "(75.0, -10.0, 25.0) mm" in md
    assert plan_summary({"params": {}}) is None and plan_markdown(None) == []
