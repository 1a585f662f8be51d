"""`octonav demo`: a scenario walked in closed loop, with its results folder."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from octonav.config import RobotConfig
from octonav.runs.closed_loop import Sensing, Walker, WalkResult, run_closed_loop
from octonav.runs.gait_walker import GaitWalker
from octonav.sim.scenario import PerceptionMode, Scenario
from octonav.sinks.joints import plot_joints, write_joints_csv
from octonav.sinks.plots import plot_trajectory
from octonav.sinks.walk_report import write_walk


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
    from octonav.sim import sensing  # simulated sensors: imported only when asked for

    return sensing.make_sensing(scenario, mode, robot)  # type: ignore[no-any-return]


def run_demo(
    scenario: Scenario,
    robot: RobotConfig,
    out_dir: Path,
    *,
    perception: PerceptionMode | None = None,
    walker: Walker | None = None,
) -> DemoRun:
    """Walk the scenario; write summary.json, plan.jsonl, trajectory.png, joints.csv/png.

    Without a `walker`, a robot with a locomotion section walks by tripod gait steps.
    """
    mode = perception or scenario.perception
    gait = None
    if walker is None and robot.locomotion is not None:
        gait = GaitWalker.for_robot(robot)
        walker = gait
    result = run_closed_loop(
        scenario, robot, sensing=make_sensing(scenario, mode, robot), walker=walker
    )
    extra: dict[str, Any] = {"perception_mode": mode}
    out_dir.mkdir(parents=True, exist_ok=True)
    if gait is not None:
        times, joints = gait.joint_table()
        extra["gait_steps"] = gait.gait_steps
        margin = gait.min_stability_margin_m
        extra["min_stability_margin_m"] = round(margin, 4) if np.isfinite(margin) else None
        if len(times):
            names = gait.model.joint_names
            write_joints_csv(out_dir / "joints.csv", times, joints, names)
            title = f"{scenario.name}: the 18 prismatic joint lengths (Fig. 19)"
            plot_joints(out_dir / "joints.png", times, joints, names, title=title)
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
        status=result.status,
        reason=result.reason,
    )
    return DemoRun(result, content, out_dir)
