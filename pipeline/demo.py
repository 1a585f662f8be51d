"""`octonav demo`: a scenario walked in closed loop, with its results folder."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from pipeline.closed_loop import Sensing, Walker, WalkResult, run_closed_loop
from pipeline.plots import plot_trajectory
from pipeline.robot_config import RobotConfig
from pipeline.scenario import PerceptionMode, Scenario
from pipeline.walk_report import write_walk


@dataclass(frozen=True)
class DemoRun:
    """A finished demo: the walk and the summary written to disk."""

    result: WalkResult
    summary: dict[str, Any]
    out_dir: Path


def make_sensing(scenario: Scenario, mode: PerceptionMode, robot: RobotConfig) -> Sensing | None:
    """The sensing for a perception mode; `ideal` sees the true circles (None)."""
    if mode == "ideal":
        return None
    from pipeline import sensing  # simulated sensors: imported only when asked for

    return sensing.make_sensing(scenario, mode, robot)  # type: ignore[no-any-return]


def run_demo(
    scenario: Scenario,
    robot: RobotConfig,
    out_dir: Path,
    *,
    perception: PerceptionMode | None = None,
    walker: Walker | None = None,
) -> DemoRun:
    """Walk the scenario and write summary.json, plan.jsonl and trajectory.png into `out_dir`."""
    mode = perception or scenario.perception
    result = run_closed_loop(
        scenario, robot, sensing=make_sensing(scenario, mode, robot), walker=walker
    )
    extra: dict[str, Any] = {"perception_mode": mode}
    content = write_walk(result, out_dir, yaw=scenario.yaw, extra=extra)
    reference = np.array(scenario.reference_path) if scenario.reference_path else None
    detected = None
    if result.perception is not None and result.perception.get("detected"):
        detected = np.array([[o["x"], o["y"], o["r"]] for o in result.perception["detected"]])
    plot_trajectory(
        out_dir / "trajectory.png",
        result.path,
        scenario.circles_at(0.0),
        scenario.target,
        scenario.yaw,
        robot.planner,
        title=f"{scenario.name}: {result.status} in {len(result.plans)} cycles",
        detected=detected,
        reference=reference,
    )
    return DemoRun(result, content, out_dir)
