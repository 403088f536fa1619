"""Contact selection (pbd.targets.contact_selection): neighbours, defaults, the search."""

from __future__ import annotations

import numpy as np
import pytest

from pbd.errors import InfeasibleTargetError, LayoutError
from pbd.robot import load_hand
from pbd.sensing import matsuo_prism
from pbd.targets import ContactSet, default_contact_set, match_cfi, pad_neighbours, select_contacts


@pytest.fixture(scope="module")
def prism():
    return matsuo_prism()


def _normal_moments(layout, pads: dict[str, float]) -> tuple[np.ndarray, np.ndarray]:
    """Second moments of normal pad forces f_i = -F_i n_i (what the demonstration measures)."""
    idx = [layout.index(k) for k in pads]
    f = -np.array(list(pads.values()))[:, None] * layout.normals[idx]
    t = np.cross(layout.positions[idx], f) / layout.radius
    return f.T @ f, t.T @ t


def test_pad_neighbours_on_the_prism(prism) -> None:
    nb = pad_neighbours(prism)
    assert set(nb["f0p0"]) == {"f0p1", "f1p0", "f5p0"}
    assert set(nb["f2p5"]) == {"f2p4", "f2p6", "f1p5", "f3p5"}
    assert all(len(v) in (3, 4) for v in nb.values())


def test_contact_set_from_pads(prism) -> None:
    cs = ContactSet.from_pads(prism, ("a", "b"), ("f0p3", "f3p6"))
    np.testing.assert_allclose(cs.points, prism.positions[[3, 36]])
    np.testing.assert_allclose(cs.normals, -prism.normals[[3, 36]])
    moved = cs.with_pad(prism, 1, "f2p6")
    assert moved.sensors == ("f0p3", "f2p6") and cs.sensors == ("f0p3", "f3p6")
    with pytest.raises(LayoutError, match="no sensor named"):
        ContactSet.from_pads(prism, ("a",), ("f9p9",))


def test_default_contact_set_is_the_planned_pads_at_the_cage(prism) -> None:
    """The robot config names no pads: the default set is the planner's pad-centre grasp at the
    hand's grasp-cage pose (pbd.robot.default_prism_contacts), one distinct pad per finger."""
    from pbd.robot.grasp_posture import default_prism_contacts

    hand = load_hand("allegro_right")
    assert "default_contacts" not in hand.config.raw.get("grasp", {})
    cs = default_contact_set(hand, prism)
    assert cs.fingertips == hand.fingertips
    assert cs.sensors == tuple(c.pad for c in default_prism_contacts(hand, prism))
    assert len(set(cs.sensors)) == hand.n_fingers and all(s in prism.names for s in cs.sensors)


def test_search_finds_the_assignment_that_produced_the_target(prism) -> None:
    """The target comes from normal forces on pads two moves away: the search reaches it (error ~0),
    and improves on the starting assignment."""
    tips = ("a", "b", "c", "d")
    truth = {"f4p7": 6.0, "f4p4": 3.0, "f1p6": 6.0, "f1p3": 3.0}  # balanced antipodal pairs
    s_f, s_t = _normal_moments(prism, truth)
    start = ContactSet.from_pads(prism, tips, ("f4p7", "f4p5", "f1p6", "f1p5"))
    lam = 1.0 / prism.radius
    first = match_cfi(start.points, start.normals, s_f, s_t, mu=0.8, lam=lam, n_starts=3)
    sel = select_contacts(prism, start, s_f, s_t, mu=0.8, wrench=np.zeros(6), tolerance=1e-3, n_starts=6)
    assert sel.match.rel_error < 1e-3 < first.rel_error
    assert sel.history[0] == (start.sensors, pytest.approx(first.rel_error))
    assert len(set(sel.contacts.sensors)) == 4


def test_search_respects_reachability(prism) -> None:
    tips = ("a", "b")
    s_f, s_t = _normal_moments(prism, {"f0p8": 5.0, "f3p8": 5.0})
    start = ContactSet.from_pads(prism, tips, ("f0p5", "f3p5"))
    seen = []

    def reachable(cs: ContactSet):
        seen.append(cs.sensors)
        return None if any(s.endswith("p7") for s in cs.sensors) else np.zeros(3)

    sel = select_contacts(
        prism,
        start,
        s_f,
        s_t,
        mu=0.8,
        wrench=np.zeros(6),
        reachable=reachable,
        pad_reachable=lambda j, pad: not pad.startswith(("f1", "f2", "f4", "f5")),
        max_steps=3,
    )
    assert all(s.startswith(("f0", "f3")) for key, _ in sel.history for s in key)
    assert not any(s.endswith("p7") for s in sel.contacts.sensors)
    np.testing.assert_array_equal(sel.posture, np.zeros(3))
    assert seen[0] == start.sensors


def test_unreachable_default_raises(prism) -> None:
    s_f, s_t = _normal_moments(prism, {"f0p5": 5.0, "f3p5": 5.0})
    start = ContactSet.from_pads(prism, ("a", "b"), ("f0p5", "f3p5"))
    with pytest.raises(InfeasibleTargetError, match="not reachable"):
        select_contacts(prism, start, s_f, s_t, mu=0.8, wrench=np.zeros(6), reachable=lambda cs: None)


def test_joint_torques_are_the_virtual_work_gradient(prism) -> None:
    """τ − g(q) = ∂/∂q Σ_j f_j · p_j(q), p_j rigidly attached to tip j (finite differences)."""
    from pbd.targets import joint_torques, object_pose

    hand = load_hand("allegro_right")
    q0 = hand.posture("pre_grasp")
    cs = default_contact_set(hand, prism)
    rng = np.random.default_rng(0)
    forces = rng.normal(size=(hand.n_fingers, 3)) * 3.0
    pos, rot = object_pose(hand)
    pw = cs.points @ rot.T + pos
    c0, r0 = hand.fingertip_positions(q0), hand.fingertip_rotations(q0)
    local = np.einsum("mji,mj->mi", r0, pw - c0)  # contact points in the tip frames

    def work(q: np.ndarray) -> float:
        p = hand.fingertip_positions(q) + np.einsum("mij,mj->mi", hand.fingertip_rotations(q), local)
        return float(np.sum((forces @ rot.T) * p))

    h = 1e-6
    grad = np.array([(work(q0 + h * e) - work(q0 - h * e)) / (2 * h) for e in np.eye(hand.n_joints)])
    tau = joint_torques(hand, q0, cs.points, forces)
    np.testing.assert_allclose(tau - hand.gravity(q0), grad, atol=1e-6)
    idle = joint_torques(hand, q0, cs.points, forces, active=np.zeros(hand.n_fingers, dtype=bool))
    np.testing.assert_allclose(idle, hand.gravity(q0), atol=1e-12)


def test_search_lifts_fingertips_a_weak_target_does_not_need(prism) -> None:
    """A weak antipodal pinch (tr S_f* = 2.88 N²) cannot be made by 3 or 4 fingertips that each
    press >= 1 N (tr S_f >= M N²); lifting two reaches it exactly."""
    truth = {"f4p7": 1.2, "f1p6": 1.2}
    s_f, s_t = _normal_moments(prism, truth)
    start = ContactSet.from_pads(prism, ("a", "b", "c", "d"), ("f4p7", "f4p4", "f1p6", "f1p3"))
    kw = dict(mu=0.8, wrench=np.zeros(6), free=(0, 1, 2, 3, 4), f_min=1.0, tolerance=1e-3, n_starts=6)
    pressing = select_contacts(prism, start, s_f, s_t, **kw)
    lifting = select_contacts(prism, start, s_f, s_t, min_active=2, **kw)
    assert sum(lifting.contacts.active) == 2
    assert lifting.match.forces.shape == (2, 3)
    assert lifting.match.rel_error < 1e-3 < pressing.match.rel_error
    assert "-" in lifting.contacts.key
    three = select_contacts(prism, start, s_f, s_t, min_active=3, **kw)
    assert sum(three.contacts.active) == 3 and three.match.rel_error > lifting.match.rel_error


def _normal_caps(layout, cap: float, pads: tuple[str, ...]):
    """force_bounds: the normal force of a contact on one of ``pads`` is at most ``cap`` [N]."""

    def bounds(cs: ContactSet):
        act = cs.active_index
        rows = []
        for k, j in enumerate(act):
            if cs.sensors[j] in pads:
                row = np.zeros(3 * len(act))
                row[3 * k : 3 * k + 3] = cs.normals[j]
                rows.append(row)
        if not rows:
            return None
        a = np.array(rows)
        return a, np.full(len(rows), -100.0), np.full(len(rows), cap)

    return bounds


def test_search_scores_assignments_within_force_bounds(prism) -> None:
    """The target comes from 5 N on the high pads 8, but the bounds allow only 2 N on pads 7-9:
    scored within the bounds, the search ends on an assignment whose forces satisfy them and which
    beats the unbounded search's pads matched within the bounds."""
    s_f, s_t = _normal_moments(prism, {"f0p8": 5.0, "f3p8": 5.0})
    start = ContactSet.from_pads(prism, ("a", "b"), ("f0p5", "f3p5"))
    kw = dict(mu=0.8, wrench=np.zeros(6), tolerance=1e-3, n_starts=4)
    high = tuple(n for n in prism.names if n.endswith(("p7", "p8", "p9")))
    bounds = _normal_caps(prism, 2.0, high)
    free = select_contacts(prism, start, s_f, s_t, **kw)
    assert free.match.rel_error < 1e-3
    a, lo, hi = bounds(free.contacts)
    assert np.max(a @ free.match.forces.reshape(-1)) > 4.0  # the unbounded answer presses the high pads
    sel = select_contacts(prism, start, s_f, s_t, force_bounds=bounds, **kw)
    b = bounds(sel.contacts)
    if b is not None:
        a, lo, hi = b
        val = a @ sel.match.forces.reshape(-1)
        assert np.all(val >= lo - 1e-6) and np.all(val <= hi + 1e-6)
    own = match_cfi(
        free.contacts.points,
        free.contacts.normals,
        s_f,
        s_t,
        mu=0.8,
        lam=1.0 / prism.radius,
        linear_bounds=bounds(free.contacts),
        n_starts=4,
    )
    assert sel.match.rel_error < own.rel_error
    assert free.match.rel_error < sel.match.rel_error  # the bounds cost fidelity


def test_force_bounds_that_hold_change_nothing(prism) -> None:
    """Bounds every unconstrained match satisfies leave the search and its result bit-identical
    (why torque-aware selection leaves the Allegro's screw targets unchanged)."""
    s_f, s_t = _normal_moments(prism, {"f0p7": 5.0, "f3p6": 4.0})
    start = ContactSet.from_pads(prism, ("a", "b"), ("f0p5", "f3p5"))
    kw = dict(mu=0.8, wrench=np.zeros(6), free=(0, 1, 2, 3, 4), n_starts=3)
    plain = select_contacts(prism, start, s_f, s_t, **kw)
    loose = select_contacts(prism, start, s_f, s_t, force_bounds=_normal_caps(prism, 1e3, prism.names), **kw)
    assert loose.history == plain.history
    np.testing.assert_array_equal(loose.match.forces, plain.match.forces)


def test_robot_torque_bounds_are_the_static_joint_torques(prism) -> None:
    """trifinger: A f = Σ J_jᵀ R f_j and the bounds ±0.9 τ_max − g(q) at the grasp posture
    (checked with joint_torques, i.e. the Jacobians at the contact points)."""
    from pbd.robot import grasp_posture
    from pbd.targets import joint_torques
    from pbd.targets.contact_selection import contact_specs, robot_torque_bounds

    hand = load_hand("trifinger")
    cs = default_contact_set(hand, prism)
    q = grasp_posture(hand, prism, contact_specs(hand, cs))
    a, lo, hi = robot_torque_bounds(hand, prism, 0.9)(cs)
    g = hand.gravity(q)
    np.testing.assert_allclose(lo, -0.9 * hand.torque_limit - g, atol=1e-6)
    np.testing.assert_allclose(hi, 0.9 * hand.torque_limit - g, atol=1e-6)
    forces = np.random.default_rng(3).normal(size=(hand.n_fingers, 3)) * 4.0
    np.testing.assert_allclose(a @ forces.reshape(-1), joint_torques(hand, q, cs.points, forces) - g, atol=1e-5)
