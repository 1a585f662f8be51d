"""`octonav eval planner` over random worlds and scenario files: every field, no paper collision."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
from typer.testing import CliRunner

from octonav.cli import app
from octonav.config import load_robot
from octonav.evaluation.planner_runs import run_world
from octonav.runs.closed_loop import run_closed_loop
from octonav.sim.random_worlds import make_worlds
from octonav.sim.scenario import load_scenario

runner = CliRunner()
FIELDS = {"success_rate", "collision_rate", "timeout_rate", "path_length_m", "min_clearance_m",
          "decision_ms", "barn_score"}  # fmt: skip
REPO = Path(__file__).resolve().parents[2]


def test_random_worlds_report_every_field_and_the_paper_never_collides(tmp_path: Path) -> None:
    report = tmp_path / "planner.json"
    result = runner.invoke(
        app,
        ["eval", "planner", "--random", "10", "--seed", "3", "--json", str(report),
         "--plots", str(tmp_path / "plots")],
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    data = json.loads(report.read_text())
    assert data["worlds"] == 10
    assert set(data["planners"]) == {"paper", "vfh+", "apf", "ftg"}
    for figures in data["planners"].values():
        assert FIELDS <= set(figures)
    paper = data["planners"]["paper"]
    assert paper["collision_rate"] == 0.0
    assert paper["min_clearance_m"] > 0.05  # eq. (4) kept against the truth
    assert paper["success_rate"] >= 0.9
    assert set(data["by_kind"]) == {"sparse", "medium", "dense", "corridor", "dead_end"}
    assert len(list((tmp_path / "plots").glob("paths_*.png"))) == 5


def test_scenario_folder(tmp_path: Path) -> None:
    for name in ("experiment1", "experiment2"):
        shutil.copy(REPO / "octonav" / "presets" / "scenarios" / f"{name}.yaml", tmp_path)
    report = tmp_path / "p.json"
    result = runner.invoke(
        app, ["eval", "planner", "--scenarios", str(tmp_path), "--planners", "paper,ftg",
              "--json", str(report)],
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    data = json.loads(report.read_text())
    assert data["worlds"] == 2 and set(data["planners"]) == {"paper", "ftg"}
    assert data["planners"]["paper"]["success_rate"] == 1.0


def test_runner_walks_the_paper_navigator_as_run_closed_loop_does() -> None:
    robot = load_robot()
    scenario = load_scenario("experiment1")
    ours = run_world(scenario, robot, "paper")
    theirs = run_closed_loop(scenario, robot)
    assert ours.status == theirs.status == "reached"
    assert np.allclose(ours.path[-1], theirs.path[-1])
    assert ours.min_clearance_m == theirs.min_clearance_m


def test_worlds_are_reproducible_and_start_free() -> None:
    robot = load_robot()
    a = make_worlds(5, seed=11, robot=robot)
    b = make_worlds(5, seed=11, robot=robot)
    assert [s.model_dump() for _, s in a] == [s.model_dump() for _, s in b]
    from planning import min_clearance

    for _, s in a:
        circles = s.circles_at(0.0)
        assert min_clearance(np.array(s.start), s.yaw, circles, robot.planner) > robot.planner.d_max
        assert min_clearance(np.array(s.target), s.yaw, circles, robot.planner) > 0.05


def test_planner_option_errors() -> None:
    result = runner.invoke(app, ["eval", "planner", "--random", "2", "--planners", "paper,rrt"])
    assert result.exit_code == 2 and "rrt" in result.output
    result = runner.invoke(app, ["eval", "planner"])
    assert result.exit_code == 2 and "exactly one" in result.output
