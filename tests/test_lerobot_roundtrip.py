"""LeRobot v3 export -> import gives back the very logs: every embedded demo, a real execution, generated logs."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

pytest.importorskip("pyarrow")

from pbd.lerobot.export import export_lerobot
from pbd.lerobot.reader import read_lerobot
from pbd.logs import DemoLog, load, save
from pbd.primitives import Primitive, PrimitiveSequence, Segment
from pbd.sensing import SensorLayout

DEMOS = sorted((Path(__file__).resolve().parents[1] / "demos").glob("*.h5"))


def assert_same_log(a: DemoLog, b: DemoLog) -> None:
    assert b.time.dtype == np.float64 and np.array_equal(a.time, b.time)
    assert np.array_equal(a.readings, b.readings)
    assert (a.labels is None) == (b.labels is None)
    if a.labels is not None:
        assert np.array_equal(a.labels, b.labels)
    assert a.layout.to_dict() == b.layout.to_dict()
    assert a.meta == b.meta
    assert sorted(a.channels) == sorted(b.channels)
    for k, v in a.channels.items():
        assert b.channels[k].dtype == v.dtype and b.channels[k].shape == v.shape, k
        assert np.array_equal(v, b.channels[k], equal_nan=v.dtype.kind == "f"), k
        assert sorted(a.channel_time) == sorted(b.channel_time)
        assert np.array_equal(a.channel_times(k), b.channel_times(k)), k


@pytest.mark.parametrize("demo", DEMOS, ids=[p.stem for p in DEMOS])
def test_every_embedded_demo_round_trips_exactly(demo, tmp_path):
    log = load(demo)
    export_lerobot([log], tmp_path / "ds", sources=[str(demo)])
    (ep,) = read_lerobot(tmp_path / "ds")
    assert ep.index == 0 and ep.primitives is None
    assert_same_log(log, ep.log)


def _random_layout(rng: np.random.Generator, n: int, units: str, saturation: float | None) -> SensorLayout:
    # axis-aligned normals: re-normalising them on load is exact (an arbitrary unit vector may move by 1 ulp,
    # in any pbd file, not only here)
    nrm = np.eye(3)[rng.integers(0, 3, n)] * rng.choice([-1.0, 1.0], (n, 1))
    return SensorLayout(
        name=f"gen-{n}",
        names=tuple(f"pad {i}/{rng.integers(1000)}" for i in range(n)),
        positions=rng.uniform(-0.1, 0.1, (n, 3)),
        normals=nrm,
        regions=tuple(f"r{i % 3}" for i in range(n)),
        reading_units=units,
        saturation=saturation,
    )


@pytest.mark.parametrize("seed", range(4))
def test_generated_logs_round_trip_with_labels_primitives_and_channels(seed, tmp_path):
    """Varied rates, start times, jittered clocks, integer / float32 / float64 readings, labels, channels."""
    rng = np.random.default_rng(100 + seed)
    n = int(rng.integers(1, 40))
    rate = float(rng.choice([10.0, 33.0, 100.0, 250.0]))
    kind = ["uint8", "float32", "float64", "uint16"][seed]
    sat = {"uint8": 255.0, "uint16": 4000.0}.get(kind)
    layout = _random_layout(rng, n, "raw" if sat else "N", sat)
    logs, prims = [], []
    for e in range(int(rng.integers(1, 4))):
        t_n = int(rng.integers(5, 400))
        time = float(rng.uniform(-5, 1e4)) + np.cumsum(rng.uniform(0.5, 1.5, t_n)) / rate  # irregular clock
        if kind.startswith("uint"):
            readings = rng.integers(0, int(sat) + 1, (t_n, n)).astype(np.float64)
        elif kind == "float32":
            readings = rng.gamma(1.0, 3.0, (t_n, n)).astype(np.float32).astype(np.float64)
        else:
            readings = rng.gamma(1.0, 3.0, (t_n, n))
        labels = rng.choice(["grasp", "no contact", "P3 ✓"], t_n) if e % 2 == 0 else None
        ct = time[0] + np.arange(3 * t_n) / (3 * rate)
        channels = {
            "q": rng.normal(size=(3 * t_n, 4)),
            "flag": rng.random(3 * t_n) < 0.5,
            "pose": rng.normal(size=(t_n, 2, 3)).astype(np.float32),
            "note": np.array([f"n{i}" for i in range(t_n)]),
        }
        meta = {"task": f"task {e % 2}", "subject": f"s{seed}", "rate": rate, "nested": {"x": [1, 2.5, None]}}
        logs.append(DemoLog(time, readings, layout, labels, meta, channels, {"q": ct, "flag": ct}))
        mid = time[t_n // 2]
        prims.append(
            PrimitiveSequence(
                [Primitive(0, "noncontact"), Primitive(1, "contact", label="press")],
                [Segment(0, time[0], time[t_n // 2 - 1] if t_n > 2 else time[0]), Segment(1, mid, time[-1])],
                rate=rate,
            )
        )
    res = export_lerobot(logs, tmp_path / "ds", primitives=prims)
    assert res.n_episodes == len(logs) and res.n_frames == sum(lg.n_frames for lg in logs)
    assert res.features["observation.tactile"]["dtype"] == kind
    back = read_lerobot(tmp_path / "ds")
    assert [ep.index for ep in back] == list(range(len(logs)))
    for log, prim, ep in zip(logs, prims, back, strict=True):
        assert_same_log(log, ep.log)
        assert ep.primitives is not None and ep.primitives.to_dict() == prim.to_dict()


def test_several_data_files_and_chunks(tmp_path, monkeypatch):
    """Small size limits: episodes go to new files and chunks, and still come back in order."""
    import pbd.lerobot.export as ex

    monkeypatch.setattr(ex, "DATA_FILES_SIZE_IN_MB", 1e-6)
    monkeypatch.setattr(ex, "CHUNKS_SIZE", 2)
    rng = np.random.default_rng(7)
    layout = _random_layout(rng, 5, "N", None)
    logs = [
        DemoLog(np.arange(k + 3) / 20.0, rng.gamma(1.0, 1.0, (k + 3, 5)), layout, meta={"rate": 20.0}) for k in range(5)
    ]
    export_lerobot(logs, tmp_path / "ds")
    files = sorted(p.relative_to(tmp_path / "ds").as_posix() for p in (tmp_path / "ds" / "data").rglob("*.parquet"))
    assert files == [
        "data/chunk-000/file-000.parquet",
        "data/chunk-000/file-001.parquet",
        "data/chunk-001/file-000.parquet",
        "data/chunk-001/file-001.parquet",
        "data/chunk-002/file-000.parquet",
    ]
    for log, ep in zip(logs, read_lerobot(tmp_path / "ds"), strict=True):
        assert_same_log(log, ep.log)


# ------------------------------------------------------------------ a real execution (MuJoCo, trifinger)
@pytest.fixture(scope="module")
def execution_log(tmp_path_factory):
    from pbd.control import optimal_contact_forces
    from pbd.execution import execute
    from pbd.robot import load_hand
    from pbd.robot.grasp_posture import default_prism_contacts, grasp_posture
    from pbd.robot.scene import build_scene
    from pbd.sensing import matsuo_prism

    hand, layout = load_hand("trifinger"), matsuo_prism()
    scene = build_scene(hand, layout, fixture="hinge", hinge_damping=0.05)
    contacts = default_prism_contacts(hand, layout)
    q = grasp_posture(hand, scene, contacts)
    m = hand.n_fingers
    pts, nrm, act = np.zeros((m, 3)), np.zeros((m, 3)), np.zeros(m, bool)
    for c in contacts:
        j, i = hand.fingers.index(c.finger), layout.index(c.pad)
        pts[j], nrm[j], act[j] = layout.positions[i], -layout.normals[i], True
    forces = np.zeros((m, 3))
    forces[act] = optimal_contact_forces(pts[act], nrm[act], 0.5, np.zeros(6), f_min=2.0).forces
    pt = SimpleNamespace(
        posture=q, active=act, forces=forces, points=pts, normals=nrm, wrench=np.zeros(6),
        cfi_target=None, cfi_achieved=None, sensors=[c.pad for c in contacts],
    )  # fmt: skip
    empty = SimpleNamespace(
        posture=None, active=np.zeros(m, bool), forces=np.zeros((m, 3)), points=np.zeros((m, 3)),
        normals=np.zeros((m, 3)), wrench=np.zeros(6),
    )  # fmt: skip
    targets = SimpleNamespace(mu=0.5, for_primitive=lambda pid: pt if pid == 1 else empty)
    p = 1.0 / 33.0
    seq = PrimitiveSequence(
        [Primitive(0, "noncontact"), Primitive(1, "contact")],
        [Segment(0, 0.0, 0.5), Segment(1, 0.5 + p, 1.4), Segment(0, 1.4 + p, 1.8)],
        rate=33.0,
        layout=layout,
    )
    log = execute(seq, targets, scene, progress=False)
    path = tmp_path_factory.mktemp("exec") / "exec.h5"
    save(log, path)
    return SimpleNamespace(log=load(path), path=path, seq=seq)


def test_execution_log_round_trips_and_has_state_action_subtasks(execution_log, tmp_path):
    import pyarrow.parquet as pq

    log = execution_log.log
    res = export_lerobot([log], tmp_path / "ds", sources=[str(execution_log.path)])
    n_joints = log.channels["q"].shape[1]
    n_tips = log.channels["force_meas"].shape[1]
    assert res.features["observation.state"]["shape"] == [n_joints + 3 * n_tips]
    assert res.features["action"]["shape"] == [n_joints]
    table = pq.read_table(tmp_path / "ds" / "data" / "chunk-000" / "file-000.parquet")
    state = np.array(table.column("observation.state").to_pylist())
    action = np.array(table.column("action").to_pylist())
    ct = log.channel_times("q")
    k = np.searchsorted(ct, log.time, side="right") - 1  # the control step at or before each pad frame
    assert np.array_equal(state[:, :n_joints], log.channels["q"][k].astype(np.float32))
    assert np.array_equal(state[:, n_joints:], log.channels["force_meas"][k].reshape(len(k), -1).astype(np.float32))
    assert np.array_equal(action, log.channels["tau"][k].astype(np.float32))
    sub = np.array(table.column("subtask_index").to_pylist())
    names = dict(zip(*[pq.read_table(tmp_path / "ds" / "meta" / "subtasks.parquet").column(c).to_pylist()
                       for c in ("subtask_index", "subtask")], strict=True))  # fmt: skip
    prim = log.channels["primitive"][k]
    assert [names.get(int(s), "") for s in sub] == [f"primitive {p}" if p >= 0 else "" for p in prim]
    (ep,) = read_lerobot(tmp_path / "ds")
    assert_same_log(log, ep.log)


def test_cli_round_trip_with_primitives(tmp_path, capsys):
    from pbd.cli import main

    seq = PrimitiveSequence(
        [Primitive(0, "noncontact"), Primitive(1, "contact")], [Segment(0, 0.0, 20.0), Segment(1, 20.0303, 48.6)]
    )
    seq.save(tmp_path / "p.json")
    ds = str(tmp_path / "ds")
    assert main(["export", "lerobot", ds, str(DEMOS[-1]), "--primitives", str(tmp_path / "p.json")]) == 0
    assert "1 episode" in capsys.readouterr().out
    assert main(["import", "lerobot", str(tmp_path / "ds"), "-o", str(tmp_path / "out")]) == 0
    assert_same_log(load(DEMOS[-1]), load(tmp_path / "out" / "episode_000000.h5"))
    assert PrimitiveSequence.load(tmp_path / "out" / "episode_000000.primitives.json").to_dict() == seq.to_dict()
    # a second import refuses to overwrite; a second export refuses a non-empty folder
    assert main(["import", "lerobot", str(tmp_path / "ds"), "-o", str(tmp_path / "out")]) == 2
    assert main(["export", "lerobot", str(tmp_path / "ds"), str(DEMOS[-1])]) == 2
    assert main(["export", "lerobot", str(tmp_path / "ds"), str(DEMOS[-1]), "--force"]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and all(e.startswith("pbd: error: ") for e in err)


def test_non_integer_rate_is_rounded_for_lerobot_and_kept_exactly(tmp_path):
    import json

    rng = np.random.default_rng(9)
    layout = _random_layout(rng, 6, "N", None)
    rate = 100.0 / 3.0
    log = DemoLog(np.arange(90) / rate + 12.5, rng.gamma(1.0, 2.0, (90, 6)), layout, meta={"rate": rate})
    res = export_lerobot([log], tmp_path / "ds")
    assert res.fps == 33
    info = json.loads((tmp_path / "ds" / "meta" / "info.json").read_text())
    assert info["fps"] == 33
    (ep,) = read_lerobot(tmp_path / "ds")
    assert ep.log.meta["rate"] == rate and ep.log.time[0] == 12.5
    assert_same_log(log, ep.log)


@pytest.mark.parametrize("export", ["fscan_insole_60x21.asf", "iscan_finger_28x28.csv"])
def test_real_tekscan_recordings_round_trip(export, tmp_path):
    """Real Tekscan exports (955-cell insole in N, float64; 484-cell finger sensor, raw 8-bit: uint8)."""
    import json

    from pbd.logs import import_tekscan

    log = import_tekscan(Path(__file__).resolve().parent / "data" / "tekscan" / export)
    save(log, tmp_path / "t.h5")
    log = load(tmp_path / "t.h5")
    export_lerobot([log], tmp_path / "ds")
    info = json.loads((tmp_path / "ds" / "meta" / "info.json").read_text())
    assert info["features"]["observation.tactile"]["dtype"] == ("float64" if export.endswith(".asf") else "uint8")
    (ep,) = read_lerobot(tmp_path / "ds")
    assert_same_log(log, ep.log)
