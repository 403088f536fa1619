"""`pbd import lerobot` on third-party tactile datasets (pressure grids mapped by a layout) and on hostile inputs."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

pa = pytest.importorskip("pyarrow")
pq = pytest.importorskip("pyarrow.parquet")

from pbd.errors import LayoutError, LogFormatError, PbdError  # noqa: E402
from pbd.lerobot.grid import grid_sensor_cells  # noqa: E402
from pbd.lerobot.reader import read_lerobot  # noqa: E402
from pbd.sensing import SensorLayout  # noqa: E402

DEFAULTS = {
    k: {"dtype": d, "shape": [1], "names": None}
    for k, d in [
        ("timestamp", "float32"),
        ("frame_index", "int64"),
        ("episode_index", "int64"),
        ("index", "int64"),
        ("task_index", "int64"),
    ]
}


def grid_layout(names: list[str], rng: np.random.Generator) -> SensorLayout:
    n = len(names)
    return SensorLayout(
        name="third-party-glove",
        names=tuple(names),
        positions=rng.uniform(-0.05, 0.05, (n, 3)),
        normals=np.tile([0.0, 0.0, 1.0], (n, 1)),
        reading_units="raw",
        saturation=255.0,
    )


def write_grid_dataset(
    root: Path,
    grids: list[np.ndarray],
    fps: int,
    *,
    key: str = "observation.pressure",
    names: object = None,
    use_hf: bool = False,
) -> list[np.ndarray]:
    """A LeRobot v3 dataset as another tool writes it: one pressure feature (T, H, W), a 7-D state, tasks.

    The grid column is a list of lists (``datasets``' Array2D / pyarrow nested lists); returns the states.
    """
    shape = list(grids[0].shape[1:])
    dtype = str(grids[0].dtype)
    rng = np.random.default_rng(len(grids))
    states = [rng.normal(size=(len(g), 7)).astype(np.float32) for g in grids]
    features = {
        key: {"dtype": dtype, "shape": shape, "names": names},
        "observation.state": {"dtype": "float32", "shape": [7], "names": [f"j{i}" for i in range(7)]},
        **DEFAULTS,
    }
    n_total = sum(len(g) for g in grids)
    info = {
        "codebase_version": "v3.0",
        "robot_type": "glove",
        "total_episodes": len(grids),
        "total_frames": n_total,
        "total_tasks": 1,
        "chunks_size": 1000,
        "data_files_size_in_mb": 100,
        "video_files_size_in_mb": 200,
        "fps": fps,
        "splits": {"train": f"0:{len(grids)}"},
        "data_path": "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet",
        "video_path": None,
        "features": features,
    }
    (root / "meta" / "episodes" / "chunk-000").mkdir(parents=True)
    (root / "data" / "chunk-000").mkdir(parents=True)
    (root / "meta" / "info.json").write_text(json.dumps(info))
    cols: dict[str, list] = {k: [] for k in (key, "observation.state", *DEFAULTS)}
    eps = []
    offset = 0
    for e, (g, s) in enumerate(zip(grids, states, strict=True)):
        t = len(g)
        cols[key] += list(g)
        cols["observation.state"] += list(s)
        cols["timestamp"] += list((np.arange(t) / fps).astype(np.float32))
        cols["frame_index"] += list(range(t))
        cols["episode_index"] += [e] * t
        cols["index"] += list(range(offset, offset + t))
        cols["task_index"] += [0] * t
        eps.append(
            {
                "episode_index": e,
                "tasks": ["grasp the mug"],
                "length": t,
                "data/chunk_index": 0,
                "data/file_index": 0,
                "dataset_from_index": offset,
                "dataset_to_index": offset + t,
            }
        )
        offset += t
    path = root / "data" / "chunk-000" / "file-000.parquet"
    if use_hf:
        datasets = pytest.importorskip("datasets")
        arr = {2: datasets.Array2D, 3: datasets.Array3D}.get(len(shape))
        hf = datasets.Features(
            {
                key: arr(shape=tuple(shape), dtype=dtype)
                if arr
                else datasets.Sequence(datasets.Value(dtype), length=shape[0]),
                "observation.state": datasets.Sequence(datasets.Value("float32"), length=7),
                **{k: datasets.Value(f["dtype"]) for k, f in DEFAULTS.items()},
            }
        )
        data = {k: [np.asarray(v).tolist() for v in vals] for k, vals in cols.items()}
        datasets.Dataset.from_dict(data, features=hf).to_parquet(str(path))
    else:
        table = pa.table(
            {
                key: pa.array([np.asarray(v).tolist() for v in cols[key]]),
                "observation.state": pa.array([v.tolist() for v in cols["observation.state"]]),
                **{k: pa.array(np.asarray(cols[k], dtype=f["dtype"])) for k, f in DEFAULTS.items()},
            }
        )
        pq.write_table(table, path)
    pq.write_table(pa.Table.from_pylist(eps), root / "meta" / "episodes" / "chunk-000" / "file-000.parquet")
    pq.write_table(pa.table({"task_index": [0], "task": ["grasp the mug"]}), root / "meta" / "tasks.parquet")
    return states


def _grids(rng: np.random.Generator, n_eps: int, shape: tuple[int, ...], dtype: str) -> list[np.ndarray]:
    out = []
    for _ in range(n_eps):
        t = int(rng.integers(20, 300))
        if dtype == "uint8":
            g = rng.integers(0, 256, (t, *shape)).astype(np.uint8)
        else:
            g = rng.uniform(0, 255, (t, *shape)).astype(np.float32)
        out.append(g)
    return out


@pytest.mark.parametrize("use_hf", [False, True], ids=["pyarrow-lists", "hf-Array2D"])
@pytest.mark.parametrize("seed", range(3))
def test_third_party_16x16_grid_by_cell_names(tmp_path, seed, use_hf):
    """Sensors named r<row>c<col> read those cells of a 16x16 glove grid (other cells dropped)."""
    rng = np.random.default_rng(seed)
    h, w = [(16, 16), (12, 20), (16, 16)][seed]
    grids = _grids(rng, int(rng.integers(1, 4)), (h, w), ["uint8", "float32", "uint8"][seed])
    fps = int(rng.choice([30, 60, 100]))
    states = write_grid_dataset(tmp_path / "ds", grids, fps, names=["rows", "cols"], use_hf=use_hf)
    cells = rng.choice(h * w, size=int(rng.integers(5, 80)), replace=False)
    names = [f"r{c // w}c{c % w}" for c in cells]
    layout = grid_layout(names, rng)
    eps = read_lerobot(tmp_path / "ds", layout=layout)
    assert len(eps) == len(grids)
    for ep, g, s in zip(eps, grids, states, strict=True):
        log = ep.log
        assert log.layout is layout and log.n_sensors == len(cells)
        assert np.array_equal(log.readings, g.reshape(len(g), -1)[:, cells].astype(np.float64))
        assert np.array_equal(log.time, (np.arange(len(g)) / fps).astype(np.float32).astype(np.float64))
        assert log.meta["rate"] == fps and log.meta["task"] == "grasp the mug" and log.labels is None
        assert np.array_equal(log.channels["observation.state"], s)


def test_third_party_grid_in_row_major_order(tmp_path):
    """As many sensors as cells: sensor j reads cell [j // W, j % W]."""
    rng = np.random.default_rng(11)
    grids = _grids(rng, 2, (16, 16), "uint8")
    write_grid_dataset(tmp_path / "ds", grids, 50)
    layout = grid_layout([f"taxel-{j:03d}" for j in range(256)], rng)
    eps = read_lerobot(tmp_path / "ds", layout=layout)
    j = 16 * 5 + 9
    assert np.array_equal(eps[1].log.readings[:, j], grids[1][:, 5, 9])
    assert np.array_equal(eps[0].log.readings, grids[0].reshape(len(grids[0]), 256))


def test_third_party_vector_feature_by_names(tmp_path):
    """A 1-D feature whose names name its elements: sensors are matched by name, in the layout's order."""
    rng = np.random.default_rng(3)
    grids = _grids(rng, 1, (64,), "float32")
    elem = [f"e{i}" for i in range(64)]
    write_grid_dataset(tmp_path / "ds", grids, 25, key="observation.skin", names=elem)
    pick = [17, 3, 60, 42]
    layout = grid_layout([elem[i] for i in pick], rng)
    (ep,) = read_lerobot(tmp_path / "ds", layout=layout)
    assert np.array_equal(ep.log.readings, grids[0][:, pick].astype(np.float64))


def test_grid_rules_and_errors():
    rng = np.random.default_rng(0)
    assert grid_sensor_cells(grid_layout(["r0c1", "r2c0"], rng), (3, 4)).tolist() == [1, 8]
    assert grid_sensor_cells(grid_layout(["b", "a"], rng), (2,), names=["a", "b"]).tolist() == [1, 0]
    assert grid_sensor_cells(grid_layout(list("abcdef"), rng), (2, 3)).tolist() == list(range(6))
    with pytest.raises(LayoutError, match=r"outside the 3x4 grid"):
        grid_sensor_cells(grid_layout(["r3c0"], rng), (3, 4))
    with pytest.raises(LayoutError, match=r"cannot map layout .*\(5 sensors\).*shape \[3, 4\]"):
        grid_sensor_cells(grid_layout(list("abcde"), rng), (3, 4))
    with pytest.raises(LayoutError, match=r"sensors 'r1c2' and 'r01c2' read the same cell \[1, 2\]"):
        grid_sensor_cells(grid_layout(["r1c2", "r01c2"], rng), (3, 4))


def test_cli_import_of_a_third_party_dataset(tmp_path, capsys):
    from pbd.cli import main
    from pbd.logs import load

    rng = np.random.default_rng(5)
    grids = _grids(rng, 2, (16, 16), "uint8")
    write_grid_dataset(tmp_path / "ds", grids, 40)
    layout = grid_layout([f"r{i}c{j}" for i in range(0, 16, 2) for j in range(16)], rng)
    layout.save_json(tmp_path / "L.json")
    args = ["import", "lerobot", str(tmp_path / "ds"), "--layout", str(tmp_path / "L.json"), "-o", str(tmp_path / "o")]
    assert main(args) == 0
    assert "wrote 2 logs" in capsys.readouterr().out
    log = load(tmp_path / "o" / "episode_000001.h5")
    assert np.array_equal(log.readings, grids[1][:, ::2, :].reshape(len(grids[1]), -1))


# ------------------------------------------------------------------------------------------- hostile inputs
@pytest.fixture
def good(tmp_path):
    rng = np.random.default_rng(1)
    grids = _grids(rng, 2, (16, 16), "float32")
    write_grid_dataset(tmp_path / "ds", grids, 30)
    return tmp_path / "ds", grid_layout([f"r{i}c{i}" for i in range(16)], rng)


def _edit_info(root: Path, fn) -> None:
    p = root / "meta" / "info.json"
    info = json.loads(p.read_text())
    fn(info)
    p.write_text(json.dumps(info))


def _rewrite_data(root: Path, fn) -> None:
    p = root / "data" / "chunk-000" / "file-000.parquet"
    table = pq.read_table(p)
    pq.write_table(fn(table), p)


def _nan_grid(table: pa.Table) -> pa.Table:
    g = np.array(table.column("observation.pressure").to_pylist(), dtype=np.float32)
    g[7, 3, 3] = np.nan
    i = table.column_names.index("observation.pressure")
    return table.set_column(i, "observation.pressure", pa.array(g.tolist()))


def _short_rows(table: pa.Table) -> pa.Table:
    g = table.column("observation.pressure").to_pylist()
    i = table.column_names.index("observation.pressure")
    return table.set_column(i, "observation.pressure", pa.array([row[:15] for row in g]))


HOSTILE = {
    "missing info": (lambda r: (r / "meta" / "info.json").unlink(), r"meta/info\.json: no such file"),
    "info not json": (lambda r: (r / "meta" / "info.json").write_text("{fps: 30"), r"info\.json:1: not valid JSON"),
    "v2.1": (lambda r: _edit_info(r, lambda i: i.update(codebase_version="v2.1")), r"'codebase_version' is 'v2\.1'"),
    "bad fps": (lambda r: _edit_info(r, lambda i: i.update(fps=0)), r"field 'fps' is 0"),
    "bad shape": (
        lambda r: _edit_info(r, lambda i: i["features"]["observation.pressure"].update(shape="16x16")),
        r"features\['observation\.pressure'\]: 'shape' is '16x16'",
    ),
    "shape mismatch": (
        lambda r: _edit_info(r, lambda i: i["features"]["observation.pressure"].update(shape=[16, 17])),
        r"file-000\.parquet: column 'observation\.pressure'.*17 values|expected \[16, 17\]|expected 17",
    ),
    "short rows": (lambda r: _rewrite_data(r, _short_rows), r"column 'observation\.pressure': a row holds 15 values"),
    "nan": (
        lambda r: _rewrite_data(r, _nan_grid),
        r"file-000\.parquet: episode 0, feature 'observation\.pressure'.*frame 7 .*sensor 'r3c3': reading is nan",
    ),
    "no data file": (lambda r: shutil.rmtree(r / "data"), r"data/chunk-000/file-000\.parquet: no such file"),
    "missing column": (
        lambda r: _rewrite_data(r, lambda t: t.drop_columns(["timestamp"])),
        r"file-000\.parquet: missing column\(s\) \['timestamp'\]",
    ),
    "no episodes": (lambda r: shutil.rmtree(r / "meta" / "episodes"), r"meta/episodes: no episode files"),
    "length": (
        lambda r: pq.write_table(
            pq.read_table(p := r / "meta/episodes/chunk-000/file-000.parquet").set_column(
                2, "length", pa.array([5, 5], type=pa.int64())
            ),
            p,
        ),
        r"episode 0 has \d+ frames, meta/episodes says length 5",
    ),
    "evil data_path": (
        lambda r: _edit_info(r, lambda i: i.update(data_path="../{chunk_index}/x.parquet")),
        r"'data_path' points outside the dataset",
    ),
    "bad template": (
        lambda r: _edit_info(r, lambda i: i.update(data_path="data/{episode}.parquet")),
        r"'data_path' 'data/\{episode\}\.parquet' is not a template",
    ),
}


@pytest.mark.parametrize("case", list(HOSTILE))
def test_hostile_dataset_gives_one_line_error_naming_file_and_field(good, case, capsys):
    from pbd.cli import main

    root, layout = good
    damage, pattern = HOSTILE[case]
    damage(root)
    with pytest.raises(PbdError, match=pattern) as err:
        read_lerobot(root, layout=layout)
    assert isinstance(err.value, LogFormatError) and "\n" not in str(err.value)
    layout.save_json(root.parent / "L.json")
    out = root.parent / "out"
    assert main(["import", "lerobot", str(root), "--layout", str(root.parent / "L.json"), "-o", str(out)]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("pbd: error: ")
    assert not out.exists() or not any(out.iterdir())


def test_layout_needed_and_feature_choice(good):
    root, layout = good
    with pytest.raises(LayoutError, match=r"has no pbd layout .*--layout"):
        read_lerobot(root)
    _edit_info(root, lambda i: i["features"].update({"observation.other": {"dtype": "float32", "shape": [2]}}))
    cands = r"candidates: \['observation\.pressure', 'observation\.other'\].*--feature"
    with pytest.raises(LogFormatError, match=cands):
        read_lerobot(root, layout=layout)
    with pytest.raises(LogFormatError, match=r"has no feature 'observation\.nope'"):
        read_lerobot(root, layout=layout, feature="observation.nope")
    _edit_info(root, lambda i: i["features"].pop("observation.other"))
    with pytest.raises(LayoutError, match=r"feature 'observation\.pressure': cannot map layout"):
        read_lerobot(root, layout=grid_layout(["a", "b", "c"], np.random.default_rng(0)))


def test_export_refuses_to_replace_a_folder_that_is_not_a_dataset(tmp_path):
    from pbd.errors import OutputExistsError
    from pbd.lerobot.export import export_lerobot
    from pbd.logs import load

    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "thesis.tex").write_text("keep me")
    log = load(Path(__file__).resolve().parents[1] / "demos" / "screw.h5")
    with pytest.raises(OutputExistsError, match=r"not empty; pass --force"):
        export_lerobot([log], tmp_path / "mine")
    with pytest.raises(OutputExistsError, match=r"is not a LeRobot dataset"):
        export_lerobot([log], tmp_path / "mine", overwrite=True)
    assert (tmp_path / "mine" / "thesis.tex").read_text() == "keep me"


def test_export_rejects_logs_that_cannot_share_a_dataset(tmp_path):
    from pbd.lerobot.export import export_lerobot
    from pbd.logs import load

    demos = Path(__file__).resolve().parents[1] / "demos"
    with pytest.raises(LogFormatError, match=r"mug-displacement\.h5: frame rate 500 Hz differs .* 33 Hz"):
        export_lerobot(
            [load(demos / "screw.h5"), load(demos / "mug-displacement.h5")],
            tmp_path / "ds",
            sources=["screw.h5", "mug-displacement.h5"],
        )
    assert not (tmp_path / "ds").exists()


def test_registering_the_commands_imports_nothing_heavy():
    import subprocess
    import sys

    code = (
        "import sys, argparse, pbd.lerobot.commands as c; p = argparse.ArgumentParser(); "
        "c.register(p.add_subparsers()); "
        "print(sorted(m for m in ('numpy', 'pyarrow', 'h5py', 'pandas') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def test_missing_pyarrow_names_the_extra(monkeypatch, tmp_path, capsys):
    import builtins

    from pbd.cli import main

    real = builtins.__import__

    def no_pyarrow(name, *args, **kw):
        if name == "pyarrow" or name.startswith("pyarrow."):
            raise ImportError("No module named 'pyarrow'")
        return real(name, *args, **kw)

    monkeypatch.setattr(builtins, "__import__", no_pyarrow)
    assert main(["import", "lerobot", str(tmp_path), "-o", str(tmp_path / "o")]) == 2
    assert "pip install 'pbd[lerobot]'" in capsys.readouterr().err


def test_damaged_pbd_metadata_names_the_file(tmp_path):
    from pbd.lerobot.export import export_lerobot
    from pbd.logs import DemoLog

    rng = np.random.default_rng(2)
    layout = grid_layout(["a", "b", "c"], rng)
    t = np.arange(50) / 10.0
    log = DemoLog(t, rng.integers(0, 200, (50, 3)).astype(float), layout, meta={"rate": 10.0},
                  channels={"q": rng.normal(size=(150, 2))}, channel_time={"q": np.arange(150) / 30.0})  # fmt: skip
    export_lerobot([log], tmp_path / "ds")
    (ep,) = read_lerobot(tmp_path / "ds")
    assert np.array_equal(ep.log.channels["q"], log.channels["q"])
    meta_path = tmp_path / "ds" / "meta" / "pbd.json"
    meta = json.loads(meta_path.read_text())
    chan = tmp_path / "ds" / meta["episodes"][0]["channels"]["q"]["file"]
    chan.rename(chan.with_suffix(".bak"))
    with pytest.raises(LogFormatError, match=r"timebase-0\.parquet: no such file \(channel 'q'"):
        read_lerobot(tmp_path / "ds")
    chan.with_suffix(".bak").rename(chan)
    meta["episodes"][0]["channels"]["q"]["dtype"] = "complex-ish"
    meta_path.write_text(json.dumps(meta))
    with pytest.raises(LogFormatError, match=r"pbd\.json: episode 0: channel 'q': .*dtype 'complex-ish'"):
        read_lerobot(tmp_path / "ds")
    meta["schema"] = "pbd.lerobot/99"
    meta_path.write_text(json.dumps(meta))
    with pytest.raises(LogFormatError, match=r"meta/pbd\.json: field 'schema' is 'pbd\.lerobot/99'"):
        read_lerobot(tmp_path / "ds")


def test_videos_come_back_beside_the_logs(tmp_path, capsys):
    """Two episodes in one concatenated video file (LeRobot's way): each is cut out at its time span."""
    import imageio.v3 as iio
    import imageio_ffmpeg

    from pbd.cli import main

    rng = np.random.default_rng(4)
    grids = [rng.integers(0, 256, (30, 4, 4)).astype(np.uint8), rng.integers(0, 256, (40, 4, 4)).astype(np.uint8)]
    root = tmp_path / "ds"
    write_grid_dataset(root, grids, 10)
    frames = np.zeros((70, 32, 32, 3), dtype=np.uint8)
    frames[30:] = 200  # the second episode is bright
    rel = "videos/observation.images.cam/chunk-000/file-000.mp4"
    (root / rel).parent.mkdir(parents=True)
    iio.imwrite(root / rel, frames, fps=10, codec="libx264")
    _edit_info(
        root, lambda i: i.update(video_path="videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4")
    )
    _edit_info(
        root, lambda i: i["features"].update({"observation.images.cam": {"dtype": "video", "shape": [32, 32, 3]}})
    )
    ep_path = root / "meta" / "episodes" / "chunk-000" / "file-000.parquet"
    t = pq.read_table(ep_path)
    for name, vals in [("chunk_index", [0, 0]), ("file_index", [0, 0]), ("from_timestamp", [0.0, 3.0]),
                       ("to_timestamp", [3.0, 7.0])]:  # fmt: skip
        t = t.append_column(f"videos/observation.images.cam/{name}", pa.array(vals))
    pq.write_table(t, ep_path)
    layout = grid_layout([f"r{i}c{j}" for i in range(4) for j in range(4)], rng)
    layout.save_json(tmp_path / "L.json")
    assert main(["import", "lerobot", str(root), "--layout", str(tmp_path / "L.json"), "-o", str(tmp_path / "o")]) == 0
    assert "2 videos" in capsys.readouterr().out
    for e, (n, level) in enumerate([(30, 0), (40, 200)]):
        mp4 = tmp_path / "o" / f"episode_{e:06d}.mp4"
        assert imageio_ffmpeg.count_frames_and_secs(str(mp4))[0] == n
        assert abs(float(np.mean(iio.imread(mp4, index=n // 2))) - level) < 10


def _small_dataset(root: Path) -> Path:
    from pbd.lerobot.export import export_lerobot
    from pbd.logs import DemoLog

    rng = np.random.default_rng(4)
    layout = grid_layout(["a", "b", "c"], rng)
    log = DemoLog(np.arange(20) / 10.0, rng.integers(0, 200, (20, 3)).astype(float), layout, meta={"rate": 10.0})
    export_lerobot([log], root)
    return root


def test_wrongly_typed_pbd_metadata_and_columns_are_format_errors(tmp_path):
    """Mutations that were a TypeError/ValueError traceback: each is one LogFormatError naming the file."""
    root = _small_dataset(tmp_path / "ds")
    meta_path = root / "meta" / "pbd.json"
    meta = json.loads(meta_path.read_text())
    meta["readings_feature"] = ["observation.tactile"]  # unhashable: was a TypeError
    meta_path.write_text(json.dumps(meta))
    (ep,) = read_lerobot(root)  # falls back to the only tactile candidate
    assert ep.log.n_frames == 20
    data = next((root / "data").rglob("*.parquet"))
    table = pq.read_table(data)
    i = table.column_names.index("pbd.time")
    pq.write_table(table.set_column(i, "pbd.time", pa.array(["x"] * table.num_rows)), data)
    with pytest.raises(LogFormatError, match=r"file-000\.parquet: column 'pbd\.time' holds text values; expected"):
        read_lerobot(root)
    episodes = next((root / "meta" / "episodes").rglob("*.parquet"))
    rows = pq.read_table(episodes)
    j = rows.column_names.index("episode_index")
    pq.write_table(rows.set_column(j, "episode_index", pa.array([[0, 1]] * rows.num_rows)), episodes)
    with pytest.raises(LogFormatError, match=r"meta/episodes: episode row \[0, 1\]: episode_index is \[0, 1\]"):
        read_lerobot(root)
