"""pbd.viz / `pbd view`: rerun recordings read back with rerun's own reader, checked entity by entity.

Values are compared with independent computations: the CFI with an SVD of W_f / W_t, the geometry
with MuJoCo's own world geom poses, the arrows with the log's channels, the label lanes with the
per-frame labels they encode.
"""

from __future__ import annotations

import sys

import numpy as np
import pytest

pytest.importorskip("rerun")

from scipy.spatial import cKDTree

from pbd import logs
from pbd.cli import main
from pbd.errors import ConfigError, OptionalDependencyError
from pbd.logs import DemoLog
from pbd.primitives import PrimitiveSequence
from pbd.resources import demos_dir
from pbd.sensing import SensorLayout
from pbd.viz import blueprint_views, read_recording, write_recording
from pbd.viz.features import CFI_NAMES
from pbd.viz.force_arrows import ARROW_SCALE
from pbd.viz.force_style import RADIUS_FRACTIONS, RAMP
from pbd.viz.timeline import decimated_frames

F32 = dict(rtol=1e-6, atol=1e-6)  # rerun stores positions, radii and transforms as float32


def _lanes(rec, entity: str, times: np.ndarray) -> np.ndarray:
    """Decode a state lane into the state of each time (the latest change at or before it)."""
    t, rows = rec.series(entity, "StateChange:state")
    states = np.array([r[0] for r in rows])
    k = np.searchsorted(t, times + 1e-7, side="right") - 1
    assert k.min() >= 0
    return states[k]


def _spacing(p: np.ndarray) -> float:
    d, _ = cKDTree(p).query(p, k=2)
    return float(np.median(d[:, 1]))


def _svd_cfi(forces: np.ndarray, pos: np.ndarray, origin: np.ndarray) -> np.ndarray:
    lam = 1.0 / np.max(np.linalg.norm(pos - origin, axis=1))
    wf = forces.T
    wt = lam * np.cross(pos - origin, forces).T
    return np.concatenate([np.linalg.svd(wf, compute_uv=False), np.linalg.svd(wt, compute_uv=False)])


# ----------------------------------------------------------------------------------------- fixtures
@pytest.fixture(scope="module")
def screw_demo():
    return logs.load(demos_dir() / "screw.h5")


@pytest.fixture(scope="module")
def screw_primitives(screw_demo):
    from pbd.segmentation import segment

    sequence, _ = segment(screw_demo, method="cfi", k=2, random_state=0)
    return sequence


@pytest.fixture(scope="module")
def screw_demo_rrd(screw_demo, screw_primitives, tmp_path_factory):
    path = tmp_path_factory.mktemp("viz") / "screw.rrd"
    summary = write_recording(screw_demo, path, primitives=screw_primitives)
    return summary, read_recording(path)


@pytest.fixture(scope="module")
def screw_run(screw_demo, tmp_path_factory):
    """`pbd run --rrd` on the first 8.2 s of the screw demo (noncontact, approach, clockwise, release).

    The default contact selection (~40 s here) is skipped: what is tested is the recording.
    """
    from pbd.pipeline import run_pipeline

    d = screw_demo
    n = 272
    short = DemoLog(d.time[:n], d.readings[:n], d.layout, d.labels[:n], dict(d.meta))
    tmp = tmp_path_factory.mktemp("screw_run")
    logs.save(short, tmp / "demo.h5")
    s = run_pipeline(tmp / "demo.h5", out_dir=tmp / "out", progress=False, rrd=True, targets_params={"select": False})
    out = tmp / "out"
    return (
        s,
        logs.load(out / "exec.h5"),
        PrimitiveSequence.load(out / "primitives.json"),
        read_recording(out / "exec.rrd"),
    )


@pytest.fixture(scope="module")
def mug_run(tmp_path_factory):
    """The mug-displacement glove demo executed on Allegro (tactile classifier trained on the embedded runs)."""
    from pbd.pipeline import run_pipeline
    from pbd.segmentation.tactile import TactilePrimitiveClassifier

    tmp = tmp_path_factory.mktemp("mug_run")
    model = TactilePrimitiveClassifier().fit([logs.load(demos_dir() / "glove-training.h5")])
    model.save(tmp / "model.json")
    run_pipeline(
        demos_dir() / "mug-displacement.h5",
        method="tactile",
        model=tmp / "model.json",
        out_dir=tmp / "out",
        progress=False,
    )
    exec_path = tmp / "out" / "exec.h5"
    rrd = tmp / "mug.rrd"
    assert main(["view", str(exec_path), "--rrd", str(rrd), "--primitives", str(tmp / "out" / "primitives.json")]) == 0
    return logs.load(exec_path), PrimitiveSequence.load(tmp / "out" / "primitives.json"), read_recording(rrd)


# ----------------------------------------------------------------------------------------- demo log
def test_demo_recording_has_the_expected_entities(screw_demo_rrd) -> None:
    summary, rec = screw_demo_rrd
    assert summary.kind == "demo"
    assert rec.application_id == "pbd"
    assert {"/sensors", "/features/cfi", "/features/regions", "/labels/ground_truth", "/labels/primitives"} <= (
        rec.entities
    )
    assert not any(e.startswith("/world") or e.startswith("/robot") for e in rec.entities)
    assert blueprint_views(summary.path) == {
        "sensors": "3D",
        "features/cfi": "TimeSeries",
        "features/regions": "TimeSeries",
        "labels": "StateTimeline",
    }


def test_demo_sensor_points_positions_and_sizes(screw_demo, screw_demo_rrd) -> None:
    _, rec = screw_demo_rrd
    lay = screw_demo.layout
    pos = np.asarray(rec.static_value("/sensors", "Points3D:positions"))
    assert pos.shape == (60, 3)
    np.testing.assert_allclose(pos, lay.positions, **F32)
    assert rec.static_value("/sensors", "Points3D:labels") == list(lay.names)
    t, radii = rec.array("/sensors", "Points3D:radii")
    _, colors = rec.series("/sensors", "Points3D:colors")
    # 33 Hz under the default 30 Hz cap: every frame, on the log's own time
    assert radii.shape == (screw_demo.n_frames, 60)
    np.testing.assert_allclose(t, screw_demo.time, atol=1e-9)
    # the frame of the largest reading: radius (a + b F / F_sat) d with d the nearest-neighbour spacing
    i, j = np.unravel_index(np.argmax(screw_demo.readings), screw_demo.readings.shape)
    f = np.clip(screw_demo.readings[i], 0, None)
    a, b = RADIUS_FRACTIONS
    top = screw_demo.readings.max()  # full scale: the log's largest reading (16.25 N < 110 N saturation)
    expected = (a + b * f / top) * _spacing(lay.positions)
    np.testing.assert_allclose(radii[i], expected, rtol=1e-6)
    assert radii[i, j] == pytest.approx((a + b) * _spacing(lay.positions), rel=1e-6)
    # colours: the ramp's ends at no reading and at the largest one (packed 0xRRGGBBAA)
    rgb = np.array([[(c >> 24) & 255, (c >> 16) & 255, (c >> 8) & 255] for c in colors[i]])
    np.testing.assert_array_equal(rgb[j], RAMP[-1, 1:])
    zero = np.flatnonzero(f == 0)
    if zero.size:
        np.testing.assert_array_equal(rgb[zero[0]], RAMP[0, 1:])


def test_demo_force_arrows_are_the_normal_forces(screw_demo, screw_demo_rrd) -> None:
    _, rec = screw_demo_rrd
    lay = screw_demo.layout
    _t, vec = rec.array("/sensors/forces", "Arrows3D:vectors")
    _, org = rec.array("/sensors/forces", "Arrows3D:origins")
    assert vec.shape == (screw_demo.n_frames, 60, 3)
    i = int(np.argmax(screw_demo.readings.max(1)))
    # f_j = -F_j n_j (Matsuo 2009, normal-force sensors): into the object, head at the pad
    f = -screw_demo.readings[i][:, None] * lay.normals
    np.testing.assert_allclose(vec[i], f * ARROW_SCALE, **F32)
    np.testing.assert_allclose(org[i] + vec[i], lay.positions, **F32)
    pressed = screw_demo.readings[i] > 0  # (sensor offset noise reads slightly negative: outward)
    assert pressed.sum() >= 3 and np.all(np.einsum("ij,ij->i", vec[i], lay.normals)[pressed] < 0)


def test_demo_cfi_series_matches_an_svd(screw_demo, screw_demo_rrd) -> None:
    _, rec = screw_demo_rrd
    assert rec.static_value("/features/cfi", "SeriesLines:names") == list(CFI_NAMES)
    _t, cfi = rec.array("/features/cfi", "Scalars:scalars")
    assert cfi.shape == (screw_demo.n_frames, 6)
    lay = screw_demo.layout
    forces = screw_demo.forces()
    for i in (0, int(np.argmax(screw_demo.readings.sum(1))), 500, screw_demo.n_frames - 1):
        np.testing.assert_allclose(cfi[i], _svd_cfi(forces[i], lay.positions, lay.torque_origin), atol=1e-9)
    # region means
    _, regions = rec.array("/features/regions", "Scalars:scalars")
    names = rec.static_value("/features/regions", "SeriesLines:names")
    k = names.index(lay.region_names[2])
    np.testing.assert_allclose(
        regions[:, k], screw_demo.readings[:, lay.region_indices()[names[k]]].mean(1), atol=1e-12
    )


def test_demo_label_lanes_encode_every_frame(screw_demo, screw_primitives, screw_demo_rrd) -> None:
    _, rec = screw_demo_rrd
    gt = _lanes(rec, "/labels/ground_truth", screw_demo.time)
    np.testing.assert_array_equal(gt, screw_demo.labels)
    # one row per change, not per frame
    n_changes = 1 + int(np.count_nonzero(screw_demo.labels[1:] != screw_demo.labels[:-1]))
    assert len(rec.series("/labels/ground_truth", "StateChange:state")[0]) == n_changes == 25
    prim = _lanes(rec, "/labels/primitives", screw_demo.time)
    ids = screw_primitives.frame_labels(screw_demo.time)
    kinds = {p.id: p.kind for p in screw_primitives.primitives}
    assert {s.split(" ")[0] for s in prim} == {f"P{i}" for i in np.unique(ids)}
    for s, i in zip(prim, ids, strict=True):
        assert s.startswith(f"P{i} {kinds[int(i)]}")


# ----------------------------------------------------------------------------------------- other devices
def _box_layout(n_per_face: int, rng: np.random.Generator, saturation: float | None) -> SensorLayout:
    """Sensors on the 6 faces of a random box [m]: another device, not our prism."""
    half = rng.uniform(0.02, 0.08, 3)
    pos, nrm, reg = [], [], []
    for axis in range(3):
        for sign in (-1.0, 1.0):
            p = rng.uniform(-0.8, 0.8, (n_per_face, 3)) * half
            p[:, axis] = sign * half[axis]
            n = np.zeros((n_per_face, 3))
            n[:, axis] = sign
            pos.append(p)
            nrm.append(n)
            reg += [f"face{axis}{'+' if sign > 0 else '-'}"] * n_per_face
    pos_a, nrm_a = np.concatenate(pos), np.concatenate(nrm)
    names = tuple(f"e{i:03d}" for i in range(len(pos_a)))
    return SensorLayout("random-box", names, pos_a, nrm_a, tuple(reg), reading_units="N", saturation=saturation)


@pytest.mark.parametrize(("seed", "rate", "t0", "saturation"), [(1, 100.0, 12.5, None), (2, 1000.0, 0.0, 50.0)])
def test_other_devices_rates_and_time_origins(tmp_path, seed, rate, t0, saturation) -> None:
    rng = np.random.default_rng(seed)
    lay = _box_layout(int(rng.integers(2, 9)), rng, saturation)
    T = int(rng.integers(200, 700))
    time = t0 + np.arange(T) / rate
    readings = rng.uniform(0, 30.0 if saturation is None else saturation, (T, lay.n_sensors))
    readings[rng.random((T, lay.n_sensors)) < 0.3] = 0.0
    labels = np.where(np.arange(T) < T // 3, "a", np.where(np.arange(T) < 2 * T // 3, "b", "a"))
    log = DemoLog(time, readings, lay, labels, {"rate": rate})
    path = tmp_path / "x.rrd"
    write_recording(log, path, max_rate=25.0)
    rec = read_recording(path)
    t, radii = rec.array("/sensors", "Points3D:radii")
    idx = decimated_frames(time, 25.0)
    stride = max(1, round(rate / 25.0))
    assert idx[1] - idx[0] == stride and idx[-1] == T - 1
    np.testing.assert_allclose(t, time[idx], atol=1e-9)  # the log's own time, not shifted to 0
    scale = min(readings.max(), saturation or np.inf)
    a, b = RADIUS_FRACTIONS
    k = len(idx) // 2
    np.testing.assert_allclose(radii[k], (a + b * readings[idx[k]] / scale) * _spacing(lay.positions), rtol=1e-6)
    # the CFI of a random frame against an SVD; series keep every frame
    _tc, cfi = rec.array("/features/cfi", "Scalars:scalars")
    assert cfi.shape == (T, 6)
    i = int(rng.integers(T))
    np.testing.assert_allclose(cfi[i], _svd_cfi(log.forces()[i], lay.positions, lay.torque_origin), atol=1e-9)
    np.testing.assert_array_equal(_lanes(rec, "/labels/ground_truth", time), labels)
    assert len(rec.series("/labels/ground_truth", "StateChange:state")[0]) == 3
    assert sorted(rec.static_value("/features/regions", "SeriesLines:names")) == sorted(lay.region_names)


def test_decimation_closed_form() -> None:
    t = np.arange(1000) / 500.0
    assert decimated_frames(t, 50.0).tolist() == [*range(0, 1000, 10), 999]
    assert decimated_frames(t, None).size == 1000
    assert decimated_frames(t[:1], 10.0).tolist() == [0]
    with pytest.raises(ConfigError, match="positive"):
        decimated_frames(t, 0.0)


# ----------------------------------------------------------------------------------------- executions
def test_pbd_run_rrd_writes_the_execution_recording(screw_run) -> None:
    s, ex, _seq, rec = screw_run
    assert s["paths"]["rrd"].endswith("exec.rrd")
    assert {
        "/sensors",
        "/world/pads",
        "/world/forces/commanded",
        "/world/forces/measured",
        "/world/forces/target",
        "/robot/tau",
        "/robot/q",
        "/labels/primitive",
        "/labels/phase",
        "/features/cfi",
    } <= rec.entities
    assert ex.n_frames == 272
    views = blueprint_views(s["paths"]["rrd"])
    assert views["world"] == "3D" and views["robot/force"] == views["robot/tau"] == "TimeSeries"
    assert len(views) == 7  # + sensors, features/cfi, features/regions, labels


def _frame_state(ex, scene, t: float):
    import mujoco

    qt = ex.channel_times("mj_qpos")
    i = int(np.argmin(np.abs(qt - t)))
    d = mujoco.MjData(scene.model)
    d.qpos[:] = ex.channels["mj_qpos"][i]
    mujoco.mj_forward(scene.model, d)
    return d


def _quat_xyzw_to_mat(q: np.ndarray) -> np.ndarray:
    x, y, z, w = np.asarray(q, dtype=np.float64) / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def test_execution_meshes_are_posed_like_mujoco(screw_run) -> None:
    from pbd.execution.video import scene_for_log

    _, ex, _, rec = screw_run
    scene = scene_for_log(ex)
    m = scene.model
    meshes = [e for e in rec.entities if "/mesh_" in e]
    visual = [g for g in range(m.ngeom) if m.geom_type[g] == 7 and m.geom_contype[g] == 0 and m.geom_rgba[g, 3] > 0]
    assert len(meshes) == len(visual) == 22  # 21 hand links + the prism's visual mesh
    # a moving fingertip at a frame in the middle: recorded body pose x baked vertices = MuJoCo's world mesh
    body = "link_7.0_tip"
    g = next(g for g in visual if m.body(int(m.geom_bodyid[g])).name == body)
    t, tr = rec.array(f"/world/bodies/{body}", "Transform3D:translation")
    _, qu = rec.array(f"/world/bodies/{body}", "Transform3D:quaternion")
    assert t.size == ex.n_frames  # 33 Hz log: every pad frame
    k = t.size // 2
    d = _frame_state(ex, scene, t[k])
    v_body = np.asarray(rec.static_value(f"/world/bodies/{body}/mesh_geom{g}", "Mesh3D:vertex_positions"))
    v_world = v_body @ _quat_xyzw_to_mat(qu[k, 0]).T + tr[k, 0]
    mid = int(m.geom_dataid[g])
    raw = m.mesh_vert[m.mesh_vertadr[mid] : m.mesh_vertadr[mid] + m.mesh_vertnum[mid]]
    expected = raw @ d.geom_xmat[g].reshape(3, 3).T + d.geom_xpos[g]
    np.testing.assert_allclose(v_world, expected, atol=2e-6)
    # the palm does not move: one static pose
    assert ("/world/bodies/palm_link", "Transform3D:translation") in rec.static


def test_execution_pads_and_force_arrows(screw_run) -> None:
    from pbd.execution.video import scene_for_log

    _, ex, _, rec = screw_run
    scene = scene_for_log(ex)
    t, pads = rec.array("/world/pads", "Points3D:positions")
    assert pads.shape == (ex.n_frames, 60, 3)
    k = int(np.argmax(ex.readings.sum(1)))
    d = _frame_state(ex, scene, t[k])
    sites = [scene.model.site(s).id for s in scene.replica.pad_sites]
    np.testing.assert_allclose(pads[k], d.site_xpos[sites], atol=2e-6)
    # arrows: measured force x ARROW_SCALE at the contact point of the control step at the frame's time
    ta, vec = rec.array("/world/forces/measured", "Arrows3D:vectors")
    _, org = rec.array("/world/forces/measured", "Arrows3D:origins")
    assert vec.shape == (ex.n_frames, 4, 3)
    ct = ex.channel_times("force_meas")
    step = int(np.searchsorted(ct, ta[k] + 1e-9, side="right") - 1)
    np.testing.assert_allclose(vec[k], ex.channels["force_meas"][step] * ARROW_SCALE, **F32)
    # the arrow's head at the contact point: it pushes onto the surface
    np.testing.assert_allclose(org[k] + vec[k], ex.channels["contact_points"][step], **F32)
    assert np.linalg.norm(vec[k], axis=1).max() > 1.0 * ARROW_SCALE  # a real grasp: > 1 N on some tip
    _, tgt = rec.array("/world/forces/target", "Arrows3D:vectors")
    np.testing.assert_allclose(tgt[k], ex.channels["force_target"][step] * ARROW_SCALE, **F32)
    assert rec.static_value("/world/forces/measured", "Arrows3D:labels") == list(ex.meta["fingertips"])


def test_execution_robot_series_and_lanes(screw_run) -> None:
    _, ex, seq, rec = screw_run
    t, tau = rec.array("/robot/tau", "Scalars:scalars")
    assert tau.shape == ex.channels["tau"].shape
    np.testing.assert_array_equal(tau, ex.channels["tau"])  # float64, every control step
    np.testing.assert_allclose(t, ex.channel_times("tau"), atol=1e-9)
    assert rec.static_value("/robot/tau", "SeriesLines:names") == list(ex.meta["joint_names"])
    _, fm = rec.array("/robot/force/measured", "Scalars:scalars")
    np.testing.assert_allclose(fm, np.linalg.norm(ex.channels["force_meas"], axis=-1))
    ct = ex.channel_times("primitive")
    lane = _lanes(rec, "/labels/primitive", ct)
    names = {p.id: f"P{p.id} {p.kind}" for p in seq.primitives}
    expected = np.array([names.get(int(i), "none") for i in ex.channels["primitive"]])
    np.testing.assert_array_equal([s.split(" (")[0] for s in lane], expected)
    assert {"contact", "noncontact"} <= {s.split(" ")[1] for s in lane if s != "none"}
    phases = _lanes(rec, "/labels/phase", ct)
    np.testing.assert_array_equal(phases, np.array(ex.meta["phase_kinds"])[ex.channels["phase"]])


def test_mug_execution_recording(mug_run) -> None:
    ex, seq, rec = mug_run
    lay = ex.layout
    assert lay.n_sensors == 360
    np.testing.assert_allclose(np.asarray(rec.static_value("/sensors", "Points3D:positions")), lay.positions, **F32)
    assert "/features/cfi" not in rec.entities  # a glove: region means only
    assert "/world/pads" not in rec.entities  # the glove's sensors are on the hand
    assert "/sensors/forces" not in rec.entities
    assert len(rec.static_value("/features/regions", "SeriesLines:names")) == 15
    # 500 Hz pad frames under the 30 Hz cap: every 17th frame (and the last)
    _t, radii = rec.array("/sensors", "Points3D:radii")
    assert radii.shape == (len({*range(0, ex.n_frames, 17), ex.n_frames - 1}), 360)
    # the mug: capsule handle and cylinders, posed like the recorded object pose
    assert {"/world/bodies/object/capsules", "/world/bodies/object/cylinders"} <= rec.entities
    to, tr = rec.array("/world/bodies/object", "Transform3D:translation")
    ct = ex.channel_times("object_pose")
    k = len(to) // 2
    step = int(np.argmin(np.abs(ct - to[k])))
    np.testing.assert_allclose(tr[k, 0], ex.channels["object_pose"][step, :3], atol=1e-4)
    _, vec = rec.array("/world/forces/measured", "Arrows3D:vectors")
    assert vec.shape == (len(to), 4, 3)
    lane = _lanes(rec, "/labels/primitive", ex.channel_times("primitive"))
    labels = {p.label for p in seq.primitives if p.label}
    assert labels and any(any(lab in s for lab in labels) for s in lane)


# ----------------------------------------------------------------------------------------- CLI
def test_cli_view_default_path_force_and_errors(tmp_path, capsys, monkeypatch, screw_demo) -> None:
    log = tmp_path / "demo.h5"
    logs.save(screw_demo, log)
    assert main(["view", str(log)]) == 0
    assert (tmp_path / "demo.rrd").is_file()
    assert main(["view", str(log)]) == 2
    assert "pbd: error:" in capsys.readouterr().err
    assert main(["view", str(log), "--force", "--rate", "5"]) == 0
    rec = read_recording(tmp_path / "demo.rrd")
    n = screw_demo.n_frames
    assert len(rec.series("/sensors", "Points3D:radii")[0]) == len({*range(0, n, 7), n - 1})
    assert main(["view", str(log), "--rrd", str(log)]) == 2  # never over the input
    assert "input" in capsys.readouterr().err
    assert main(["view", str(log), "--rrd", str(tmp_path / "y.rrd"), "--rate", "0"]) == 2
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    if sys.platform.startswith("linux"):
        assert main(["view", str(log), "--rrd", str(tmp_path / "z.rrd"), "--spawn"]) == 2
        assert "display" in capsys.readouterr().err


def test_cli_spawn_opens_the_viewer_on_the_file(tmp_path, monkeypatch, capsys) -> None:
    import subprocess

    calls = []
    monkeypatch.setenv("DISPLAY", ":99")
    monkeypatch.setattr(subprocess, "Popen", lambda cmd, **kw: calls.append(cmd))
    out = tmp_path / "w.rrd"
    assert main(["view", str(demos_dir() / "writing.h5"), "--rrd", str(out), "--spawn"]) == 0
    assert out.is_file() and len(calls) == 1 and calls[0][-1] == str(out) and "rerun" in " ".join(calls[0])
    assert "viewer:" in capsys.readouterr().out


def test_cli_hostile_execution_logs(tmp_path, capsys, screw_run) -> None:
    _, ex, _, _ = screw_run
    bad = DemoLog(ex.time, ex.readings, ex.layout, None, {**ex.meta, "robot": "no_such_robot"}, ex.channels,
                  ex.channel_time)  # fmt: skip
    logs.save(bad, tmp_path / "bad_robot.h5")
    assert main(["view", str(tmp_path / "bad_robot.h5"), "--rrd", str(tmp_path / "a.rrd")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("pbd: error:") and "no_such_robot" in err and len(err.strip().splitlines()) == 1
    ch = dict(ex.channels)
    ch["mj_qpos"] = ch["mj_qpos"][:, :5]
    logs.save(DemoLog(ex.time, ex.readings, ex.layout, None, ex.meta, ch, ex.channel_time), tmp_path / "bad_q.h5")
    assert main(["view", str(tmp_path / "bad_q.h5"), "--rrd", str(tmp_path / "b.rrd")]) == 2
    assert "mj_qpos has 5 values per frame" in capsys.readouterr().err
    assert not (tmp_path / "a.rrd").exists() and not (tmp_path / "b.rrd").exists()  # no half-written file
    assert not list(tmp_path.glob(".*.tmp"))


def test_missing_rerun_names_the_extra(monkeypatch, capsys, tmp_path) -> None:
    from pbd.viz._rerun import import_rerun

    monkeypatch.setitem(sys.modules, "rerun", None)
    with pytest.raises(OptionalDependencyError, match=r"pip install 'pbd\[viz\]'"):
        import_rerun()
    assert main(["view", str(demos_dir() / "screw.h5"), "--rrd", str(tmp_path / "x.rrd")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("pbd: error:") and "pbd[viz]" in err[0]
