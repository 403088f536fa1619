"""Generator settings and families (pbd.synth.settings): defaults unchanged, ranges honoured, disjoint families."""

from __future__ import annotations

import numpy as np
import pytest

from pbd.errors import ConfigError
from pbd.synth import TASKS
from pbd.synth.glove_tasks import other_glove
from pbd.synth.sensor_model import neighbour_matrix, session_artefacts
from pbd.synth.settings import FAMILIES, DemoSettings, annotate_bounds, ramp, resolve_settings


def test_default_settings_leave_the_demonstrator_unchanged() -> None:
    a = TASKS["screw"](seed=3, duration_scale=0.3)
    b = TASKS["screw"](seed=3, duration_scale=0.3, settings=DemoSettings())
    np.testing.assert_array_equal(a.readings, b.readings)
    np.testing.assert_array_equal(a.labels, b.labels)
    assert "generator_settings" not in a.meta and a.rate == 33.0


@pytest.mark.parametrize("shape", ["smoothstep", "linear", "s-curve", "overshoot"])
def test_ramps_go_from_zero_to_one_monotonically(shape: str) -> None:
    u = np.linspace(-0.2, 1.2, 141)
    r = ramp(u, shape)
    assert r[0] == 0.0 and r[-1] == 1.0
    assert abs(ramp(np.array([0.0]), shape)[0]) < 1e-12 and abs(ramp(np.array([1.0]), shape)[0] - 1.0) < 1e-12
    assert np.all(np.diff(r) >= -1e-12)
    # symmetric shapes pass 0.5 at the middle; linear is the identity
    assert abs(ramp(np.array([0.5]), shape)[0] - 0.5) < 1e-12
    if shape == "linear":
        np.testing.assert_allclose(ramp(np.array([0.3]), shape), [0.3])


def test_families_have_disjoint_numeric_ranges() -> None:
    tune, held = FAMILIES["tune"], FAMILIES["heldout"]
    for name in ("prism_rate", "glove_rate", "transition", "hold_drift", "tremor_scale", "gain_spread", "zero_drift"):
        a, b = getattr(tune, name), getattr(held, name)
        assert a[1] <= b[0] or b[1] <= a[0], name
    assert not set(tune.ramp_shapes) & set(held.ramp_shapes)
    for seed in range(30):
        s = held.draw(seed)
        assert 60.0 <= s.rate <= 500.0 and 0.5 <= s.transition[0] <= s.transition[1] <= 1.0
        g = held.draw(seed, device="glove")
        assert 50.0 <= g.rate <= 200.0
        t = tune.draw(seed)
        assert 20.0 <= t.rate <= 60.0 and 0.1 <= t.transition[0] <= t.transition[1] <= 0.5


@pytest.mark.parametrize("family", ["tune", "heldout"])
def test_drawn_screw_log_honours_rate_and_transition_durations(family: str) -> None:
    log = TASKS["screw"](seed=7, family=family)
    s = FAMILIES[family].draw(7)
    assert log.rate == pytest.approx(s.rate)
    assert log.meta["generator_settings"]["family"] == family
    lo, hi = s.transition
    for step in log.meta["steps"]:
        if step["label"] in ("approach", "release"):
            n = step["last_frame"] - step["first_frame"] + 1
            assert lo - 1.5 / log.rate <= n / log.rate <= hi + 1.5 / log.rate
    # same seed and family: identical log
    again = TASKS["screw"](seed=7, family=family)
    np.testing.assert_array_equal(log.readings, again.readings)


def test_rate_option_changes_frames_not_durations() -> None:
    a = TASKS["writing"](seed=2, duration_scale=0.4)
    b = TASKS["writing"](seed=2, duration_scale=0.4, rate=330.0)
    assert b.rate == 330.0
    assert b.n_frames == pytest.approx(10 * a.n_frames, rel=0.01)
    assert b.duration == pytest.approx(a.duration, abs=0.05)


def test_annotator_moves_boundaries_by_the_drawn_jitter() -> None:
    rng = np.random.default_rng(0)
    bounds = np.arange(0, 100_001, 1000)
    s = DemoSettings(label_jitter=0.1, label_bias=0.05)
    got = annotate_bounds(bounds, s, 1000.0, rng)
    shift = (got - bounds)[1:-1] / 1000.0
    assert got[0] == 0 and got[-1] == bounds[-1] and np.all(np.diff(got) >= 1)
    assert abs(np.mean(shift) - 0.05) < 0.03 and abs(np.std(shift) - 0.1) < 0.03
    np.testing.assert_array_equal(annotate_bounds(bounds, DemoSettings(), 1000.0, rng), bounds)


def test_session_artefacts_closed_forms() -> None:
    pos = np.array([[0.0, 0, 0], [0.01, 0, 0], [0.02, 0, 0], [0.0, 0, 0.5]])
    nrm = np.array([[1.0, 0, 0], [1.0, 0, 0], [1.0, 0, 0], [0.0, 1, 0]])
    adj = neighbour_matrix(pos, nrm)
    np.testing.assert_array_equal(adj, [[0, 1, 0, 0], [1, 0, 1, 0], [0, 1, 0, 0], [0, 0, 0, 0]])
    F = np.zeros((5, 4))
    F[:, 1] = 10.0
    out = session_artefacts(F, pos, nrm, gain_spread=0.0, zero_drift=0.0, cross_talk=0.05, rng=np.random.default_rng(1))
    np.testing.assert_allclose(out[0], [0.5, 10.0, 0.5, 0.0])
    drift = session_artefacts(
        np.zeros((500, 4)), pos, nrm, gain_spread=0.0, zero_drift=0.2, cross_talk=0.0, rng=np.random.default_rng(2)
    )
    peak = np.max(np.abs(drift), axis=0)
    assert np.all(peak <= 0.2 + 1e-12) and np.all(peak >= 0.06 - 1e-12) and np.all(drift[0] == 0)


def test_other_glove_is_a_fixed_other_layout() -> None:
    a, cols = other_glove(1)
    b, _ = other_glove(1)
    c, _ = other_glove(2)
    assert a.names == b.names and (a.names != c.names or a.n_sensors != c.n_sensors)
    assert len(a.region_names) == 15 and a.region_names[0] == "zone00"
    assert 0.4 * 360 - 15 <= a.n_sensors < 360 and len(set(cols.tolist())) == cols.size
    log = TASKS["mug-displacement"](seed=1, family="heldout")
    assert log.layout.names == a.names and 50.0 <= log.rate <= 200.0
    assert np.all(log.readings >= 0) and np.all(log.readings <= 255)


def test_bad_settings_are_refused() -> None:
    with pytest.raises(ConfigError, match="rate"):
        DemoSettings(rate=0.0)
    with pytest.raises(ConfigError, match="ramp_shapes"):
        DemoSettings(ramp_shapes=("square",))
    with pytest.raises(ConfigError, match="family"):
        resolve_settings(0, None, "nope", None, device="prism")
    with pytest.raises(ConfigError, match="glove_layout"):
        DemoSettings(glove_layout="other0")
