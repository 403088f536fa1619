"""Robot TOML parsing: keys, resolution of the URDF, errors that say what would be valid."""

from __future__ import annotations

import numpy as np
import pytest

from pbd.errors import ConfigError, RobotModelError
from pbd.robot import FARIA_REGIONS, known_robots, load_robot_config
from pbd.robot.config import parse_robot_config

TRI = load_robot_config("trifinger").source


def _variant(tmp_path, old: str, new: str):
    text = TRI.read_text().replace('urdf = "trifinger.urdf"', f'urdf = "{TRI.parent / "trifinger.urdf"}"')
    assert old in text
    path = tmp_path / "variant.toml"
    path.write_text(text.replace(old, new))
    return path


def test_shipped_configs_parse() -> None:
    for name in known_robots():
        cfg = load_robot_config(name)
        assert cfg.name == name
        assert cfg.urdf_path.is_file()
        assert len(cfg.fingers) == len(cfg.fingertip_frames)
        assert set(cfg.regions) <= set(FARIA_REGIONS)
        assert {"open", "pre_grasp"} <= set(cfg.postures)


def test_package_urdf_resolved_through_installed_package() -> None:
    cfg = load_robot_config("allegro_right")
    assert cfg.urdf_path.name == "allegro_right_hand.urdf"
    assert "example-robot-data" in str(cfg.urdf_path)
    np.testing.assert_allclose(cfg.object_pos, [0.075, -0.01038, 0.025])


def test_path_to_toml_accepted(tmp_path) -> None:
    assert load_robot_config(TRI).name == "trifinger"
    assert load_robot_config(str(TRI)).fingers == ("finger0", "finger1", "finger2")


def test_errors(tmp_path) -> None:
    with pytest.raises(
        RobotModelError, match=r"unknown robot 'atlas'; valid: .*allegro_right.*\(or give a path to a \.toml\)"
    ):
        load_robot_config("atlas")
    bad = tmp_path / "bad.toml"
    bad.write_text("name = [unclosed")
    with pytest.raises(ConfigError, match="not valid TOML"):
        parse_robot_config(bad)
    with pytest.raises(RobotModelError, match="does not exist"):
        load_robot_config(_variant(tmp_path, f'urdf = "{TRI.parent / "trifinger.urdf"}"', 'urdf = "nowhere.urdf"'))
    with pytest.raises(RobotModelError, match="not installed"):
        load_robot_config(
            _variant(
                tmp_path,
                f'urdf = "{TRI.parent / "trifinger.urdf"}"',
                'urdf = { package = "no-such-robot-data", path = "x.urdf" }',
            )
        )
    # thumb_tip is an alias of thumb_distal (pbd.sensing.regions); an unknown name lists the vocabulary
    with pytest.raises(ConfigError, match=r"\[regions\]: unknown hand region 'thumb_knuckle'; valid: thumb_"):
        load_robot_config(_variant(tmp_path, 'thumb_distal = "finger0_tip"', 'thumb_knuckle = "finger0_tip"'))
    with pytest.raises(ConfigError, match="tip_radius"):
        load_robot_config(_variant(tmp_path, "tip_radius = 0.010", "tip_radius = -1"))
    with pytest.raises(ConfigError, match="equal length"):
        load_robot_config(_variant(tmp_path, '"finger2_tip"]', "]"))


def test_binary_file_or_folder_as_config(tmp_path) -> None:
    """QA regression: `pbd robots img.png` / `pbd render <dir>.toml` gave a UnicodeDecodeError traceback."""
    png = tmp_path / "img.png"
    png.write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(range(256)))
    with pytest.raises(ConfigError, match="not a text file"):
        load_robot_config(png)
    folder = tmp_path / "robot.toml"
    folder.mkdir()
    with pytest.raises(RobotModelError, match="is a directory"):
        load_robot_config(folder)


def test_unknown_keys_list_the_valid_ones(tmp_path) -> None:
    with pytest.raises(ConfigError, match=r"variant\.toml: unknown key 'tipradius'; valid: description, fingers, "):
        parse_robot_config(_variant(tmp_path, "tip_radius", "tipradius"))
    with pytest.raises(ConfigError, match=r"\[joints\]: unknown key 'dampnig'; valid: armature, damping, frictionloss"):
        parse_robot_config(_variant(tmp_path, "damping", "dampnig"))
