"""``pbd object``: the object of a layout file or a demo log, inferred or explicit; errors are one line."""

from __future__ import annotations

import json

import numpy as np
from object_layouts import cylinder_layout, prism_layout, random_rotation

from pbd.cli import main
from pbd.objects import object_of_layout
from pbd.sensing import SensorLayout


def test_pbd_object_infers_writes_and_rereads(tmp_path, capsys) -> None:
    rng = np.random.default_rng(8)
    lay = prism_layout(5, 0.02, 50, rng=rng, rot=random_rotation(rng), shift=np.array([0.1, 0.0, -0.05]))
    lay.save_json(tmp_path / "pent.json")
    assert main(["object", str(tmp_path / "pent.json"), "-o", str(tmp_path / "with_object.json")]) == 0
    out = capsys.readouterr().out
    assert "on the object" in out and "(inferred): prism" in out and "face4 10" in out
    written = SensorLayout.load_json(tmp_path / "with_object.json")
    assert written.object["kind"] == "prism" and written.object["n_faces"] == 5
    again = object_of_layout(written)
    np.testing.assert_allclose(again.apothems, 0.02, atol=1e-9)
    assert main(["object", str(tmp_path / "with_object.json")]) == 0
    assert "(explicit): prism" in capsys.readouterr().out
    # an existing output is not overwritten without --force
    assert main(["object", str(tmp_path / "pent.json"), "-o", str(tmp_path / "with_object.json")]) == 2
    assert capsys.readouterr().err.startswith("pbd: error:")


def test_pbd_object_names_pads_off_the_object(tmp_path, capsys) -> None:
    lay = cylinder_layout(0.025, 0.12, 48, rng=np.random.default_rng(0), columns=8)
    d = lay.to_dict()
    d["sensors"][10]["position"] = [0.0, 0.0, 0.0]  # a pad on the axis: on no surface
    (tmp_path / "cyl.json").write_text(json.dumps(d))
    assert main(["object", str(tmp_path / "cyl.json")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("pbd: error:") and "'s11'" in err and "Traceback" not in err
