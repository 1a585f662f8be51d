"""Robot and scenario files: validated, with errors naming the file and the key."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from octonav.config import ConfigError, load_robot
from octonav.sim.scenario import load_scenario

ROBOT_YAML = (
    Path(__file__).resolve().parents[2] / "octonav" / "presets" / "robots" / "octopus3.yaml"
)


def _robot_with(tmp_path: Path, edit) -> Path:  # type: ignore[no-untyped-def]
    data = yaml.safe_load(ROBOT_YAML.read_text())
    edit(data)
    path = tmp_path / "robot.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_default_robot_has_the_paper_values() -> None:
    planner = load_robot().planner
    assert (planner.d_min, planner.d_max, planner.n_t) == (0.05, 0.2, 15)
    assert [(c.x, c.r) for c in planner.robot_circles] == [(0.325, 0.45), (-0.325, 0.45)]


@pytest.mark.parametrize(
    ("edit", "key"),
    [
        (lambda d: d["planner"].update(speed=1.0), "planner.speed"),
        (lambda d: d["planner"].update(n_t="fifteen"), "planner.n_t"),
        (lambda d: d["planner"].update(d_min=0.3), "planner"),
        (lambda d: d["planner"]["robot_circles"][0].update(r=-0.1), "planner.robot_circles.0.r"),
        (lambda d: d["planner"].update(candidates_deg=[]), "planner.candidates_deg"),
    ],
)
def test_bad_robot_config_names_file_and_key(tmp_path: Path, edit, key: str) -> None:  # type: ignore[no-untyped-def]
    path = _robot_with(tmp_path, edit)
    with pytest.raises(ConfigError) as info:
        load_robot(path)
    message = str(info.value)
    assert str(path) in message
    assert f": {key}" in message


def test_d_min_not_below_d_max_is_explained(tmp_path: Path) -> None:
    path = _robot_with(tmp_path, lambda d: d["planner"].update(d_min=0.3))
    with pytest.raises(ConfigError, match="d_min"):
        load_robot(path)


def test_malformed_obstacle_in_a_scenario(tmp_path: Path) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(
        "name: bad\ntarget: [0, 5]\nobstacles:\n  - {x: 1.0, y: 2.0, r: -0.2}\n  - {x: 1.0}\n"
    )
    with pytest.raises(ConfigError) as info:
        load_scenario(path)
    assert "obstacles.0" in str(info.value)
    assert "obstacles.1" in str(info.value)


def test_unknown_scenario_name_lists_the_known_ones() -> None:
    with pytest.raises(ConfigError, match="experiment1"):
        load_scenario("no-such-scenario")


def test_box_and_wall_obstacles_become_covering_circles() -> None:
    scenario = load_scenario_text(
        "name: shapes\ntarget: [0, 5]\nobstacles:\n"
        "  - {shape: box, x: 1.0, y: 2.0, yaw_deg: 30, size: [1.2, 0.4, 0.5]}\n"
        "  - {shape: wall, start: [-2.0, 4.0], end: [3.0, 4.0], thickness: 0.1}\n"
    )
    circles = scenario.circles_at(0.0)
    wall = circles[np.isclose(circles[:, 1], 4.0)]
    assert len(wall) >= 10  # a 5 m wall is a chain, not a 2.5 m disc
    assert wall[:, 2].max() < 0.2
    # Every corner of the box lies inside some circle.
    yaw = np.radians(30)
    axis, side = np.array([np.cos(yaw), np.sin(yaw)]), np.array([-np.sin(yaw), np.cos(yaw)])
    for a in (-0.6, 0.6):
        for b in (-0.2, 0.2):
            corner = np.array([1.0, 2.0]) + a * axis + b * side
            assert (np.hypot(*(circles[:, :2] - corner).T) <= circles[:, 2] + 1e-9).any()


def load_scenario_text(text: str):  # type: ignore[no-untyped-def]
    from octonav.config import validate
    from octonav.sim.scenario import Scenario

    return validate(Scenario, yaml.safe_load(text), "<test>")


import numpy as np  # noqa: E402
