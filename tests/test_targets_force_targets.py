"""ForceTargets JSON and make_targets, including the screw demo on the Allegro prism grasp."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from pbd.control import cone_violation, grasp_matrix
from pbd.errors import ConfigError, ModelFormatError, OutputExistsError
from pbd.primitives import Primitive, PrimitiveSequence, Segment
from pbd.robot import load_hand
from pbd.sensing import matsuo_prism
from pbd.targets import TARGETS_SCHEMA, ForceTargets, make_targets, object_pose, weight_wrench
from pbd.targets.mapping import FIXTURE_FREE_COMPONENTS
from pbd.targets.placement import placement_of

MU_INNER = 0.8 * 0.8 * math.cos(math.pi / 8)  # make_targets: friction_margin 0.8


@pytest.fixture(scope="module")
def hand():
    return load_hand("allegro_right")


def _svd_cfi(points: np.ndarray, forces: np.ndarray, lam: float) -> np.ndarray:
    w_t = (lam * np.cross(points, forces)).T
    return np.concatenate([np.pad(np.linalg.svd(w, compute_uv=False), (0, 3))[:3] for w in (forces.T, w_t)])


def _pad_primitive(pid: int, pads: dict[str, float]) -> Primitive:
    """A contact primitive from hand-written normal pad forces on the prism (what describe() computes)."""
    lay = matsuo_prism()
    idx = [lay.index(k) for k in pads]
    f = -np.array(list(pads.values()))[:, None] * lay.normals[idx]
    w_t = (np.cross(lay.positions[idx], f) / lay.radius).T
    u_f, s_f, _ = np.linalg.svd(f.T)
    u_t, s_t, _ = np.linalg.svd(w_t)
    cfi = np.concatenate([np.pad(s_f, (0, 3))[:3], np.pad(s_t, (0, 3))[:3]])
    return Primitive(
        id=pid,
        kind="contact",
        n_frames=10,
        cfi_mean=cfi,
        cfi_std=np.zeros(6),
        U_f=u_f,
        U_t=u_t,
        force_moment=f.T @ f,
        torque_moment=w_t @ w_t.T,
    )


def _sequence(prims: list[Primitive]) -> PrimitiveSequence:
    segs = [Segment(p.id, float(i), float(i) + 0.5) for i, p in enumerate(prims)]
    return PrimitiveSequence(prims, segs, source="test", method="cfi", rate=33.0, layout=matsuo_prism())


@pytest.fixture(scope="module")
def small_targets(hand):
    """A power-grasp-like primitive (fingers around the prism, thumb opposite) and a noncontact one."""
    grasp = {"f0p4": 9.0, "f0p6": 7.0, "f2p5": 4.0, "f3p4": 5.0, "f3p6": 4.0, "f4p7": 6.0, "f5p3": 3.0}
    noncontact = Primitive(id=0, kind="noncontact", n_frames=5, cfi_mean=np.full(6, 0.2))
    seq = _sequence([noncontact, _pad_primitive(1, grasp)])
    return seq, make_targets(seq, hand, check_posture=False, max_steps=1, n_starts=6, min_active=None)


def test_weight_wrench_closed_form() -> None:
    np.testing.assert_allclose(weight_wrench(0.5, np.eye(3)), [0, 0, 0.5 * 9.81, 0, 0, 0])
    rx = np.array([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]])  # Rx(90°): object y is world up
    np.testing.assert_allclose(weight_wrench(1.0, rx), [0, 9.81, 0, 0, 0, 0], atol=1e-12)


def test_hand_written_primitive_targets(small_targets, hand) -> None:
    seq, ft = small_targets
    assert ft.robot == "allegro_right" and ft.object == "matsuo-prism" and ft.mu == 0.8
    assert ft.ids == [0, 1]
    t = ft.for_primitive(1)
    lay = seq.layout
    lam = 1.0 / lay.radius
    assert t.cfi_rel_error < 0.05
    np.testing.assert_allclose(t.cfi_target, seq.primitive(1).cfi_mean)
    np.testing.assert_allclose(t.cfi_achieved, _svd_cfi(t.points, t.forces, lam), atol=1e-9)
    fn = np.einsum("ij,ij->i", t.forces, t.normals)
    np.testing.assert_allclose(t.cfi_normal, _svd_cfi(t.points, fn[:, None] * t.normals, lam), atol=1e-9)
    # points are the pads' centres, normals inward
    for j, pad in enumerate(t.sensors):
        np.testing.assert_allclose(t.points[j], lay.positions[lay.index(pad)])
        np.testing.assert_allclose(t.normals[j], -lay.normals[lay.index(pad)])
    # the stored wrench is the forces' net wrench; the hinge leaves only the torque about z imposed
    g = grasp_matrix(t.points) @ t.forces.reshape(-1)
    np.testing.assert_allclose(g, t.wrench, atol=1e-9)
    assert abs(g[5]) < 1e-6
    assert np.all(cone_violation(t.forces, t.normals, MU_INNER) <= 1e-6)
    assert np.all(fn >= 1.0 - 1e-6)  # make_targets f_min
    assert t.active.all() and t.fingertips == hand.fingertips and t.fingers == hand.fingers


def test_noncontact_opens_the_hand(small_targets) -> None:
    _, ft = small_targets
    t = ft.for_primitive(0)
    assert t.kind == "noncontact" and t.posture is None
    assert not t.active.any() and np.all(t.forces == 0) and t.sensors == (None,) * 4
    assert t.cfi_rel_error == 0.0 and t.extra["primitive_cfi_mean"] == [0.2] * 6


def test_json_round_trip_and_embedding(small_targets, tmp_path) -> None:
    seq, ft = small_targets
    path = ft.save(tmp_path / "t.json")
    with pytest.raises(OutputExistsError):
        ft.save(path)
    back = ForceTargets.load(path)
    assert back.to_dict() == ft.to_dict()
    assert json.loads(path.read_text())["schema"] == TARGETS_SCHEMA
    emb = ft.embed(seq)
    assert seq.targets is None and emb.targets == ft.to_dict()
    emb.save(tmp_path / "seq.json")
    again = PrimitiveSequence.load(tmp_path / "seq.json")
    assert ForceTargets.from_sequence(again).to_dict() == ft.to_dict()
    assert ForceTargets.load(tmp_path / "seq.json").to_dict() == ft.to_dict()
    with pytest.raises(ModelFormatError, match="no primitive 7; ids: \\[0, 1\\]"):
        ft.for_primitive(7)


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda d: d.update(schema="pbd.targets/0"), "schema"),
        (lambda d: d["primitives"][1].update(forces=[[0, 0, 0]]), "forces"),
        (lambda d: d["primitives"][1].update(active=[True]), "active"),
        (lambda d: d["primitives"][1]["normals"].__setitem__(0, [0, 0, 2.0]), "unit vector"),
        (lambda d: d.pop("robot"), "robot"),
    ],
)
def test_malformed_json_raises(small_targets, edit, message: str) -> None:
    d = json.loads(json.dumps(small_targets[1].to_dict()))
    edit(d)
    with pytest.raises(ModelFormatError, match=message):
        ForceTargets.from_dict(d, where="t.json")


def test_free_fixture_imposes_the_weight(hand) -> None:
    seq = _sequence([_pad_primitive(0, {"f4p7": 6.0, "f4p4": 5.0, "f1p6": 6.0, "f1p4": 5.0})])
    ft = make_targets(seq, hand, fixture="free", select=False, check_posture=False, n_starts=4)
    t = ft.for_primitive(0)
    w = weight_wrench(0.253, object_pose(hand, placement_of(ft))[1])  # at the planned placement
    np.testing.assert_allclose(grasp_matrix(t.points) @ t.forces.reshape(-1), w, atol=1e-6)
    np.testing.assert_allclose(t.extra["task_wrench"], w)
    assert FIXTURE_FREE_COMPONENTS["free"] == ()
    with pytest.raises(ConfigError, match="unknown fixture"):
        make_targets(seq, hand, fixture="glued", check_posture=False)
    with pytest.raises(ConfigError, match="wrench"):
        make_targets(seq, hand, wrench=[1, 2], check_posture=False)


def test_screw_demo_targets_within_5_percent(hand) -> None:
    """Issue 5: for the screw demo's primitives on the Allegro prism grasp, the targets' CFI is
    within 5 % of the human primitive's (synthetic screw task, CFI segmentation, k = 2)."""
    from pbd.segmentation import segment
    from pbd.synth import TASKS

    log = TASKS["screw"](seed=0)
    seq, _ = segment(log, method="cfi", k=2)
    ft = make_targets(seq, hand)
    contact = [p for p in seq.primitives if p.kind == "contact"]
    assert contact, "the screw demo has a contact (rotation) primitive"
    for p in seq.primitives:
        t = ft.for_primitive(p.id)
        if p.kind == "noncontact":
            assert t.posture is None and not t.active.any()
            continue
        assert t.cfi_rel_error < 0.05, (p.id, t.cfi_target, t.cfi_achieved)
        np.testing.assert_allclose(t.cfi_target, p.cfi_mean)
        assert t.posture is not None and t.posture.shape == (hand.n_joints,)
        assert t.extra["max_torque_ratio"] < 1.0  # the hand can hold these forces statically
        assert np.all(t.posture >= hand.lower - 1e-9) and np.all(t.posture <= hand.upper + 1e-9)
        # the posture puts the tip spheres on the pads: centre = pad + r * outward normal
        pos, rot = object_pose(hand)
        centres = (t.points - hand.tip_radius * t.normals) @ rot.T + pos
        np.testing.assert_allclose(hand.fingertip_positions(t.posture), centres, atol=1e-4)


def test_layout_without_mass_on_a_hinge(hand) -> None:
    """A user layout without the object's mass: fine on the hinge (it carries the weight), an error
    for a free object; an explicit wrench array is taken as given."""
    lay = matsuo_prism()
    bare = type(lay).from_dict({k: v for k, v in lay.to_dict().items() if k != "object"})
    prim = _pad_primitive(0, {"f4p7": 6.0, "f4p4": 5.0, "f1p6": 6.0, "f1p4": 5.0})
    seq = PrimitiveSequence([prim], [Segment(0, 0.0, 1.0)], method="cfi", layout=bare)
    t = make_targets(seq, hand, select=False, check_posture=False, n_starts=2).for_primitive(0)
    np.testing.assert_allclose(t.extra["task_wrench"], np.zeros(6))
    with pytest.raises(ConfigError, match="mass"):
        make_targets(seq, hand, fixture="free", check_posture=False)
    w = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.01])
    t = make_targets(seq, hand, wrench=w, select=False, check_posture=False, n_starts=2).for_primitive(0)
    assert t.wrench[5] == pytest.approx(0.01, abs=1e-6)


def test_lifted_fingertips_are_inactive_with_zero_force(hand) -> None:
    seq = _sequence([_pad_primitive(0, {"f4p7": 1.2, "f1p6": 1.2})])  # too weak for 3 tips at >= 1 N
    t = make_targets(seq, hand, min_active=2, check_posture=False, n_starts=4).for_primitive(0)
    off = ~t.active
    assert t.active.sum() == 2 and all(s is None for s, a in zip(t.sensors, t.active, strict=True) if not a)
    assert np.all(t.forces[off] == 0.0)
    assert t.cfi_rel_error < 1e-3
    lam = 1.0 / seq.layout.radius
    np.testing.assert_allclose(t.cfi_achieved, _svd_cfi(t.points, t.forces, lam), atol=1e-9)
    np.testing.assert_allclose(grasp_matrix(t.points) @ t.forces.reshape(-1), t.wrench, atol=1e-9)


def test_shared_contacts_use_one_contact_set(hand) -> None:
    a = _pad_primitive(0, {"f4p8": 6.0, "f4p3": 4.0, "f1p7": 5.0, "f1p3": 4.0})
    b = _pad_primitive(1, {"f4p6": 5.0, "f3p4": 2.0, "f1p4": 5.0})
    seq = _sequence([a, b])
    kw = dict(check_posture=False, n_starts=2, search_starts=2, max_steps=1, min_active=None, tolerance=0.05)
    own = make_targets(seq, hand, **kw)
    shared = make_targets(seq, hand, shared_contacts=True, **kw)
    ta, tb = shared.for_primitive(0), shared.for_primitive(1)
    assert shared.params["shared_contacts"] and ta.extra["shared_contacts"] and tb.extra["shared_contacts"]
    assert ta.sensors == tb.sensors
    np.testing.assert_array_equal(ta.points, tb.points)
    candidates = [own.for_primitive(0).sensors, own.for_primitive(1).sensors, tuple(ta.extra["default_sensors"])]
    assert ta.sensors in candidates
    for t in (ta, tb):
        np.testing.assert_allclose(grasp_matrix(t.points) @ t.forces.reshape(-1), t.wrench, atol=1e-9)
        assert abs(t.wrench[5]) < 1e-6


def test_torque_share_limits_the_static_joint_torques(hand) -> None:
    """A primitive whose targets need > 40 % of the torque limits at the default grasp: re-matched
    with the limits as constraints, the static torques stay within 40 % (independent check)."""
    from pbd.targets import joint_torques

    prim = _pad_primitive(0, {"f4p7": 9.0, "f4p3": 8.0, "f1p6": 12.0, "f1p3": 6.0, "f3p5": 5.0})
    seq = _sequence([prim])
    free = make_targets(seq, hand, select=False, torque_share=None, n_starts=4).for_primitive(0)
    assert free.extra["max_torque_ratio"] > 0.4
    t = make_targets(seq, hand, select=False, torque_share=0.4, n_starts=4).for_primitive(0)
    assert t.extra["torque_limited"] is True
    tau = joint_torques(hand, t.posture, t.points, t.forces)
    assert np.max(np.abs(tau) / hand.torque_limit) <= 0.4 + 1e-6
    assert t.cfi_rel_error >= free.cfi_rel_error - 1e-6  # the limits cost CFI fidelity, never gain it
    assert abs(grasp_matrix(t.points) @ t.forces.reshape(-1))[5] < 1e-6


def test_screw_demo_targets_on_the_trifinger_within_its_torque_limits() -> None:
    """The small hand (3 fingertips, 1 N m joints) on the screw demo: torque-aware contact selection
    reaches the human primitive's CFI within 5 % with static joint torques within 90 % of the
    limits (independent check), closer than selecting on the CFI alone and limiting afterwards."""
    from pbd.segmentation import segment
    from pbd.synth import TASKS
    from pbd.targets import joint_torques

    tri = load_hand("trifinger")
    seq, _ = segment(TASKS["screw"](seed=0), method="cfi", k=2)
    aware = make_targets(seq, tri)
    plain = make_targets(seq, tri, torque_aware=False)
    assert aware.params["torque_aware"] is True and plain.params["torque_aware"] is False
    for p in seq.primitives:
        if p.kind != "contact":
            continue
        t = aware.for_primitive(p.id)
        assert t.cfi_rel_error < 0.05, (t.sensors, t.cfi_target, t.cfi_achieved)
        tau = joint_torques(tri, t.posture, t.points, t.forces, obj=placement_of(aware))
        assert np.max(np.abs(tau) / tri.torque_limit) <= 0.9 + 1e-6
        assert t.extra["max_torque_ratio"] == pytest.approx(np.max(np.abs(tau) / tri.torque_limit))
        assert t.cfi_rel_error < plain.for_primitive(p.id).cfi_rel_error


def test_torque_aware_selection_comes_from_the_robot_config(hand, tmp_path) -> None:
    """[grasp] torque_aware_selection: absent (Allegro) -> off, the trifinger sets it; not a bool:
    ConfigError naming the key."""
    import shutil
    from pathlib import Path

    seq = _sequence([_pad_primitive(0, {"f4p7": 6.0, "f4p4": 5.0, "f1p6": 6.0, "f1p4": 5.0})])
    kw = dict(select=False, check_posture=False, n_starts=2)
    assert make_targets(seq, hand, **kw).params["torque_aware"] is False
    assert make_targets(seq, hand, torque_aware=True, **kw).params["torque_aware"] is True
    tri = load_hand("trifinger")
    assert tri.config.raw["grasp"]["torque_aware_selection"] is True
    src = Path(tri.config.source).parent
    shutil.copy(src / "trifinger.urdf", tmp_path / "trifinger.urdf")
    text = (
        (src / "trifinger.toml").read_text().replace("torque_aware_selection = true", 'torque_aware_selection = "yes"')
    )
    (tmp_path / "trifinger.toml").write_text(text)
    bad = load_hand(str(tmp_path / "trifinger.toml"))
    with pytest.raises(ConfigError, match="torque_aware_selection"):
        make_targets(seq, bad, **kw)
