"""The doorway scenario: walls with a 2 m doorway, pillars and crates, walked with both sensors."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from octonav.cli import app
from octonav.config import load_robot
from octonav.sim.scenario import load_scenario
from octonav.sinks.plots import plot_trajectory, status_text

runner = CliRunner()


@pytest.mark.parametrize("mode", ["vlp16", "kinect"])
def test_demo_walks_through_the_doorway(tmp_path: Path, mode: str) -> None:
    out = tmp_path / mode
    result = runner.invoke(
        app, ["demo", "--scenario", "doorway", "--perception", mode, "--out", str(out)]
    )
    assert result.exit_code == 0, result.output
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "reached" and not summary["collided"], summary["status"]
    assert summary["min_clearance_m"] > 0.05
    path = np.array(summary["path"])
    # It crosses the wall's line (y = 4) through the doorway, |x| < 1 - 0.45 (half the robot).
    k = int(np.argmax(path[:, 1] > 4.0))
    crossing = path[k - 1] + (path[k] - path[k - 1]) * (4.0 - path[k - 1, 1]) / (
        path[k, 1] - path[k - 1, 1]
    )
    assert abs(crossing[0]) < 0.55, crossing
    assert (out / "trajectory.png").stat().st_size > 10_000


def test_the_scenario_has_a_two_metre_doorway() -> None:
    scenario = load_scenario("doorway")
    cross = [o for o in scenario.obstacles if getattr(o, "shape", "") == "wall" and
             o.start[1] == o.end[1] == 4.0]  # type: ignore[union-attr]  # fmt: skip
    edges = sorted(x for o in cross for x in (o.start[0], o.end[0]))  # type: ignore[union-attr]
    assert len(cross) == 2 and edges[2] - edges[1] == pytest.approx(2.0)
    kinds = {getattr(o, "shape", "cylinder") for o in scenario.obstacles}
    assert kinds == {"wall", "box", "cylinder"}


def test_trajectory_figure_says_why_it_stopped(tmp_path: Path) -> None:
    text = status_text("blocked", "every candidate direction comes within d_min of an obstacle")
    assert text.startswith("status: blocked\n") and "d_min" in text
    assert status_text("", "") == ""
    scenario = load_scenario("experiment1")
    robot = load_robot()
    path = np.array([[0.0, 0.0], [-0.37, 0.37]])
    files = []
    for status, reason in (("", ""), ("blocked", "every candidate violates d_min")):
        files.append(tmp_path / f"t{len(files)}.png")
        plot_trajectory(files[-1], path, scenario.circles_at(0.0), scenario.target, scenario.yaw,
                        robot.planner, status=status, reason=reason)  # fmt: skip
    assert files[0].read_bytes() != files[1].read_bytes()
