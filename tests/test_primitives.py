"""PrimitiveSequence: JSON round trip, segment checks, frame label mapping."""

import json

import numpy as np
import pytest

from pbd.errors import ModelFormatError, OutputExistsError
from pbd.primitives import Primitive, PrimitiveSequence, Segment, segments_from_labels
from pbd.sensing import matsuo_prism


def _sequence() -> PrimitiveSequence:
    t = np.arange(12) / 4.0
    labels = np.array([0, 0, 0, 1, 1, 1, 1, 0, 0, 2, 2, 2])
    rng = np.random.default_rng(1)
    prims = [
        Primitive(0, "noncontact", n_frames=5, label="noncontact", cfi_mean=np.zeros(6)),
        Primitive(
            1,
            "contact",
            n_frames=4,
            label="rotation",
            cfi_mean=rng.random(6),
            cfi_std=rng.random(6),
            U_f=np.linalg.qr(rng.normal(size=(3, 3)))[0],
            U_t=np.eye(3),
            force_moment=np.diag([3.0, 2.0, 1.0]),
            torque_moment=np.diag([1.0, 0.5, 0.0]),
            mean_forces=rng.random(60),
            extra={"note": np.float64(1.5)},
        ),
        Primitive(2, "tactile", n_frames=3, region_levels={"index_distal": "HighActive"}, region_means={"a": 200.0}),
    ]
    return PrimitiveSequence(
        prims,
        segments_from_labels(t, labels),
        source="x.h5",
        method="cfi",
        params={"k": 3},
        rate=4.0,
        layout=matsuo_prism(),
    )


def test_segments_from_labels_run_length():
    t = np.array([0.0, 0.5, 1.0, 1.5, 2.0])
    segs = segments_from_labels(t, [3, 3, 1, 1, 3])
    assert segs == [Segment(3, 0.0, 0.5), Segment(1, 1.0, 1.5), Segment(3, 2.0, 2.0)]
    assert sum(s.duration for s in segs) == pytest.approx(1.0)


def test_json_round_trip(tmp_path):
    seq = _sequence()
    path = seq.save(tmp_path / "p.json")
    back = PrimitiveSequence.load(path)
    assert back.to_dict() == seq.to_dict()
    assert back.order == [0, 1, 0, 2]
    np.testing.assert_array_equal(back.primitive(1).U_f, seq.primitive(1).U_f)
    assert back.layout == matsuo_prism()
    assert json.loads(path.read_text())["schema"] == "pbd.primitives/1"


def test_save_refuses_existing_file(tmp_path):
    seq = _sequence()
    seq.save(tmp_path / "p.json")
    with pytest.raises(OutputExistsError, match="--force"):
        seq.save(tmp_path / "p.json")
    seq.save(tmp_path / "p.json", overwrite=True)


def test_frame_labels_recover_labels_and_split_gaps():
    seq = _sequence()
    t = np.arange(12) / 4.0
    np.testing.assert_array_equal(seq.frame_labels(t), [0, 0, 0, 1, 1, 1, 1, 0, 0, 2, 2, 2])
    # between frames 2 (t=0.5, primitive 0) and 3 (t=0.75, primitive 1): midpoint 0.625
    np.testing.assert_array_equal(seq.frame_labels([0.6, 0.65, -3.0, 99.0]), [0, 1, 0, 2])


@pytest.mark.parametrize(
    ("mutate", "match"),
    [
        (lambda d: d.update(schema="other/9"), "schema"),
        (lambda d: d["segments"].append({"primitive": 7, "start": 10.0, "end": 11.0}), "primitive 7"),
        (lambda d: d["segments"][1].update(start=0.0), "out of order"),
        (lambda d: d["primitives"][1].update(cfi_mean=[1, 2]), r"cfi_mean: expected 6 finite numbers"),
        (lambda d: d["primitives"][0].update(kind="weird"), "kind 'weird'"),
        (lambda d: d["segments"].__setitem__(0, {"start": 0}), r"segments\[0\]"),
    ],
)
def test_invalid_json_is_reported(tmp_path, mutate, match):
    d = _sequence().to_dict()
    mutate(d)
    p = tmp_path / "bad.json"
    p.write_text(json.dumps(d))
    with pytest.raises(ModelFormatError, match=match):
        PrimitiveSequence.load(p)


def test_not_json_names_the_line(tmp_path):
    p = tmp_path / "broken.json"
    p.write_text('{\n"schema": \n')
    with pytest.raises(ModelFormatError, match=r"broken.json:\d+: not valid JSON"):
        PrimitiveSequence.load(p)


def test_binary_file_is_a_model_format_error(tmp_path):
    """QA regression: a PNG / HDF5 given as primitives.json raised UnicodeDecodeError."""
    p = tmp_path / "seq.json"
    p.write_bytes(b"\x89HDF\r\n\x1a\n\xff\xfe")
    expected = r"seq\.json: not a JSON text file \(byte 0x[0-9a-f]+ at offset \d+ is not UTF-8\); .*pbd\.primitives/1"
    with pytest.raises(ModelFormatError, match=expected):
        PrimitiveSequence.load(p)
