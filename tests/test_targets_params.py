"""TargetParams / GloveTargetParams: one default per option, ConfigErrors naming the field."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pbd.errors import ConfigError, ModelFormatError
from pbd.primitives import PrimitiveSequence, check_targets_document
from pbd.targets import ForceTargets
from pbd.targets.glove import GLOVE_TIMING, glove_params, glove_timing
from pbd.targets.params import GLOVE_PREGRASP_OFFSET, GloveTargetParams, TargetParams


def test_defaults_and_record() -> None:
    p = TargetParams()
    assert (p.mu, p.wrench, p.fixture, p.friction_margin, p.f_min, p.f_max) == (
        0.8,
        "weight",
        "hinge",
        0.8,
        1.0,
        math.inf,
    )
    assert p.free_components == (0, 1, 2, 3, 4)
    rec = p.record(torque_aware=False, tactile_force_scale=None)
    assert "mu" not in rec and rec["f_max"] is None and rec["torque_aware"] is False
    assert list(rec)[-3:] == ["tactile_force_scale", "seed", "solver"]
    assert rec["fit_to_hand"] == 0.8 and rec["tactile_force_scale"] is None
    w = TargetParams(wrench=np.arange(6.0))
    assert w.wrench == (0.0, 1.0, 2.0, 3.0, 4.0, 5.0)
    assert w.record(torque_aware=True, tactile_force_scale=0.5)["wrench"] == [0.0, 1.0, 2.0, 3.0, 4.0, 5.0]


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"friction_margin": 1.5}, r"TargetParams\.friction_margin must be > 0 and <= 1, got 1\.5"),
        ({"friction_margin": 0.0}, r"TargetParams\.friction_margin must be > 0"),
        ({"mu": -1.0}, r"TargetParams\.mu must be > 0"),
        ({"mu": math.nan}, r"TargetParams\.mu must be > 0"),
        ({"facets": 2}, r"TargetParams\.facets must be >= 3"),
        ({"f_min": 5.0, "f_max": 2.0}, r"f_min \(5 N\) must be below f_max \(2 N\)"),
        ({"n_starts": 0}, r"TargetParams\.n_starts must be >= 1"),
        ({"max_steps": 1.5}, r"TargetParams\.max_steps must be a whole number"),
        ({"torque_share": 1.2}, r"TargetParams\.torque_share must be > 0 and <= 1"),
        ({"min_active": 0}, r"TargetParams\.min_active must be >= 1"),
        ({"select": "yes"}, r"TargetParams\.select must be true or false"),
        ({"fixture": "glued"}, r"unknown fixture 'glued'; valid: free, hinge, fixed"),
        ({"match": "svd"}, r"unknown match 'svd'; valid: moments, singular_values"),
        ({"wrench": [1, 2]}, r"TargetParams\.wrench must be 6 finite numbers"),
        ({"wrench": "heavy"}, r"TargetParams\.wrench must be 'weight', 'zero' or 6 numbers"),
        ({"solver": ""}, r"TargetParams\.solver must be a QP solver name"),
    ],
)
def test_bad_values_are_config_errors_naming_the_field(changes, message) -> None:
    with pytest.raises(ConfigError, match=message):
        TargetParams(**changes)


def test_bounds_are_accepted() -> None:
    p = TargetParams(friction_margin=1.0, f_min=0.0, max_steps=0, torque_share=None, fit_to_hand=1.0, min_active=None)
    assert p.friction_margin == 1.0 and p.torque_share is None


def test_mapping_and_unknown_keys() -> None:
    p = TargetParams.from_mapping({"mu": 0.5, "select": False}, where="spec")
    assert p.mu == 0.5 and p.select is False and p.n_starts == 12
    with pytest.raises(ConfigError, match=r"spec: unknown target parameter 'kp'; valid: mu, wrench"):
        TargetParams.from_mapping({"kp": 1.0}, where="spec")
    with pytest.raises(ConfigError, match="unknown target parameter 'nstarts'"):
        p.replace(nstarts=3)


def test_make_targets_refuses_a_bad_option_before_any_work() -> None:
    from pbd.targets import make_targets

    seq = PrimitiveSequence([], [])
    with pytest.raises(ConfigError, match="friction_margin"):
        make_targets(seq, "no-such-robot", friction_margin=1.5)
    with pytest.raises(ConfigError, match="unknown target parameter 'colour'"):
        make_targets(seq, "no-such-robot", params={"colour": "red"})


def test_glove_params_defaults_and_overrides() -> None:
    g = GloveTargetParams()
    assert (g.wrench, g.fit_to_hand, g.torque_share, g.force_scale) == ("zero", None, 0.5, "auto")
    assert g.pregrasp_offset == GLOVE_PREGRASP_OFFSET == GLOVE_TIMING["pregrasp_offset"]
    assert GloveTargetParams.from_target_params({"mu": 0.6}).mu == 0.6
    # a plain TargetParams brings only what it sets differently from its (prism) defaults
    assert GloveTargetParams.from_target_params(TargetParams(select=False)).wrench == "zero"
    assert glove_params(None) == {} and glove_params({"mu": 0.6}) == {"mu": 0.6}
    with pytest.raises(ConfigError, match=r"GloveTargetParams\.force_scale must be > 0"):
        GloveTargetParams(force_scale=-1.0)
    with pytest.raises(ConfigError, match="unknown target parameter 'scale'"):
        glove_params({"scale": 1.0})
    assert glove_timing() == {"pregrasp_offset": 0.008, "contact": 0.15, "ramp": 0.20}


def test_sequence_checks_the_envelope_of_embedded_targets_the_targets_the_rest() -> None:
    doc = {"schema": "pbd.targets/1", "robot": "r", "object": "o", "mu": 0.8, "primitives": [{"primitive": 1}]}
    check_targets_document(doc)  # the envelope is right
    for bad, message in (
        ("x", "expected a JSON object"),
        ({**doc, "schema": "x"}, "schema 'x' is not"),
        ({**doc, "extra": 1}, "unknown key 'extra'; valid: lam, mu"),
        ({**doc, "primitives": []}, "'primitives' is empty"),
        ({**doc, "primitives": [3]}, r"primitives\[0\]: expected an object with key 'primitive'"),
    ):
        with pytest.raises(ModelFormatError, match=message):
            check_targets_document(bad, "seq.json: targets")
    seq = PrimitiveSequence([], [])
    seq.targets = doc
    with pytest.raises(ModelFormatError, match=r"primitive sequence: targets: primitives\[0\]: 'fingertips'"):
        ForceTargets.from_sequence(seq)
