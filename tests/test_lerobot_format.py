"""The exported dataset as a LeRobot user reads it: plain pyarrow (and pandas / `datasets` when installed)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

pa = pytest.importorskip("pyarrow")
pq = pytest.importorskip("pyarrow.parquet")

from pbd.lerobot.export import export_lerobot  # noqa: E402
from pbd.lerobot.stats import feature_stats, merge_stats  # noqa: E402
from pbd.logs import load  # noqa: E402
from pbd.primitives import Primitive, PrimitiveSequence, Segment  # noqa: E402

DEMOS = Path(__file__).resolve().parents[1] / "demos"


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    """screw + writing (prism, 33 Hz) with primitive sequences: two episodes in one data file."""
    logs = [load(DEMOS / "screw.h5"), load(DEMOS / "writing.h5")]
    prims = []
    for log in logs:
        t = log.time
        cut = [t[len(t) // 3], t[2 * len(t) // 3]]
        prims.append(
            PrimitiveSequence(
                [Primitive(0, "noncontact"), Primitive(1, "contact", label="pinch"), Primitive(2, "contact")],
                [Segment(0, t[0], cut[0]), Segment(1, cut[0] + 0.01, cut[1]), Segment(2, cut[1] + 0.01, t[-1])],
            )
        )
    root = tmp_path_factory.mktemp("lerobot") / "ds"
    export_lerobot(logs, root, primitives=prims)
    return root, logs, prims


def _frames(root: Path) -> pa.Table:
    return pa.concat_tables(pq.read_table(p) for p in sorted((root / "data").glob("*/*.parquet")))


def test_info_json_is_v3_with_declared_features(dataset):
    root, logs, _ = dataset
    info = json.loads((root / "meta" / "info.json").read_text())
    assert info["codebase_version"] == "v3.0"
    assert info["fps"] == 33 and info["total_episodes"] == 2 and info["total_tasks"] == 2
    assert info["total_frames"] == sum(lg.n_frames for lg in logs)
    assert info["splits"] == {"train": "0:2"}
    assert info["data_path"] == "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
    ft = info["features"]
    for key in ("timestamp", "frame_index", "episode_index", "index", "task_index"):
        assert ft[key]["shape"] == [1]
    assert ft["observation.tactile"] == {"dtype": "float64", "shape": [60], "names": list(logs[0].layout.names)}
    # every declared non-video feature is a column of the declared Arrow type
    table = _frames(root)
    for key, f in ft.items():
        typ = table.schema.field(key).type
        if f["shape"] == [1]:
            assert typ == pa.from_numpy_dtype(f["dtype"]), key
        else:
            assert pa.types.is_fixed_size_list(typ) and typ.list_size == f["shape"][0], key
            assert typ.value_type == pa.from_numpy_dtype(f["dtype"]), key


def test_frames_read_with_plain_pyarrow(dataset):
    root, logs, prims = dataset
    table = _frames(root)
    info = json.loads((root / "meta" / "info.json").read_text())
    assert table.num_rows == info["total_frames"]
    ep = np.asarray(table.column("episode_index"))
    assert np.array_equal(ep, np.repeat([0, 1], [lg.n_frames for lg in logs]))
    assert np.array_equal(np.asarray(table.column("index")), np.arange(table.num_rows))
    subtasks = pq.read_table(root / "meta" / "subtasks.parquet").to_pydict()
    name_of = dict(zip(subtasks["subtask_index"], subtasks["subtask"], strict=True))
    for e, (log, seq) in enumerate(zip(logs, prims, strict=True)):
        rows = table.filter(pa.compute.equal(table.column("episode_index"), e))
        assert np.array_equal(np.asarray(rows.column("frame_index")), np.arange(log.n_frames))
        ts = np.asarray(rows.column("timestamp"))
        assert ts.dtype == np.float32 and np.array_equal(ts, (log.time - log.time[0]).astype(np.float32))
        assert np.allclose(np.diff(ts), 1 / 33, atol=1e-4)
        tactile = np.asarray(rows.column("observation.tactile").combine_chunks().flatten()).reshape(-1, 60)
        assert np.array_equal(tactile, log.readings)
        got = [name_of[int(i)] for i in np.asarray(rows.column("subtask_index"))]
        want = ["pinch" if p == 1 else f"primitive {p} ({seq.primitive(p).kind})" for p in seq.frame_labels(log.time)]
        assert got == want


def test_episodes_table_points_at_the_frames(dataset):
    root, logs, _ = dataset
    eps = pq.read_table(root / "meta" / "episodes" / "chunk-000" / "file-000.parquet").to_pylist()
    assert [e["episode_index"] for e in eps] == [0, 1]
    assert [e["length"] for e in eps] == [lg.n_frames for lg in logs]
    assert [e["tasks"] for e in eps] == [["screw"], ["writing"]]
    assert eps[0]["dataset_from_index"] == 0 and eps[0]["dataset_to_index"] == logs[0].n_frames
    assert eps[1]["dataset_from_index"] == logs[0].n_frames
    assert eps[1]["dataset_to_index"] == logs[0].n_frames + logs[1].n_frames
    assert all(e["data/chunk_index"] == 0 and e["data/file_index"] == 0 for e in eps)
    mean = np.array(eps[1]["stats/observation.tactile/mean"])
    assert np.allclose(mean, logs[1].readings.mean(axis=0), rtol=1e-12, atol=1e-12)
    assert eps[1]["stats/observation.tactile/count"] == [logs[1].n_frames]


def test_stats_json_are_those_of_all_frames(dataset):
    root, logs, _ = dataset
    stats = json.loads((root / "meta" / "stats.json").read_text())
    r = np.concatenate([lg.readings for lg in logs])
    s = stats["observation.tactile"]
    assert np.allclose(s["mean"], r.mean(axis=0), rtol=1e-10, atol=1e-12)
    assert np.allclose(s["std"], r.std(axis=0), rtol=1e-8, atol=1e-10)
    assert np.array_equal(s["min"], r.min(axis=0)) and np.array_equal(s["max"], r.max(axis=0))
    assert s["count"] == [len(r)]
    assert stats["frame_index"]["max"] == [max(lg.n_frames for lg in logs) - 1]


@pytest.mark.parametrize("seed", range(3))
def test_merged_stats_equal_the_stats_of_the_union(seed):
    rng = np.random.default_rng(seed)
    shape = [(), (7,), (3, 4)][seed]
    parts = [rng.normal(1e3 * seed, 10 ** rng.uniform(-3, 3), (int(rng.integers(1, 500)), *shape)) for _ in range(4)]
    merged = merge_stats([feature_stats(p) for p in parts])
    allv = np.concatenate(parts)
    assert np.allclose(merged.mean, allv.mean(axis=0), rtol=1e-12)
    assert np.allclose(merged.std, allv.std(axis=0), rtol=1e-7)
    assert merged.count == len(allv)
    u8 = rng.integers(0, 256, (1000, 5)).astype(np.uint8)
    st = feature_stats(u8)
    assert np.allclose(st.std, u8.astype(float).std(axis=0), rtol=1e-12)  # no 8-bit overflow


def test_tasks_table_reads_as_lerobot_expects(dataset):
    root, _, _ = dataset
    t = pq.read_table(root / "meta" / "tasks.parquet").to_pydict()
    assert t == {"task_index": [0, 1], "task": ["screw", "writing"]}
    pd = pytest.importorskip("pandas")
    df = pd.read_parquet(root / "meta" / "tasks.parquet")
    assert df.index.name == "task" and int(df.loc["writing"].task_index) == 1


def test_loads_with_hf_datasets_like_lerobot(dataset):
    """LeRobot loads data with Dataset.from_parquet and features built from info.json (Value / fixed-length List)."""
    datasets = pytest.importorskip("datasets")
    root, logs, _ = dataset
    info = json.loads((root / "meta" / "info.json").read_text())
    feats = {}
    for key, f in info["features"].items():
        if f["dtype"] == "video":
            continue
        if f["shape"] == [1]:
            feats[key] = datasets.Value(f["dtype"])
        else:
            feats[key] = datasets.Sequence(datasets.Value(f["dtype"]), length=f["shape"][0])
    files = [str(p) for p in sorted((root / "data").glob("*/*.parquet"))]
    ds = datasets.Dataset.from_parquet(files, features=datasets.Features(feats), cache_dir=str(root.parent / "hf"))
    assert len(ds) == info["total_frames"]
    assert ds.features["observation.tactile"].length == 60
    row = ds[logs[0].n_frames + 5]  # python values: float64 kept (the numpy format would give float32)
    assert row["episode_index"] == 1 and row["frame_index"] == 5
    assert len(row["observation.tactile"]) == 60
    assert np.array_equal(np.array(row["observation.tactile"]), logs[1].readings[5])
    assert np.isclose(row["timestamp"], logs[1].time[5] - logs[1].time[0], atol=1e-6)


@pytest.mark.parametrize("rate", [33.0, 100.0 / 3.0])
def test_video_feature_matches_the_frames(tmp_path, rate):
    """An MP4 beside a log becomes the episode's video, re-encoded at the log's rate: one frame per frame."""
    import imageio.v3 as iio
    import imageio_ffmpeg

    from pbd.logs import DemoLog

    log = load(DEMOS / "screw.h5").slice(0, 100)
    log = DemoLog(np.arange(100) / rate, log.readings, log.layout, meta={**log.meta, "rate": rate})
    frames = np.zeros((50, 48, 64, 3), dtype=np.uint8)  # 50 frames at 16.5 fps: half the log's rate
    for i in range(50):
        frames[i, :, i % 64] = 255
    iio.imwrite(tmp_path / "v.mp4", frames, fps=16.5, codec="libx264")
    res = export_lerobot([log], tmp_path / "ds", videos=[tmp_path / "v.mp4"])
    assert res.video
    info = json.loads((tmp_path / "ds" / "meta" / "info.json").read_text())
    ft = info["features"]["observation.images.scene"]
    assert ft["dtype"] == "video" and ft["shape"] == [48, 64, 3] and ft["info"]["video.fps"] == 33
    mp4 = tmp_path / "ds" / "videos" / "observation.images.scene" / "chunk-000" / "file-000.mp4"
    n, secs = imageio_ffmpeg.count_frames_and_secs(str(mp4))
    assert n == 100 and abs(secs - 100 / rate) < 0.05
    ep = pq.read_table(tmp_path / "ds" / "meta" / "episodes" / "chunk-000" / "file-000.parquet").to_pylist()[0]
    assert ep["videos/observation.images.scene/from_timestamp"] == 0.0
    assert np.isclose(ep["videos/observation.images.scene/to_timestamp"], 100 / rate)
    # image statistics as LeRobot keeps them: per channel, shape (3, 1, 1), values in [0, 1]; one white
    # column of 64 on black: mean 1/64 (up to the codec's blur of the edges)
    st = json.loads((tmp_path / "ds" / "meta" / "stats.json").read_text())["observation.images.scene"]
    assert np.shape(st["mean"]) == (3, 1, 1) and st["count"] == [100]
    assert np.allclose(st["mean"], 1 / 64, atol=0.004) and np.min(st["max"]) > 0.9 and np.max(st["min"]) < 0.05
