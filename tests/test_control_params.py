"""Tests of pbd.control.ControllerParams and how GraspForceController takes it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pbd.control import ControlInputError, GraspForceController
from pbd.control.params import ControllerParams
from pbd.errors import ConfigError
from pbd.robot import load_hand


@pytest.fixture(scope="module")
def hand():
    return load_hand("allegro_right")


def test_one_default_per_parameter_and_the_integral_gain_default():
    p = ControllerParams()
    assert p.force_integral_gain == 100.0  # what every `pbd run` uses (the executor's former default)
    assert p.as_dict()["mu"] == 0.6 and p.facets == 8 and p.f_max == math.inf
    assert set(p.as_dict()) == set(ControllerParams.field_names())


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("mu", 0.0),
        ("mu", math.nan),
        ("facets", 2),
        ("facets", 8.5),
        ("f_min", -1.0),
        ("torque_fraction", 0.0),
        ("torque_fraction", 1.5),
        ("kp", -0.1),
        ("kd", [0.1, -0.1]),
        ("joint_damping", "lots"),
        ("singular_damping", 0.0),
        ("wrench_length", 0.0),
        ("force_integral_gain", -1.0),
        ("integral_bound", math.inf),
        ("integral_bound_rel", math.nan),
        ("ramp_time", -0.1),
        ("fast_path", "yes"),
        ("posture", object()),
    ],
)
def test_bad_values_name_the_field(field, value):
    with pytest.raises(ControlInputError, match=field) as info:
        ControllerParams(**{field: value})
    assert isinstance(info.value, ConfigError) and isinstance(info.value, ValueError)
    assert "\n" not in str(info.value)


def test_bounds_of_the_normal_force():
    assert ControllerParams(f_min=2.0, f_max=2.0).f_max == 2.0  # an equality on the normal force is valid
    with pytest.raises(ControlInputError, match="f_min"):
        ControllerParams(f_min=3.0, f_max=2.0)


def test_unknown_solver_lists_the_installed_ones():
    import qpsolvers

    with pytest.raises(ConfigError, match="installed solvers") as info:
        ControllerParams(solver="nope")
    message = str(info.value)
    assert "unknown QP solver 'nope'; valid: " in message and "ControllerParams.solver" in message
    assert all(name in message for name in qpsolvers.available_solvers)


def test_keyword_overrides_go_through_replace(hand):
    base = ControllerParams(mu=0.8, kp=0.0)
    ctrl = GraspForceController(hand, params=base, solver="osqp", kd=0.02)
    assert ctrl.params == base.replace(solver="osqp", kd=0.02)
    assert ctrl.params.mu == 0.8 and ctrl.solver == "osqp"
    np.testing.assert_array_equal(ctrl.kd, np.full(hand.n_joints, 0.02))
    np.testing.assert_array_equal(ctrl.kp, 0.0)
    assert ctrl.pyramid.mu == 0.8
    # a mapping works as well (e.g. a TOML table)
    assert GraspForceController(hand, params={"mu": 0.7}).params.mu == 0.7


def test_unknown_keyword_is_a_config_error_listing_the_valid_ones(hand):
    with pytest.raises(ConfigError, match="unknown controller parameter 'kp_posture'; valid: ") as info:
        GraspForceController(hand, kp_posture=2.0)
    assert "force_integral_gain" in str(info.value) and "kp" in str(info.value)


def test_force_integral_gain_setter_keeps_params_in_step(hand):
    ctrl = GraspForceController(hand)
    assert ctrl.force_integral_gain == 100.0
    ctrl.force_integral_gain = 50.0
    assert ctrl.force_integral_gain == 50.0 and ctrl.params.force_integral_gain == 50.0
    with pytest.raises(ControlInputError, match="force_integral_gain"):
        ctrl.force_integral_gain = -1.0
    assert ctrl.force_integral_gain == 50.0


def test_per_joint_gains_of_the_wrong_length_are_refused(hand):
    with pytest.raises(ControlInputError, match=r"kp must be finite and >= 0 \(scalar or \(16,\)\)"):
        GraspForceController(hand, kp=np.ones(3))


def test_targets_without_forces_or_normals_are_refused(hand):
    with pytest.raises(ControlInputError, match="forces and normals"):
        GraspForceController(hand, {"mu": 0.7})


def test_per_joint_values_are_stored_as_tuples_so_params_compare_and_hash():
    a = ControllerParams(kp=np.full(3, 0.5), posture=np.array([0.1, 0.2, 0.3]), joint_damping=[0.0, 0.1, 0.0])
    b = ControllerParams(kp=(0.5, 0.5, 0.5), posture=[0.1, 0.2, 0.3], joint_damping=(0.0, 0.1, 0.0))
    assert a == b and hash(a) == hash(b)
    assert a.kp == (0.5, 0.5, 0.5) and a.posture == (0.1, 0.2, 0.3)
    assert a != b.replace(kd=0.02)
    with pytest.raises(ControlInputError, match="posture"):
        ControllerParams(posture=np.zeros((2, 2)))


def test_array_posture_and_gains_reach_the_controller(hand):
    q = hand.posture("open")
    ctrl = GraspForceController(hand, posture=q, kp=np.linspace(0.1, 0.4, hand.n_joints))
    np.testing.assert_array_equal(ctrl.posture, np.clip(q, hand.lower, hand.upper))
    np.testing.assert_array_equal(ctrl.kp, np.linspace(0.1, 0.4, hand.n_joints))
    assert isinstance(ctrl.params.posture, tuple)


def test_targets_like_object_sets_the_initial_targets(hand):
    from types import SimpleNamespace

    q = hand.posture("pre_grasp")
    tips = hand.fingertip_positions(q)
    n = tips.mean(axis=0) + np.array([0.02, 0.0, 0.0]) - tips
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    active = np.array([True, True, False, True])
    targets = SimpleNamespace(forces=0.3 * n, normals=n, points=tips, active=active)
    ctrl = GraspForceController(hand, targets, ramp_time=0.0, kp=0.0, kd=0.0)
    np.testing.assert_array_equal(ctrl.active, active)
    np.testing.assert_array_equal(ctrl.target_points, tips)
    np.testing.assert_allclose(ctrl.normals, n, atol=1e-15)
    ctrl.step(q, np.zeros(hand.n_joints), 0.0)
    np.testing.assert_allclose(ctrl.last.forces[active], 0.3 * n[active] / (1 + 1e-6), rtol=1e-9)
    np.testing.assert_array_equal(ctrl.last.forces[2], 0.0)
