"""HandModel (Pinocchio) against MuJoCo compiled from the same prepared URDF, both hands."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from pbd.errors import ConfigError, RobotModelError
from pbd.robot import known_robots, load_hand, load_robot_config
from pbd.robot.hand_model import HandModel

HANDS = ["allegro_right", "allegro_left", "trifinger"]
N_RANDOM = 50


@pytest.fixture(scope="module", params=HANDS)
def pair(request: pytest.FixtureRequest) -> tuple[HandModel, mujoco.MjModel]:
    hand = load_hand(request.param)
    model = mujoco.MjSpec.from_string(hand.urdf.mujoco_xml).compile()
    return hand, model


def test_known_robots_lists_shipped_configs() -> None:
    assert set(HANDS) <= set(known_robots())


def test_shapes_and_attributes(pair: tuple[HandModel, mujoco.MjModel]) -> None:
    hand, model = pair
    n, m = hand.n_joints, hand.n_fingers
    assert model.njnt == n and len(hand.joint_names) == n
    q = hand.posture("open")
    assert hand.fingertip_positions(q).shape == (m, 3)
    assert hand.contact_jacobians(q).shape == (m, 3, n)
    assert hand.gravity(q).shape == (n,)
    assert hand.torque_limit.shape == (n,) and np.all(hand.torque_limit > 0)
    assert hand.tip_radius > 0
    for posture in hand.postures.values():
        assert np.all(posture >= hand.lower) and np.all(posture <= hand.upper)
    # every joint moves exactly one fingertip or none; each fingertip has >= 3 joints
    assert all(len(j) >= 3 for j in hand.finger_joints)
    flat = np.concatenate(hand.finger_joints)
    assert len(flat) == len(set(flat.tolist()))


def _mj_index(hand: HandModel, model: mujoco.MjModel) -> tuple[np.ndarray, np.ndarray]:
    qadr = np.array([model.joint(name).qposadr[0] for name in hand.joint_names])
    dadr = np.array([model.joint(name).dofadr[0] for name in hand.joint_names])
    return qadr, dadr


def test_pinocchio_matches_mujoco_1e9(pair: tuple[HandModel, mujoco.MjModel]) -> None:
    """>= 50 random q: fingertip positions, contact-point Jacobians, gravity, mass matrix."""
    hand, model = pair
    data = mujoco.MjData(model)
    qadr, dadr = _mj_index(hand, model)
    rng = np.random.default_rng(7)
    tip_bodies = [model.body(f).id for f in hand.fingertips]
    err = {"pos": 0.0, "jac": 0.0, "grav": 0.0, "mass": 0.0}
    for _ in range(N_RANDOM):
        q = rng.uniform(hand.lower, hand.upper)
        data.qpos[qadr] = q
        data.qvel[:] = 0.0
        mujoco.mj_forward(model, data)
        tips = hand.fingertip_positions(q)
        err["pos"] = max(err["pos"], np.abs(tips - data.xpos[tip_bodies]).max())
        # contact points on the tip sphere surface, in random directions
        dirs = rng.normal(size=tips.shape)
        points = tips + hand.tip_radius * dirs / np.linalg.norm(dirs, axis=1, keepdims=True)
        jac = hand.contact_jacobians(q, points)
        for j, body in enumerate(tip_bodies):
            jacp = np.zeros((3, model.nv))
            mujoco.mj_jac(model, data, jacp, None, points[j], body)
            err["jac"] = max(err["jac"], np.abs(jac[j] - jacp[:, dadr]).max())
        err["grav"] = max(err["grav"], np.abs(hand.gravity(q) - data.qfrc_bias[dadr]).max())
        full = np.zeros((model.nv, model.nv))
        mujoco.mj_fullM(model, data, full)
        err["mass"] = max(err["mass"], np.abs(hand.mass_matrix(q) - full[np.ix_(dadr, dadr)]).max())
    assert err["pos"] < 1e-9, err
    assert err["jac"] < 1e-9, err
    assert err["grav"] < 1e-9, err
    assert err["mass"] < 1e-9, err


def test_contact_jacobian_finite_difference() -> None:
    """J at a point fixed in the tip frame = d(point)/dq by central differences."""
    hand = load_hand("trifinger")
    rng = np.random.default_rng(3)
    q = rng.uniform(hand.lower, hand.upper)
    offset_local = np.array([0.0, 0.0, hand.tip_radius])

    def points(qq: np.ndarray) -> np.ndarray:
        return hand.fingertip_positions(qq) + hand.fingertip_rotations(qq) @ offset_local

    jac = hand.contact_jacobians(q, points(q))
    h = 1e-6
    for i in range(hand.n_joints):
        dq = np.zeros(hand.n_joints)
        dq[i] = h
        fd = (points(q + dq) - points(q - dq)) / (2 * h)
        np.testing.assert_allclose(jac[:, :, i], fd, atol=1e-8)


def test_gravity_is_energy_gradient() -> None:
    """g(q) = dV/dq with V = sum m_i g z_i (finite differences of the potential energy)."""
    import pinocchio as pin

    hand = load_hand("allegro_right")
    q = hand.posture("pre_grasp")

    def potential(qq: np.ndarray) -> float:
        return float(pin.computePotentialEnergy(hand.model, hand.data, qq))

    h = 1e-6
    fd = np.array([(potential(q + h * e) - potential(q - h * e)) / (2 * h) for e in np.eye(hand.n_joints)])
    np.testing.assert_allclose(hand.gravity(q), fd, atol=1e-7)


def test_allegro_inertias_balanced_identically() -> None:
    hand = load_hand("allegro_right")
    assert set(hand.urdf.balanced_links) == {"link_3.0", "link_7.0", "link_11.0", "link_15.0"}


def test_unknown_robot_lists_known() -> None:
    with pytest.raises(RobotModelError, match=r"unknown robot 'no_such_hand'; valid: .*allegro_right"):
        load_hand("no_such_hand")


def test_missing_frame_lists_frames(tmp_path) -> None:
    src = load_robot_config("trifinger").source
    text = src.read_text().replace('"finger2_tip"]', '"finger9_tip"]')
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace('urdf = "trifinger.urdf"', f'urdf = "{src.parent / "trifinger.urdf"}"'))
    with pytest.raises(RobotModelError, match=r"finger9_tip.*frames that exist: .*finger2_tip"):
        load_hand(bad)


def test_unknown_posture_joint(tmp_path) -> None:
    src = load_robot_config("trifinger").source
    text = src.read_text().replace('urdf = "trifinger.urdf"', f'urdf = "{src.parent / "trifinger.urdf"}"')
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace('"finger0_middle_joint" = 0.5', '"finger7_joint" = 0.5'))
    with pytest.raises(ConfigError, match="finger7_joint"):
        load_hand(bad)
    with pytest.raises(ConfigError, match="postures"):
        load_hand("trifinger").posture("nope")


@pytest.mark.parametrize("name", HANDS)
def test_every_glove_region_mapped(name: str) -> None:
    from pbd.robot import FARIA_REGIONS
    from pbd.sensing.regions import HAND_REGIONS, PALM_AREAS

    hand = load_hand(name)
    assert set(hand.config.regions) == set(FARIA_REGIONS)
    # the map covers the whole vocabulary: palm sub-areas (and the thumb's metacarpal) fall back to the palm
    assert set(FARIA_REGIONS) <= set(HAND_REGIONS) <= set(hand.regions)
    assert {hand.regions[a] for a in (*PALM_AREAS, "thumb_metacarpal")} == {hand.config.regions["palm"]}
    assert hand.regions["index_tip"] == hand.regions["index_distal"]
    try:
        from pbd.sensing import tekscan_grip_glove
    except ImportError:  # pragma: no cover - glove written by another area
        return
    assert set(tekscan_grip_glove().region_names) == set(FARIA_REGIONS)


def test_wrong_joint_vector_is_a_pbd_error_and_a_value_error() -> None:
    from pbd.errors import PbdError
    from pbd.robot import HandInputError

    hand = load_hand("trifinger")
    with pytest.raises(HandInputError, match=rf"q must have shape \({hand.n_joints},\)") as err:
        hand.gravity(np.zeros(hand.n_joints + 1))
    assert isinstance(err.value, PbdError) and isinstance(err.value, ValueError)
