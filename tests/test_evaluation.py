"""Evaluation metrics on execution logs built by hand (known errors, closed forms, invariances)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from pbd.evaluation import (
    REPORT_SCHEMA,
    cfi_fidelity,
    cfi_relative_error,
    compress_runs,
    evaluate,
    fingertip_cfi,
    force_tracking,
    grasp_health,
    load_report,
    roundtrip,
    window_stats,
    write_report,
)
from pbd.evaluation.cfi_fidelity import quat_to_matrix
from pbd.features import contact_force_index
from pbd.logs import DemoLog
from pbd.primitives import Primitive, PrimitiveSequence, Segment
from pbd.sensing import matsuo_prism

DT = 0.001
RATE = 33.0


def _quat_z(angle: float) -> np.ndarray:
    return np.array([math.cos(angle / 2), 0.0, 0.0, math.sin(angle / 2)])


def make_exec_log(
    *,
    duration: float = 3.0,
    error: float = 0.05,
    force: float = 5.0,
    lost_at: float | None = None,
    rotate: float = 0.0,
    saturate_steps: int = 0,
) -> DemoLog:
    """An execution log: noncontact [0, 1), contact primitive 1 [1, 2) (ramp 1.0-1.2, hold 1.2-2.0),
    noncontact [2, 3). Two fingertips press faces 0 and 3 with ``force`` [N]; fingertip 0's measured
    force is off by ``error`` [N] along its normal throughout the hold."""
    layout = matsuo_prism()
    n_steps = round(duration / DT)
    t = np.arange(n_steps) * DT
    m, n = 2, 3
    hold = (t >= 1.2) & (t < 2.0)
    ramp = (t >= 1.0) & (t < 1.2)
    s = np.clip((t - 1.0) / 0.2, 0.0, 1.0)
    mag = np.where(ramp | hold, force * s, 0.0)
    normals = np.array([[-1.0, 0.0, 0.0], [1.0, 0.0, 0.0]])  # inward on faces 0 and 3
    f_cmd = mag[:, None, None] * normals[None]
    f_meas = f_cmd.copy()
    f_meas[hold, 0, :] += error * normals[0]
    active = np.repeat((ramp | hold)[:, None], m, axis=1)
    touching = active.copy()
    if lost_at is not None:
        lost = (t >= lost_at) & (t < lost_at + 0.05)
        touching[lost, 1] = False
    apothem = layout.object["apothem"]
    pts_obj = np.array([[apothem, 0.0, 0.0], [-apothem, 0.0, 0.0]])
    ang = rotate * np.clip((t - 1.2) / 0.8, 0.0, 1.0)
    quat = np.array([_quat_z(a) for a in ang])
    rot = quat_to_matrix(quat)
    pose = np.zeros((n_steps, 7))
    pose[:, 3:] = quat
    points = np.einsum("tij,mj->tmi", rot, pts_obj)
    tau = np.zeros((n_steps, n))
    tau[:saturate_steps, 0] = 0.7
    frames = np.arange(math.floor(duration * RATE) + 1) / RATE
    frames = frames[frames < duration]
    readings = np.zeros((frames.size, layout.n_sensors))
    idx = np.minimum(np.round(frames / DT).astype(int), n_steps - 1)
    readings[:, layout.index("f0p4")] = np.linalg.norm(f_meas[idx, 0], axis=1)
    readings[:, layout.index("f3p4")] = np.linalg.norm(f_meas[idx, 1], axis=1)
    phases = [
        {"kind": "open", "start": 0.0, "end": 1.0, "primitive": -1},
        {"kind": "ramp", "start": 1.0, "end": 1.2, "primitive": 1},
        {"kind": "hold", "start": 1.2, "end": 2.0, "primitive": 1},
        {"kind": "ramp", "start": 2.0, "end": 2.1, "primitive": 0},
        {"kind": "open", "start": 2.1, "end": duration, "primitive": 0},
    ]
    prim = np.where((t >= 1.0) & (t < 2.0), 1, 0)
    channels = {
        "q": np.zeros((n_steps, n)),
        "tau": tau,
        "force_cmd": f_cmd,
        "force_meas": f_meas,
        "force_target": f_cmd,
        "contact_points": np.where(touching[..., None], points, np.nan),
        "contact_mask": touching,
        "force_active": active,
        "object_pose": pose,
        "primitive": prim,
        "phase": np.zeros(n_steps, np.int8),
        "qp_status": np.zeros(n_steps, np.int8),
        "fallback": np.zeros(n_steps, bool),
    }
    meta = {
        "device": "test",
        "task": "test",
        "subject": "robot:test",
        "source": "test",
        "rate": RATE,
        "robot": "test",
        "fixture": "hinge",
        "fingertips": ["tipA", "tipB"],
        "joint_names": ["j0", "j1", "j2"],
        "torque_limit": [0.7, 0.7, 0.7],
        "qp_status_codes": {"optimal": 0},
        "schedule": {"phases": phases, "time_scale": 1.0, "demo_start": 0.0},
        "wall_time_s": 1.0,
        "sim_time_s": duration,
        "realtime_factor": duration,
        "interrupted": False,
    }
    return DemoLog(
        time=frames,
        readings=readings,
        layout=layout,
        meta=meta,
        channels=channels,
        channel_time={k: t for k in channels},
    ).validate()


def make_sequence(layout, cfi_human=None) -> PrimitiveSequence:
    p = 1.0 / RATE
    return PrimitiveSequence(
        primitives=[Primitive(0, "noncontact"), Primitive(1, "contact", cfi_mean=cfi_human)],
        segments=[Segment(0, 0.0, 1.0 - p / 2), Segment(1, 1.0 + p / 2, 2.0 - p / 2), Segment(0, 2.0 + p / 2, 2.97)],
        rate=RATE,
        layout=layout,
    )


class FakeTargets:
    def __init__(self, cfi_target):
        self._cfi = np.asarray(cfi_target, dtype=float)

    def for_primitive(self, pid):
        class _P:
            cfi_target = self._cfi if pid == 1 else np.zeros(6)
            cfi_achieved = cfi_target

        return _P()


class LabelModel:
    """predict_log by thresholding the total pad force (a stand-in for a fitted segmenter)."""

    def predict_log(self, log):
        return (log.readings.sum(axis=1) > 1.0).astype(int)


# ------------------------------------------------------------------------------------------- tracking
def test_window_stats_closed_form():
    err = np.array([3.0, 4.0])
    mag = np.array([10.0, 10.0])
    s = window_stats(err, mag)
    assert s["rms_abs"] == pytest.approx(math.sqrt(12.5))
    assert s["max_abs"] == 4.0
    assert s["rms_rel"] == pytest.approx(math.sqrt(12.5) / 10.0)
    assert s["max_rel"] == pytest.approx(0.4)


def test_force_tracking_known_error():
    log = make_exec_log(error=0.05, force=5.0)
    tr = force_tracking(log, settle_window=0.25)
    steady = tr["steady"]["1"]["fingertips"]
    assert steady["tipA"]["rms_abs"] == pytest.approx(0.05, rel=1e-9)
    assert steady["tipA"]["rms_rel"] == pytest.approx(0.01, rel=1e-9)
    assert steady["tipB"]["rms_abs"] == pytest.approx(0.0, abs=1e-12)
    assert tr["force_rms_rel_steady"] == pytest.approx(0.01, rel=1e-9)
    # steady window = hold less 0.25 s: 1.45-2.0 s -> 550 samples
    assert steady["tipA"]["n_samples"] == 550
    (tran,) = tr["transitions"]
    assert tran["hold_start"] == 1.2
    # the 1 % error is inside the 5 % band from the start of the hold
    assert tran["settling_time_s"] == pytest.approx(0.0, abs=1e-12)


def test_settling_time_of_a_decaying_error():
    log = make_exec_log(error=0.0, force=5.0)
    t = log.channel_times("force_cmd")
    decay = np.where((t >= 1.2) & (t < 2.0), 1.0 * np.exp(-(t - 1.2) / 0.05), 0.0)
    log.channels["force_meas"][:, 0, 0] += decay
    tr = force_tracking(log, settle_window=0.25, band=0.05, min_force=0.05)
    # |e| = exp(-τ/0.05) <= 0.05·5 + 0.05 = 0.3  <=>  τ >= 0.05 ln(1/0.3)
    expected = 0.05 * math.log(1 / 0.3)
    assert tr["transitions"][0]["settling_time_s"] == pytest.approx(expected, abs=1.5e-3)


# ------------------------------------------------------------------------------------------- CFI
def test_fingertip_cfi_is_invariant_to_the_object_pose():
    layout = matsuo_prism()
    rng = np.random.default_rng(0)
    f_obj = rng.normal(size=(3, 3))
    p_obj = layout.positions[[2, 25, 47]]
    expected = contact_force_index(f_obj, p_obj, torque_origin=layout.torque_origin, radius=layout.radius)
    quat = rng.normal(size=4)
    quat /= np.linalg.norm(quat)
    rot = quat_to_matrix(quat)
    pos = np.array([0.1, -0.2, 0.3])
    pose = np.concatenate([pos, quat])[None]
    got = fingertip_cfi((f_obj @ rot.T)[None], (p_obj @ rot.T + pos)[None], pose, layout)
    np.testing.assert_allclose(got[0], expected, rtol=1e-10, atol=1e-12)


def test_quat_to_matrix_is_a_rotation():
    q = np.array([0.3, -0.5, 0.7, 0.1])
    r = quat_to_matrix(q / np.linalg.norm(q))
    np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(r) == pytest.approx(1.0)
    np.testing.assert_allclose(quat_to_matrix(_quat_z(math.pi / 2)) @ [1, 0, 0], [0, 1, 0], atol=1e-12)


def test_cfi_fidelity_against_target_and_human():
    log = make_exec_log(error=0.0, force=5.0)
    layout = log.layout
    apothem = layout.object["apothem"]
    # a third, zero-force contact: the CFI of fewer than 3 contacts is that of the padded set
    forces = np.array([[-5.0, 0, 0], [5.0, 0, 0], [0.0, 0.0, 0.0]])
    pts = np.array([[apothem, 0, 0], [-apothem, 0, 0], [0.0, 0.0, 0.0]])
    exact = contact_force_index(forces, pts, torque_origin=layout.torque_origin, radius=layout.radius)
    human = exact * 1.1
    seq = make_sequence(layout, cfi_human=human)
    res = cfi_fidelity(log, seq, FakeTargets(exact), settle_window=0.25)
    e = res["per_primitive"]["1"]
    np.testing.assert_allclose(e["cfi_fingertips"], exact, rtol=1e-9, atol=1e-9)
    assert e["rel_error_fingertips_vs_target"] == pytest.approx(0.0, abs=1e-9)
    assert e["rel_error_fingertips_vs_human"] == pytest.approx(cfi_relative_error(exact, human))
    assert cfi_relative_error(exact, human) == pytest.approx(1 / 11)
    # the pads (normal forces on two pads at z = pad 4 height) see the same two antipodal forces
    pad_pts = np.vstack([layout.positions[[layout.index("f0p4"), layout.index("f3p4")]], np.zeros(3)])
    pad_cfi = contact_force_index(forces, pad_pts, torque_origin=layout.torque_origin, radius=layout.radius)
    np.testing.assert_allclose(e["cfi_pads"], pad_cfi, rtol=1e-9, atol=1e-9)
    assert res["cfi_rel_error_max"] == pytest.approx(0.0, abs=1e-9)


# ------------------------------------------------------------------------------------------- grasp health
def test_grasp_health_counts():
    log = make_exec_log(lost_at=1.5, rotate=0.1, saturate_steps=7)
    g = grasp_health(log, settle_window=0.25)
    assert g["lost_contact_samples"] == 50
    assert g["lost_contact_events"] == 1
    assert g["torque_saturation_steps"] == 7
    assert g["torque_saturation_per_joint"] == {"j0": 7}
    assert g["nonfinite_torques"] == 0
    assert g["fallbacks"] == 0
    assert g["qp_status_counts"] == {"optimal": log.channels["tau"].shape[0]}
    # the object turns 0.1 rad over the hold (1.2-2.0 s); the steady window starts at 1.45 s
    assert g["object_rotation_rad"] == pytest.approx(0.1 * (2.0 - DT - 1.45) / 0.8, rel=1e-6)
    assert g["object_rotation_total_rad"] == pytest.approx(0.1, rel=1e-9)
    # contact points are fixed on the object: no slip
    assert g["slip_m"] == pytest.approx(0.0, abs=1e-12)


def test_grasp_health_counts_nonfinite_torques():
    log = make_exec_log()
    log.channels["tau"][10:13, 1] = np.nan
    assert grasp_health(log)["nonfinite_torques"] == 3


# ------------------------------------------------------------------------------------------- round trip
def test_compress_runs():
    assert compress_runs([0, 0, 1, 1, 0, 2, 2]) == [0, 1, 0, 2]
    assert compress_runs([]) == []


def test_roundtrip_agreement_and_order():
    log = make_exec_log()
    seq = make_sequence(log.layout)
    rt = roundtrip(log, seq, LabelModel())
    # the pads carry force from the ramp's first frame after 1.0 s to the end of the hold
    pred = np.array(rt["predicted"])
    ref = np.array(rt["reference"])
    assert rt["agreement"] == pytest.approx(np.mean(pred == ref))
    assert rt["agreement"] > 0.95
    assert rt["same_order"] is True
    assert rt["order_demo"] == [0, 1, 0]

    # a model that never sees contact: agreement = share of noncontact frames, order differs
    class Never:
        def predict_log(self, lg):
            return np.zeros(lg.n_frames, dtype=int)

    rt0 = roundtrip(log, seq, Never())
    assert rt0["agreement"] == pytest.approx(np.mean(ref == 0))
    assert rt0["same_order"] is False


def test_roundtrip_uses_the_time_scale():
    log = make_exec_log()
    log.meta["schedule"]["time_scale"] = 2.0
    seq = make_sequence(log.layout)
    rt = roundtrip(log, seq, LabelModel())
    np.testing.assert_allclose(rt["demo_time"], log.time / 2.0)


# ------------------------------------------------------------------------------------------- report
def test_report_files_and_schema(tmp_path):
    log = make_exec_log(error=0.05, force=5.0)
    seq = make_sequence(log.layout, cfi_human=np.ones(6))
    report = evaluate(log, seq, model=LabelModel(), targets=FakeTargets(np.ones(6)), inputs={"demo": "x.h5"})
    written = write_report(report, tmp_path / "rep", exec_log=log)
    d = load_report(written["report_json"])
    assert d["schema"] == REPORT_SCHEMA
    s = d["summary"]
    for key in (
        "force_rms_rel_steady",
        "cfi_rel_error_max",
        "roundtrip_agreement",
        "same_order",
        "fallbacks",
        "nonfinite_torques",
        "wall_time_s",
        "realtime_factor",
    ):
        assert key in s
    assert s["force_rms_rel_steady"] == pytest.approx(0.01)
    assert d["checks"]["force_rms_rel_steady"] is True
    assert d["checks"]["cfi_rel_error_max"] is False  # the fake target is not what the robot did
    assert d["passed"] is False
    for name in ("force_tracking.png", "cfi.png", "segmentation.png", "report.md"):
        assert (tmp_path / "rep" / name).stat().st_size > 0
    md = (tmp_path / "rep" / "report.md").read_text()
    assert "force_tracking.png" in md and "FAIL" in md
    # refuses to overwrite
    from pbd.errors import OutputExistsError

    with pytest.raises(OutputExistsError):
        write_report(evaluate(log, seq, model=LabelModel()), tmp_path / "rep", exec_log=log)


def test_report_writes_nan_as_null(tmp_path):
    log = make_exec_log()
    seq = make_sequence(log.layout)
    report = evaluate(log, seq, model=None)  # no model: no round trip
    write_report(report, tmp_path, exec_log=log, figures=False)
    d = json.loads((tmp_path / "report.json").read_text())
    assert d["summary"]["roundtrip_agreement"] is None
    assert d["roundtrip"] is None
    assert d["checks"]["roundtrip_agreement"] is False


# ------------------------------------------------------------------------------------------- three pairs
@pytest.mark.parametrize(("sag", "error", "force"), [(0.04, 0.05, 5.0), (0.0, 0.2, 12.0), (0.1, 0.0, 0.7)])
def test_three_pairs_closed_form(sag, error, force):
    """Commanded = (1 - sag) x target on tip 0 during the hold; measured = commanded + error along the
    normal. Then commanded vs target = sag, measured vs commanded = error / ((1 - sag) force) and
    measured vs target = |sag force - error| / force (all along one axis)."""
    log = make_exec_log(error=0.0, force=force)
    t = log.channel_times("force_cmd")
    hold = (t >= 1.2) & (t < 2.0)
    f_tgt = log.channels["force_cmd"].copy()
    f_cmd = f_tgt.copy()
    f_cmd[hold, 0] *= 1.0 - sag
    n0 = np.array([-1.0, 0.0, 0.0])
    f_meas = f_cmd.copy()
    f_meas[hold, 0] += error * n0
    log.channels.update(force_target=f_tgt, force_cmd=f_cmd, force_meas=f_meas)
    tr = force_tracking(log, settle_window=0.25)
    assert tr["force_rms_rel_cmd_target"] == pytest.approx(sag, abs=1e-12)
    assert tr["force_rms_rel_steady"] == pytest.approx(error / ((1 - sag) * force), abs=1e-12)
    # measured = (1 - sag) f + error (same direction): |f - measured| = sag f - error
    assert tr["force_rms_rel_target"] == pytest.approx(abs(sag * force - error) / force, abs=1e-12)
    mvt = tr["pairs"]["measured_vs_target"]["steady"]["1"]["contacts"]
    assert mvt["tipB"]["rms_abs"] == pytest.approx(0.0, abs=1e-12)
    assert mvt["tipA"]["ref_rms"] == pytest.approx(force)
    if sag > 0 or error > 0:
        assert tr["pairs"]["measured_vs_target"]["worst_at"] == {"primitive": "1", "contact": "tipA"}


def test_pass_fail_uses_measured_vs_target():
    """The controller tracks its command exactly, the command sags 4 % below the target: FAIL on
    force_rms_rel_target although measured vs commanded is 0."""
    log = make_exec_log(error=0.0, force=5.0)
    t = log.channel_times("force_cmd")
    hold = (t >= 1.2) & (t < 2.0)
    log.channels["force_cmd"] = log.channels["force_cmd"].copy()
    log.channels["force_cmd"][hold, 1] *= 0.96
    log.channels["force_meas"] = log.channels["force_cmd"].copy()
    seq = make_sequence(log.layout, cfi_human=np.ones(6))
    report = evaluate(log, seq, model=LabelModel(), targets=FakeTargets(np.ones(6)))
    s = report["summary"]
    assert s["force_rms_rel_target"] == pytest.approx(0.04, abs=1e-12)
    assert s["force_rms_rel_cmd_target"] == pytest.approx(0.04, abs=1e-12)
    assert s["force_rms_rel_steady"] == pytest.approx(0.0, abs=1e-12)
    assert s["force_worst_contact"] == "tipB" and s["force_worst_primitive"] == "1"
    assert report["checks"]["force_rms_rel_target"] is False
    assert report["checks"]["force_rms_rel_steady"] is True
    md = __import__("pbd.evaluation", fromlist=["render_markdown"]).render_markdown(report, {})
    assert "measured vs target" in md and "commanded vs target" in md and "measured vs commanded" in md
    assert "| 1 | tipB | 5 | 4.00 % (0.2 N) | 4.00 % (0.2 N) | 0.00 % (0 N) |" in md


def test_contacts_are_named_by_finger():
    from pbd.evaluation import contact_names

    log = make_exec_log()
    assert contact_names(log, 2) == ["tipA", "tipB"]  # unknown robot: the link names
    log.meta["fingers"] = ["thumb", "index"]
    assert force_tracking(log)["contacts"] == ["thumb", "index"]
    assert set(force_tracking(log)["steady"]["1"]["contacts"]) == {"thumb", "index"}
    # a log without "fingers" from a known robot: the config's fingers in the log's tip order
    del log.meta["fingers"]
    log.meta["robot"] = "allegro_right"
    log.meta["fingertips"] = ["link_15.0_tip", "link_3.0_tip"]
    assert contact_names(log, 2) == ["thumb", "index"]


def test_old_reports_still_load(tmp_path):
    path = tmp_path / "old.json"
    path.write_text(json.dumps({"schema": "pbd.report/1", "summary": {"force_rms_rel_steady": 0.01}}))
    assert load_report(path)["summary"]["force_rms_rel_steady"] == 0.01
    path.write_text(json.dumps({"schema": "pbd.report/9"}))
    from pbd.errors import PbdError

    with pytest.raises(PbdError, match=r"field 'schema' is 'pbd.report/9'; readable report versions"):
        load_report(path)


def test_markdown_of_a_version_1_report():
    from pbd.evaluation import render_markdown

    log = make_exec_log(error=0.05, force=5.0)
    seq = make_sequence(log.layout, cfi_human=np.ones(6))
    report = evaluate(log, seq, model=LabelModel(), targets=FakeTargets(np.ones(6)))
    for key in ("force_rms_rel_target", "force_rms_abs_target", "force_rms_rel_cmd_target", "object_creep_speed_m_s"):
        report["summary"].pop(key)
    report["tracking"].pop("pairs")
    report.pop("creep")
    report["thresholds"].pop("force_rms_rel_target")
    report["checks"].pop("force_rms_rel_target")
    md = render_markdown(report, {})
    assert "measured vs commanded" in md and "| 1 | tipA |" in md


# ------------------------------------------------------------------------------------------- creep
@pytest.mark.parametrize(
    ("v", "w"), [((0.001, -0.002, 0.0005), 0.05), ((0.0, 0.0, 0.0), 0.0), ((0.0, 0.0, 1e-5), -0.3)]
)
def test_object_creep_of_a_constant_motion(v, w):
    """The object translates at v [m/s] and turns at w [rad/s] about a tilted axis during the hold."""
    from pbd.evaluation import object_creep

    log = make_exec_log()
    t = log.channel_times("object_pose")
    dt_hold = np.clip(t - 1.2, 0.0, None)
    axis = np.array([1.0, 2.0, -2.0]) / 3.0
    pose = log.channels["object_pose"].copy()
    pose[:, :3] = np.array([0.1, 0.2, 0.3]) + dt_hold[:, None] * np.asarray(v)
    ang = w * dt_hold
    pose[:, 3] = np.cos(ang / 2)
    pose[:, 4:] = np.sin(ang / 2)[:, None] * axis
    log.channels["object_pose"] = pose
    cr = object_creep(log, settle_window=0.25)
    (h,) = cr["per_hold"]
    assert h["speed_m_s"] == pytest.approx(np.linalg.norm(v), rel=1e-9, abs=1e-12)
    assert h["rate_rad_s"] == pytest.approx(abs(w), rel=1e-9, abs=1e-12)
    assert cr["speed_m_s"] == h["speed_m_s"] and cr["rate_rad_s"] == h["rate_rad_s"]


def test_object_creep_ignores_noise_and_a_settling_wobble():
    """A least-squares slope: zero-mean noise and a decaying wobble at the hold's start hardly count."""
    from pbd.evaluation import object_creep

    log = make_exec_log()
    t = log.channel_times("object_pose")
    rng = np.random.default_rng(3)
    pose = log.channels["object_pose"].copy()
    pose[:, 0] = 2e-4 * rng.standard_normal(t.size) + 1e-3 * np.exp(-np.clip(t - 1.2, 0, None) / 0.02) * (t >= 1.2)
    log.channels["object_pose"] = pose
    cr = object_creep(log, settle_window=0.25)
    # 550 samples of 0.2 mm noise over 0.55 s: slope standard error ~ 0.2 mm / (0.55 s sqrt(550/12)) ~ 0.05 mm/s
    assert cr["speed_m_s"] < 2.5e-4


# ------------------------------------------------------------------------------------------- figures
@pytest.mark.parametrize("n", [1, 2, 5, 8, 13])
def test_cfi_figure_is_a_grid_for_any_number_of_primitives(tmp_path, n):
    """8 primitives made a 3289 x 374 px strip: the grid keeps at most 4 panels per row."""
    import matplotlib.image as mpimg

    from pbd.evaluation import plots

    rng = np.random.default_rng(n)
    per = {
        str(i): {k: rng.uniform(0, 5, 6) for k in ("cfi_human", "cfi_target", "cfi_fingertips", "cfi_pads")}
        for i in range(1, n + 1)
    }
    path = plots.plot_cfi_comparison({"per_primitive": per}, tmp_path / "cfi.png")
    h, w = mpimg.imread(path).shape[:2]
    rows, cols = plots._grid(n)
    assert cols <= 4 and rows * cols >= n > (rows - 1) * cols
    assert w <= 1700 and w / h <= 2.5


def test_force_tracking_figure_names_fingers(tmp_path):
    import matplotlib.pyplot as plt

    from pbd.evaluation import plots

    log = make_exec_log()
    log.meta["fingers"] = ["thumb", "index"]
    saved = {}
    real_save = plots._save

    def keep(fig, path, overwrite):
        saved["titles"] = [ax.get_title(loc="left") for ax in fig.axes]
        saved["legend"] = [t.get_text() for t in fig.legends[0].get_texts()]
        return real_save(fig, path, overwrite)

    plots._save = keep
    try:
        plots.plot_force_tracking(log, tmp_path / "ft.png")
    finally:
        plots._save = real_save
        plt.close("all")
    assert [t.split()[0] for t in saved["titles"]] == ["thumb", "index"]
    assert "measured vs target 1.0 %" in saved["titles"][0]  # 0.05 N on 5 N
    assert saved["legend"][:3] == ["target", "commanded", "measured"]
