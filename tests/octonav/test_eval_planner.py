"""`octonav eval planner` over random worlds and scenario files: every field, no paper collision."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from octonav.cli import app
from octonav.config import load_robot
from octonav.evaluation.planner_runs import run_world
from octonav.sim.planner_worlds import make_worlds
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


def naive_clearance(path: np.ndarray, yaw: float, circles: np.ndarray) -> float:
    """Eq. (1) by hand: the envelope's two 0.45 m circles at +-0.325 m along the body axis."""
    best = np.inf
    for x, y in path:
        for along in (0.325, -0.325):
            cx, cy = x + along * np.cos(yaw), y + along * np.sin(yaw)
            for ox, oy, r in circles[:, :3]:
                best = min(best, float(np.hypot(cx - ox, cy - oy)) - 0.45 - r)
    return best


def test_run_world_walks_experiment1_as_the_paper_printed_it() -> None:
    # run_world steps run_closed_loop, so comparing the two proves nothing: the expectation is
    # the paper's own Table 2 (its 13 plan-cycle ends) within PAPER-FACTS.md's tolerance.
    robot = load_robot()
    scenario = load_scenario("experiment1")
    run = run_world(scenario, robot, "paper")
    assert run.status == "reached" and not run.collided and run.success
    table2 = np.array(scenario.reference_path)
    gaps = np.array([np.hypot(*(run.path - p).T).min() for p in table2])
    assert np.sqrt(np.mean(gaps**2)) <= 0.005 and gaps.max() <= 0.010
    assert np.allclose(run.path[0], scenario.start)
    assert np.allclose(run.path[-1], table2[-1], atol=0.01)
    # The figures recomputed by hand from the walked path.
    assert run.min_clearance_m == pytest.approx(
        naive_clearance(run.path, scenario.yaw, scenario.circles_at(0.0)), abs=1e-9
    )
    dt = robot.planner.cycle_s / robot.planner.n_t
    assert run.time_s == pytest.approx((len(run.path) - 1) * dt)  # never stood still
    assert run.length_m == pytest.approx(float(np.sum(np.hypot(*np.diff(run.path, axis=0).T))))
    # BARN: OT = 8 m / 0.3 m/s = 26.7 s; AT = 47.75 s < 2 OT, so the score is OT / 2 OT = 0.5.
    assert run.straight_m == 8.0 and run.barn_score == pytest.approx(0.5)


@pytest.mark.parametrize("planner", ["vfh+", "ftg", "apf"])
def test_run_world_measures_a_baseline_against_the_true_obstacles(planner: str) -> None:
    robot = load_robot()
    scenario = load_scenario("experiment1")
    run = run_world(scenario, robot, planner)
    assert np.allclose(run.path[0], scenario.start)
    naive = naive_clearance(run.path, scenario.yaw, scenario.circles_at(0.0))
    assert run.min_clearance_m == pytest.approx(naive, abs=1e-9)
    assert run.collided == (naive < 0.0)
    if run.status == "reached":
        assert np.hypot(*(run.path[-1] - scenario.target)) <= robot.planner.target_tolerance_m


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
