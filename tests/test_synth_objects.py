"""The synthetic demonstrator on objects of other shapes (generated layouts, inferred objects):
the demos keep the tasks' structure, the existing segmenter finds it, the CLI takes --layout."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))
from synth_objects import family

from pbd import logs
from pbd.cli import main
from pbd.errors import ConfigError, LayoutError
from pbd.features.cfi import log_cfi
from pbd.objects import object_of_layout
from pbd.segmentation import EMSegmenter, evaluate_labels
from pbd.sensing import SensorLayout, matsuo_prism, tekscan_grip_glove
from pbd.synth import screw_task, writing_task

ROT = {"clockwise": "rotation", "counterclockwise": "rotation"}
FAMILY = list(family(5, seed=300))  # square, hexagon, octagon, box, cylinder; seeds not used in tuning


@pytest.mark.parametrize("index", range(5))
def test_screw_demo_on_other_objects_has_the_task_structure(index: int) -> None:
    layout, rate = FAMILY[index]
    log = screw_task(300 + index, layout=layout, rate=rate)
    assert log.rate == rate and log.layout.names == layout.names and log.n_sensors == layout.n_sensors
    lab = np.asarray(log.labels)
    sig = log_cfi(log)
    rot = np.isin(lab, ["clockwise", "counterclockwise"])
    assert sig[rot, 0].mean() > 2.0 * sig[lab == "approach", 0].mean()  # turning grip > approach
    assert np.all(sig[lab == "noncontact", 0] < 0.2 * sig[rot, 0].mean())
    m = EMSegmenter(n_primitives=2).fit_log(log)
    res = evaluate_labels(m.labels_, log.labels, log.time, label_map=ROT, ignore=("approach", "release"))
    assert res["accuracy"] >= 0.95
    # every rotation touches faces of the inferred object; several distinct placements on a prism
    shape = object_of_layout(layout)
    faces = [tuple(s["faces"]) for s in log.meta["steps"] if s["label"] == "clockwise"]
    assert all(set(f) <= set(shape.pads.values()) for f in faces)


@pytest.mark.parametrize("index", [1, 4])
def test_writing_demo_on_other_objects_segments_into_its_groups(index: int) -> None:
    layout, rate = FAMILY[index]
    log = writing_task(300 + index, layout=layout, rate=rate)
    m = EMSegmenter(n_primitives=8).fit_log(log)
    assert evaluate_labels(m.labels_, log.labels, log.time)["accuracy"] >= 0.7
    assert log.meta["object_mass_kg"] == pytest.approx(object_of_layout(layout).mass_kg)


def test_reference_prism_demo_is_unchanged_by_the_generic_path() -> None:
    ref = screw_task(4, duration_scale=0.3)
    same = screw_task(4, duration_scale=0.3, layout=matsuo_prism())
    np.testing.assert_array_equal(ref.readings, same.readings)
    # the same device without its object entry goes through the inferred object: same pad loading
    bare = SensorLayout.from_dict({k: v for k, v in matsuo_prism().to_dict().items() if k != "object"})
    gen = screw_task(4, duration_scale=0.3, layout=bare)
    np.testing.assert_allclose(gen.readings, ref.readings, atol=1e-9)


def test_cli_synth_with_a_layout_file(tmp_path, capsys) -> None:
    layout, _ = FAMILY[2]
    layout.save_json(tmp_path / "oct.json")
    out = tmp_path / "oct.h5"
    assert (
        main(
            [
                "synth",
                "screw",
                "--layout",
                str(tmp_path / "oct.json"),
                "--rate",
                "66",
                "--seed",
                "7",
                "--duration-scale",
                "0.3",
                "-o",
                str(out),
            ]
        )
        == 0
    )
    log = logs.load(out)
    assert log.rate == 66.0 and log.layout.names == layout.names
    tekscan_grip_glove().save_json(tmp_path / "glove.json")
    with pytest.raises(ConfigError, match="on the hand"):
        screw_task(0, layout=tekscan_grip_glove())
    assert main(["synth", "writing", "--layout", str(tmp_path / "glove.json"), "-o", str(tmp_path / "g.h5")]) == 2
    assert "on the hand" in capsys.readouterr().err
    d = json.loads((tmp_path / "oct.json").read_text())
    d["sensors"][5]["normal"] = [-v for v in d["sensors"][5]["normal"]]
    with pytest.raises(LayoutError, match="s06"):
        screw_task(0, layout=SensorLayout.from_dict(d))
    with pytest.raises(ConfigError, match="rate"):
        screw_task(0, layout=layout, rate=math.nan)
