"""SensorLayout JSON (pbd.layout/1) round trip and validation errors; the Matsuo prism's numbers."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from pbd.errors import LayoutError
from pbd.sensing import LAYOUT_SCHEMA, SensorLayout, matsuo_prism


def _user_layout_dict() -> dict:
    """The minimal user-written layout of the issue: region, saturation, torque_origin optional."""
    return {
        "name": "three-pads",
        "reading_units": "N",
        "sensors": [
            {"name": "s01", "position": [0.01, 0.0, 0.0], "normal": [1, 0, 0], "region": "left"},
            {"name": "s02", "position": [0.0, 0.02, 0.0], "normal": [0, 1, 0]},
            {"name": "s03", "position": [0.0, 0.0, -0.03], "normal": [0, 0, -1], "region": "left"},
        ],
    }


def test_prism_json_round_trip(tmp_path):
    lay = matsuo_prism()
    path = lay.save_json(tmp_path / "prism.json")
    d = json.loads(path.read_text())
    assert d["schema"] == LAYOUT_SCHEMA
    assert set(d) == {"schema", "name", "reading_units", "saturation", "torque_origin", "object", "sensors"}
    assert set(d["sensors"][0]) == {"name", "position", "normal", "region"}
    back = SensorLayout.load_json(path)
    assert back == lay
    assert back.names == lay.names
    np.testing.assert_array_equal(back.positions, lay.positions)
    np.testing.assert_array_equal(back.normals, lay.normals)
    assert back.regions == lay.regions
    assert back.saturation == 110.0
    assert back.object == lay.object


def test_user_layout_defaults_and_round_trip(tmp_path):
    lay = SensorLayout.from_dict(_user_layout_dict())
    assert lay.n_sensors == 3
    assert lay.saturation is None
    np.testing.assert_array_equal(lay.torque_origin, np.zeros(3))
    assert lay.regions == ("left", None, "left")
    assert lay.region_names == ("left",)
    np.testing.assert_array_equal(lay.region_indices()["left"], [0, 2])
    assert lay.radius == pytest.approx(0.03)
    assert lay.index("s02") == 1
    # f_i = -F_i n_i
    f = lay.force_vectors(np.array([[2.0, 0.0, 1.0]]))
    np.testing.assert_allclose(f[0], [[-2, 0, 0], [0, 0, 0], [0, 0, 1]])
    path = tmp_path / "user.json"
    path.write_text(json.dumps(_user_layout_dict()))
    assert SensorLayout.load_json(path) == lay
    lay.save_json(tmp_path / "again.json")
    assert SensorLayout.load_json(tmp_path / "again.json") == lay


def test_calibration_round_trip():
    d = _user_layout_dict()
    d["reading_units"] = "raw"
    d["saturation"] = 255
    d["calibration"] = {"gain": 0.5, "offset": 0.1}
    lay = SensorLayout.from_dict(d)
    np.testing.assert_allclose(lay.to_newtons([10.0, 0.0, 2.0]), [5.1, 0.1, 1.1])
    assert SensorLayout.from_dict(lay.to_dict()) == lay


@pytest.mark.parametrize(
    ("mutate", "expected"),
    [
        (lambda d: d.pop("sensors"), "missing key 'sensors'"),
        (lambda d: d.pop("name"), "missing key 'name'"),
        (lambda d: d.update(colour="red"), "unknown key 'colour'; valid: calibration, "),
        (lambda d: d.update(schema="pbd.layout/9"), "schema 'pbd.layout/9' is not supported"),
        (lambda d: d.update(sensors=[]), "'sensors' must be a non-empty list"),
        (lambda d: d["sensors"][1].update(name="s01"), "sensor name 's01' used twice (sensors 0 and 1)"),
        (lambda d: d["sensors"][1].update(normal=[0, 2, 0]), "sensor 's02' normal [0.0, 2.0, 0.0] has length 2"),
        (lambda d: d["sensors"][2].update(position=[0, 0]), "sensor 's03' position: expected 3 finite numbers"),
        (lambda d: d["sensors"][0].pop("normal"), "sensors[0]: missing key 'normal'"),
        (lambda d: d["sensors"][0].update(pressure=1), "sensors[0]: unknown key 'pressure'; valid: name, "),
        (lambda d: d.update(saturation=-5), "saturation: expected a positive finite number or null, got -5"),
        (lambda d: d.update(saturation="high"), "saturation: expected a positive finite number or null, got 'high'"),
        (lambda d: d.update(name=None), "name: expected a non-empty string, got None"),
        (lambda d: d["sensors"][0].update(name=7), "sensors[0].name: expected a non-empty string, got 7"),
        (lambda d: d.update(calibration={"gain": [1, 2]}), "calibration gain must be one number or 3 numbers"),
    ],
)
def test_layout_validation_errors(tmp_path, mutate, expected):
    d = _user_layout_dict()
    mutate(d)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(d))
    with pytest.raises(LayoutError) as info:
        SensorLayout.load_json(path)
    assert expected in str(info.value)
    assert str(path) in str(info.value)


def test_layout_file_errors(tmp_path):
    path = tmp_path / "broken.json"
    path.write_text('{\n  "name": "x",\n  "sensors": [,]\n}\n')
    with pytest.raises(LayoutError, match=r"broken\.json:3: not valid JSON"):
        SensorLayout.load_json(path)
    with pytest.raises(LayoutError, match=r"cannot read a pbd\.layout/1 JSON file"):
        SensorLayout.load_json(tmp_path / "missing.json")
    with pytest.raises(LayoutError, match="no sensor named 'nope'"):
        SensorLayout.from_dict(_user_layout_dict()).index("nope")


def test_matsuo_prism_numbers():
    lay = matsuo_prism()
    assert lay.n_sensors == 60
    assert lay.names[0] == "f0p0" and lay.names[-1] == "f5p9"
    assert len(set(lay.names)) == 60
    assert lay.radius == pytest.approx(0.0959, abs=1e-12)
    np.testing.assert_allclose(np.linalg.norm(lay.normals, axis=1), 1.0, atol=1e-12)
    assert lay.saturation == 110.0 and lay.reading_units == "N"
    np.testing.assert_array_equal(lay.torque_origin, np.zeros(3))
    # 6 faces x 10 pads: each face's pads share one outward normal, perpendicular to the axis z,
    # 60 degrees apart, and lie on the face plane at the apothem R cos 30 deg.
    apothem = 0.025 * math.cos(math.pi / 6)
    assert lay.region_names == tuple(f"face{k}" for k in range(6))
    for k, idx in enumerate(lay.region_indices().values()):
        assert idx.size == 10
        n = lay.normals[idx]
        np.testing.assert_allclose(
            n, np.tile([math.cos(k * math.pi / 3), math.sin(k * math.pi / 3), 0], (10, 1)), atol=1e-12
        )
        np.testing.assert_allclose(np.einsum("ij,ij->i", lay.positions[idx], n), apothem, atol=1e-12)
    # pads symmetric about the centre: the outermost pads are exactly at r
    np.testing.assert_allclose(lay.positions.mean(axis=0), 0.0, atol=1e-12)
    d = np.linalg.norm(lay.positions, axis=1)
    assert np.sum(np.isclose(d, 0.0959, atol=1e-12)) == 12  # top and bottom pad of each face
    assert SensorLayout.from_dict(lay.to_dict()) == lay


@pytest.mark.parametrize("name", ["", " s01", "s01 "])
def test_sensor_names_must_be_non_empty_and_unpadded(name):
    """QA regression: '' and ' s01' were accepted, but no CSV column can match them (cells are stripped)."""
    d = _user_layout_dict()
    d["sensors"][0]["name"] = name
    pattern = rf"sensor 0 has name {name!r}; names must be non-empty|sensors\[0\]\.name: expected a non-empty string"
    with pytest.raises(LayoutError, match=pattern):
        SensorLayout.from_dict(d)


def test_binary_file_is_a_layout_error(tmp_path):
    """QA regression: a PNG / .h5 log given as a layout raised UnicodeDecodeError (a traceback on the CLI)."""
    p = tmp_path / "log.h5"
    p.write_bytes(b"\x89HDF\r\n\x1a\n\xff")
    expected = r"log\.h5: not a JSON text file \(byte 0x89 at offset 0 is not UTF-8\); expected a pbd\.layout/1"
    with pytest.raises(LayoutError, match=expected):
        SensorLayout.load_json(p)


@pytest.mark.parametrize(
    ("edit", "expected"),
    [
        ({"calibration": {"gain": 1.0, "ofset": 2.0}}, r"calibration: unknown key 'ofset'; valid: gain, offset"),
        ({"calibration": {"gain": "high"}}, "calibration gain and offset must be numbers"),
        ({"object": "prism"}, "object must be a JSON object"),
    ],
)
def test_calibration_typos_and_object_type_are_refused(edit, expected):
    """QA regression: a typo'd calibration key was ignored (docs: unknown keys are refused), a string gain
    was a numpy ValueError traceback, and a non-object `object` slipped through to the scene builder."""
    d = {**_user_layout_dict(), "reading_units": "raw", **edit}
    with pytest.raises(LayoutError, match=expected):
        SensorLayout.from_dict(d, where="my.json")
