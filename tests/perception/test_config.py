"""Presets and validation of PerceptionConfig."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from octonav.config import load_sensor, preset_names
from perception import PerceptionConfig, PerceptionError, config_from_dict


@pytest.mark.parametrize("name", preset_names("sensors"))
def test_presets_load(name: str) -> None:
    config = load_sensor(name)
    assert config.name == name
    matrix = config.extrinsic
    assert np.allclose(matrix[:3, :3] @ matrix[:3, :3].T, np.eye(3))


def test_kitti_preset_puts_base_link_under_the_sensor() -> None:
    expected = np.eye(4)
    expected[2, 3] = 1.73  # m: sensor above the road, nothing else
    assert np.allclose(load_sensor("kitti-hdl64").extrinsic, expected)


def test_kinect_optical_axis_looks_forward_and_down() -> None:
    matrix = load_sensor("kinect-v1").extrinsic
    forward = matrix[:3, :3] @ np.array([0.0, 0.0, 1.0])  # optical z in base_link
    right = matrix[:3, :3] @ np.array([1.0, 0.0, 0.0])  # optical x
    assert forward[0] > 0.9 and forward[2] == pytest.approx(-np.sin(np.radians(20)))
    assert right[1] == pytest.approx(-1.0)


def test_unknown_key_names_the_key() -> None:
    with pytest.raises(PerceptionError, match=r"ground\.treshold"):
        config_from_dict({"ground": {"treshold": 0.1}})


def test_impossible_values_name_the_key() -> None:
    with pytest.raises(PerceptionError, match=r"range"):
        config_from_dict({"range": {"min_m": 5.0, "max_m": 1.0}})
    with pytest.raises(PerceptionError, match=r"obstacles"):
        config_from_dict({"obstacles": {"min_height_m": 2.0, "max_height_m": 1.0}})
    with pytest.raises(PerceptionError, match=r"grid\.resolution_m"):
        config_from_dict({"grid": {"resolution_m": -0.1}})
    with pytest.raises(PerceptionError, match=r"circles\.max_radius_m"):
        config_from_dict({"circles": {"max_radius_m": 0}})


def test_yaml_file_and_unknown_preset(tmp_path: Path) -> None:
    path = tmp_path / "mine.yaml"
    path.write_text("name: mine\nextends: vlp16\nmount: {xyz: [0, 0, 0.5]}\n")
    assert load_sensor(path).extrinsic[2, 3] == 0.5
    # Without `extends:` a file holding only a mount would run on generic defaults: refused.
    path.write_text("name: mine\nmount: {xyz: [0, 0, 0.5]}\n")
    with pytest.raises(PerceptionError, match="extends: vlp16"):
        load_sensor(path)
    with pytest.raises(
        PerceptionError, match="known: kinect-v1, kitti-hdl64, os0, os1, os2, vlp16"
    ):
        load_sensor("hokuyo")
    broken = tmp_path / "broken.yaml"
    broken.write_text("grid: [1, 2\n")
    with pytest.raises(PerceptionError, match="not valid YAML"):
        load_sensor(broken)


def test_with_updates_validates() -> None:
    config = PerceptionConfig().with_updates(grid={"resolution_m": 0.2})
    assert config.grid.resolution_m == 0.2
    with pytest.raises(PerceptionError, match="unknown section"):
        config.with_updates(gird={})
