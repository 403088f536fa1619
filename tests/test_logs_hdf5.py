"""pbd.demo/1 HDF5 logs: round trip, compact integer storage, byte determinism, safe writes, load errors."""

from __future__ import annotations

import hashlib
import json
import time

import h5py
import numpy as np
import pytest

from pbd.errors import LogFormatError, OutputExistsError
from pbd.logs import DEMO_SCHEMA, DemoLog, load, save
from pbd.logs.hdf5 import storage_dtype
from pbd.sensing import SensorLayout, matsuo_prism


def _prism_log(T: int = 120, seed: int = 0) -> DemoLog:
    rng = np.random.default_rng(seed)
    readings = np.round(rng.uniform(0.0, 100.0, (T, 60)) * (rng.random((T, 60)) < 0.2), 4)
    labels = np.array(["noncontact"] * (T // 3) + ["clockwise"] * (T - T // 3))
    return DemoLog(
        time=np.arange(T) / 33.0,
        readings=readings,
        layout=matsuo_prism(),
        labels=labels,
        meta={
            "device": "matsuo-prism",
            "task": "screw",
            "subject": "s1",
            "source": "synth",
            "rate": 33.0,
            "extra": {"seed": 3, "note": "ü"},
        },
    )


def _raw_layout(n: int, saturation: float = 255.0) -> SensorLayout:
    return SensorLayout(
        name="raw-grid",
        names=tuple(f"e{i}" for i in range(n)),
        positions=np.zeros((n, 3)) + np.arange(n)[:, None],
        normals=np.tile([0.0, 0.0, 1.0], (n, 1)),
        reading_units="raw",
        saturation=saturation,
    )


def test_round_trip_with_labels_meta_channels(tmp_path):
    log = _prism_log()
    tc = np.arange(400) * 1e-3
    log.channels = {
        "q": np.random.default_rng(1).normal(size=(400, 16)),
        "tau": np.zeros((400, 16)),
        "primitive": np.arange(120) % 3,
        "flag": np.arange(400) % 2 == 0,
    }
    log.channel_time = {"q": tc, "tau": tc.copy(), "flag": tc.copy()}
    out = save(log, tmp_path / "log.h5")
    back = load(out)
    np.testing.assert_array_equal(back.time, log.time)
    np.testing.assert_array_equal(back.readings, log.readings)
    assert back.readings.dtype == np.float64
    np.testing.assert_array_equal(back.labels, log.labels)
    assert back.meta == log.meta
    assert back.layout == log.layout
    assert set(back.channels) == {"q", "tau", "primitive", "flag"}
    for k, v in log.channels.items():
        np.testing.assert_array_equal(back.channels[k], v)
        assert back.channels[k].dtype == v.dtype
    assert set(back.channel_time) == {"q", "tau", "flag"}
    np.testing.assert_array_equal(back.channel_times("tau"), tc)
    np.testing.assert_array_equal(back.channel_times("primitive"), log.time)
    with h5py.File(out) as f:
        assert f.attrs["schema"] == DEMO_SCHEMA
        assert f["readings"].compression == "gzip" and f["readings"].shuffle
        # equal time bases are stored once (hard links)
        assert f["channels/q/time"].id == f["channels/tau/time"].id == f["channels/flag/time"].id
        assert json.loads(f["layout"][()].tobytes())["schema"] == "pbd.layout/1"


def test_log_without_labels_or_channels(tmp_path):
    log = _prism_log()
    log.labels = None
    back = load(save(log, tmp_path / "x.h5"))
    assert back.labels is None and back.channels == {} and back.channel_time == {}


@pytest.mark.parametrize(
    ("values", "dtype"),
    [
        (np.array([[0.0, 255.0], [3.0, 7.0]]), np.uint8),
        (np.array([[0.0, 256.0]]), np.uint16),
        (np.array([[0.0, 70000.0]]), np.uint32),
        (np.array([[-1.0, 5.0]]), np.int8),
        (np.array([[0.5, 5.0]]), np.float64),
        (np.array([[1e12, 5.0]]), np.float64),
    ],
)
def test_storage_dtype(values, dtype):
    assert storage_dtype(values) == np.dtype(dtype)


def test_integer_readings_stored_compactly_restored_exactly(tmp_path):
    rng = np.random.default_rng(2)
    T, N = 1000, 360  # 2 s of an 8-bit 360-element glove at 500 Hz
    readings = np.where(rng.random((T, N)) < 0.3, rng.integers(0, 256, (T, N)), 0).astype(np.float64)
    log = DemoLog(time=np.arange(T) / 500.0, readings=readings, layout=_raw_layout(N), meta={"rate": 500.0})
    out = save(log, tmp_path / "glove.h5")
    with h5py.File(out) as f:
        assert f["readings"].dtype == np.uint8
    back = load(out)
    assert back.readings.dtype == np.float64
    np.testing.assert_array_equal(back.readings, readings)
    # well under the 1 byte/value of the raw uint8 array (and 8x under float64)
    assert out.stat().st_size < T * N


def test_same_log_saved_twice_gives_identical_bytes(tmp_path):
    log = _prism_log()
    log.channels = {"q": np.ones((50, 4))}
    log.channel_time = {"q": np.arange(50) * 1e-3}
    a = save(log, tmp_path / "a.h5")
    time.sleep(1.1)  # HDF5 timestamps have 1 s resolution: any stored time would differ now
    b = save(_copy(log), tmp_path / "b.h5")
    assert hashlib.sha256(a.read_bytes()).hexdigest() == hashlib.sha256(b.read_bytes()).hexdigest()
    c = save(_prism_log(seed=1), tmp_path / "c.h5")
    assert c.read_bytes() != a.read_bytes()


def _copy(log: DemoLog) -> DemoLog:
    return DemoLog(
        time=log.time.copy(),
        readings=log.readings.copy(),
        layout=SensorLayout.from_dict(log.layout.to_dict()),
        labels=None if log.labels is None else log.labels.copy(),
        meta=json.loads(json.dumps(log.meta)),
        channels={k: v.copy() for k, v in log.channels.items()},
        channel_time={k: v.copy() for k, v in log.channel_time.items()},
    )


def test_existing_output_refused_and_inputs_never_overwritten(tmp_path):
    log = _prism_log()
    out = save(log, tmp_path / "a.h5")
    before = out.read_bytes()
    with pytest.raises(OutputExistsError, match="output exists already; pass --force"):
        save(_prism_log(seed=5), out)
    assert out.read_bytes() == before
    save(_prism_log(seed=5), out, overwrite=True)
    assert out.read_bytes() != before
    src = tmp_path / "input.csv"
    src.write_text("time,x\n")
    with pytest.raises(OutputExistsError, match="refusing to overwrite an input"):
        save(log, src, overwrite=True, inputs=(src,))
    assert src.read_text() == "time,x\n"


def test_invalid_log_is_never_written(tmp_path):
    log = _prism_log()
    log.readings[7, 12] = 500.0  # above the 110 N saturation
    with pytest.raises(LogFormatError, match=r"frame 7 .*sensor 'f1p2': reading 500 N is above the saturation 110 N"):
        save(log, tmp_path / "bad.h5")
    assert list(tmp_path.iterdir()) == []  # no output, no temporary file left behind
    log = _prism_log()
    log.channels = {"a/b": np.zeros(120)}
    with pytest.raises(LogFormatError, match="channel name 'a/b' is not valid"):
        save(log, tmp_path / "bad.h5")
    assert list(tmp_path.iterdir()) == []


def test_load_format_errors(tmp_path):
    with pytest.raises(LogFormatError, match=r"missing\.h5: no such file"):
        load(tmp_path / "missing.h5")
    txt = tmp_path / "notes.h5"
    txt.write_text("time,f0p0\n0,1\n")
    with pytest.raises(LogFormatError, match=r"notes\.h5: not an HDF5 file; expected a pbd\.demo/1 log"):
        load(txt)
    good = save(_prism_log(), tmp_path / "good.h5")

    def variant(name, edit):
        p = tmp_path / name
        p.write_bytes(good.read_bytes())
        with h5py.File(p, "r+") as f:
            edit(f)
        return p

    p = variant("noschema.h5", lambda f: f.attrs.__delitem__("schema"))
    with pytest.raises(LogFormatError, match=r"noschema\.h5: HDF5 file has no 'schema' attribute"):
        load(p)
    p = variant("other.h5", lambda f: f.attrs.__setitem__("schema", "pbd.demo/7"))
    with pytest.raises(LogFormatError, match=r"other\.h5: schema 'pbd.demo/7' is not supported; expected 'pbd.demo/1'"):
        load(p)
    p = variant("nodata.h5", lambda f: f.__delitem__("readings"))
    with pytest.raises(LogFormatError, match=r"nodata\.h5: missing dataset\(s\) /readings"):
        load(p)

    def put_nan(f):
        r = f["readings"][()]
        del f["readings"]
        r[3, 59] = np.nan
        f["readings"] = r

    p = variant("nan.h5", put_nan)
    with pytest.raises(LogFormatError, match=r"nan\.h5: frame 3 \(t=0\.0909\d* s\), sensor 'f5p9': reading is nan"):
        load(p)

    def dup_time(f):
        t = f["time"][()]
        del f["time"]
        t[10] = t[9]
        f["time"] = t

    p = variant("dup.h5", dup_time)
    with pytest.raises(LogFormatError, match=r"dup\.h5: frame 10: duplicate time"):
        load(p)

    def bad_layout(f):
        del f["layout"]
        f["layout"] = np.frombuffer(b'{"name": "x"}', dtype=np.uint8)

    p = variant("layout.h5", bad_layout)
    with pytest.raises(LogFormatError, match=r"layout\.h5: /layout: missing key 'sensors'"):
        load(p)

    def short_labels(f):
        del f["labels"]
        f["labels"] = np.array([b"a"] * 5)

    p = variant("labels.h5", short_labels)
    with pytest.raises(LogFormatError, match=r"labels\.h5: labels must be \(120,\), got shape \(5,\)"):
        load(p)


def test_hand_written_file_with_json_string_datasets(tmp_path):
    """QA regression: a pbd.demo/1 file written by hand with /layout and /meta as JSON *strings*
    (h5py's natural choice) failed with a message dumping the whole layout; now it loads, and real
    garbage gets a short message saying what is expected."""
    lay = matsuo_prism()
    p = tmp_path / "hand.h5"
    with h5py.File(p, "w") as f:
        f.attrs["schema"] = DEMO_SCHEMA
        f["time"] = np.arange(4) / 33.0
        f["readings"] = np.zeros((4, 60), dtype=np.float32)
        f["layout"] = json.dumps(lay.to_dict())
        f["meta"] = json.dumps({"device": "hand-made", "rate": 33.0})
        f["labels"] = np.array(["a", "a", "bé", "bé"], dtype=object)
    log = load(p)
    assert log.layout == lay and log.meta["device"] == "hand-made" and log.labels.tolist() == ["a", "a", "bé", "bé"]
    with h5py.File(p, "r+") as f:
        del f["layout"]
        f["layout"] = np.frombuffer(b"{not json" * 50, dtype=np.uint8)
    with pytest.raises(LogFormatError, match=r"hand\.h5: dataset '/layout' is not valid UTF-8 JSON") as info:
        load(p)
    assert len(str(info.value)) < 400 and "uint8" in str(info.value)


def test_size_cap_follows_physical_memory_and_env(monkeypatch):
    """The cap is half the machine's memory in float64 elements (never below 2**28); the env sets it."""
    from pbd.logs import hdf5

    monkeypatch.delenv("PBD_MAX_ELEMENTS", raising=False)
    monkeypatch.setattr(hdf5, "_physical_memory", lambda: 24 * 2**30)
    assert hdf5._max_elements() == 24 * 2**30 // 16
    assert hdf5._max_elements() > 1_800_000 * 360  # a 1-hour 500 Hz glove log
    monkeypatch.setattr(hdf5, "_physical_memory", lambda: 0)
    assert hdf5._max_elements() == hdf5.MAX_ELEMENTS
    monkeypatch.setenv("PBD_MAX_ELEMENTS", "1000")
    assert hdf5._max_elements() == 1000
