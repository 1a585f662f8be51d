"""`octonav demo` and `octonav dump-config` through the CLI."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

from octonav.cli import app

runner = CliRunner()


def test_demo_writes_summary_plan_and_figure(tmp_path: Path) -> None:
    out = tmp_path / "demo"
    result = runner.invoke(app, ["demo", "--perception", "ideal", "--out", str(out)])
    assert result.exit_code == 0, result.output
    summary = json.loads((out / "summary.json").read_text())
    for key in (
        "scenario",
        "status",
        "reached",
        "collided",
        "min_clearance_m",
        "cycles",
        "path",
        "timing_ms",
    ):
        assert key in summary
    assert summary["scenario"] == "experiment1"
    assert summary["status"] == "reached" and summary["reached"] and not summary["collided"]
    assert len(summary["path"]) == summary["cycles"] + 1 == 14
    lines = [json.loads(line) for line in (out / "plan.jsonl").read_text().splitlines()]
    assert len(lines) == summary["cycles"]
    first = lines[0]
    assert first["direction_paper_deg"] == 135.0
    assert first["direction_base_link_deg"] == 45.0
    assert len(first["candidates"]) == 14 and all("score" in c for c in first["candidates"])
    assert len(first["predicted_path"]) == 15
    assert (out / "trajectory.png").stat().st_size > 10_000
    assert "reached" in result.output


def test_demo_reports_a_bad_scenario_without_traceback(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: bad\ntarget: [0, 5]\nobstacles:\n  - {x: 1.0, y: two, r: 0.2}\n")
    result = runner.invoke(app, ["demo", "--scenario", str(bad), "--out", str(tmp_path / "o")])
    assert result.exit_code == 2
    assert "obstacles.0" in result.output
    assert "Traceback" not in result.output


def test_demo_start_inside_obstacle_is_a_status(tmp_path: Path) -> None:
    path = tmp_path / "inside.yaml"
    path.write_text("name: inside\ntarget: [0, 5]\nobstacles:\n  - {x: 0.1, y: 0.2, r: 0.3}\n")
    out = tmp_path / "o"
    result = runner.invoke(
        app, ["demo", "--scenario", str(path), "--perception", "ideal", "--out", str(out)]
    )
    assert result.exit_code == 1
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "blocked"
    assert "already stands" in summary["reason"]
    assert summary["cycles"] == 0


def test_dump_config_prints_the_effective_config() -> None:
    result = runner.invoke(app, ["dump-config"])
    assert result.exit_code == 0, result.output
    config = yaml.safe_load(result.output)
    assert config["planner"]["d_min"] == 0.05
    assert config["planner"]["navigator"]["enabled"] is True


def test_version() -> None:
    result = runner.invoke(app, ["--version"])
    assert result.exit_code == 0
    assert result.output.startswith("octonav ")


def test_demo_walks_by_gait_steps_and_still_reproduces_table2(tmp_path: Path) -> None:
    import numpy as np

    from octonav.sim.scenario import load_scenario

    out = tmp_path / "demo"
    result = runner.invoke(app, ["demo", "--perception", "ideal", "--out", str(out)])
    assert result.exit_code == 0, result.output
    summary = json.loads((out / "summary.json").read_text())
    table2 = np.array(load_scenario("experiment1").reference_path)
    errors = np.hypot(*(np.array(summary["path"][1:]) - table2).T)
    assert float(np.sqrt(np.mean(errors**2))) <= 0.005 and float(errors.max()) <= 0.010
    assert summary["gait_steps"] >= 2 * summary["cycles"]
    assert summary["min_stability_margin_m"] >= 0.05  # delta_S
    header = (out / "joints.csv").open().readline().strip().split(",")
    assert header[0] == "time_s" and header[1:4] == ["FRF_p1", "FRF_p2", "FRF_p3"]
    assert len(header) == 19
    table = np.loadtxt(out / "joints.csv", delimiter=",", skiprows=1, max_rows=5000)
    assert np.allclose(np.diff(table[:, 0]), 0.001, atol=1e-6)  # the 1 ms control rate
    assert (out / "joints.png").stat().st_size > 10_000


def test_demo_with_the_capability_derived_from_the_model(tmp_path: Path) -> None:
    from octonav.config import load_robot, with_derived_capability

    derived = with_derived_capability(load_robot()).planner.walking_capability
    table = dict(derived)
    assert table[0.0] < table[90.0] and table[180.0] < table[90.0]  # sideways slower (Fig. 6)
    out = tmp_path / "derived"
    result = runner.invoke(app, ["demo", "--capability", "derived", "--out", str(out)])
    assert result.exit_code == 0, result.output
    summary = json.loads((out / "summary.json").read_text())
    assert summary["reached"] and not summary["collided"]
    assert summary["min_clearance_m"] > 0.05


def test_default_demo_senses_with_the_simulated_kinect(tmp_path: Path) -> None:
    out = tmp_path / "kinect"
    result = runner.invoke(app, ["demo", "--out", str(out)])  # what README's first command runs
    assert result.exit_code == 0, result.output
    summary = json.loads((out / "summary.json").read_text())
    assert summary["perception_mode"] == "kinect"
    assert summary["reached"] and not summary["collided"]
    block = summary["perception"]
    assert block["matched"] == len(block["truth"]) == 4
    assert block["centre_error_m"]["max"] <= 0.05  # Table 1's obstacles found within 5 cm
    assert block["radius_error_m"]["max"] <= 0.05


@pytest.mark.parametrize(
    ("scenario", "sensor"), [("experiment3", "kinect"), ("experiment4", "vlp16")]
)
def test_sensing_demos_walk_by_gait_without_collision(
    tmp_path: Path, scenario: str, sensor: str
) -> None:
    # The moving chair (Kinect) and the three rods (VLP-16), walked by tripod gait steps.
    out = tmp_path / scenario
    result = runner.invoke(app, ["demo", "--scenario", scenario, "--out", str(out)])
    assert result.exit_code == 0, result.output
    summary = json.loads((out / "summary.json").read_text())
    assert summary["perception_mode"] == sensor
    assert summary["reached"] and not summary["collided"]
    assert summary["min_clearance_m"] > 0.05
    if scenario == "experiment4":  # static rods: all three in the final memory
        assert summary["perception"]["matched"] == len(summary["perception"]["truth"]) == 3
