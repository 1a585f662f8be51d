"""Degenerate scans (bare corridors, long walls): measured, and LiDAR odometry refuses them."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from octonav.cli import app
from octonav.config import load_robot
from octonav.runs.observability import horizontal_observability
from octonav.sim.recording import record_walk
from octonav.sim.scenario import Cylinder, Scenario, Wall

runner = CliRunner()


def _wall_points(a: tuple[float, float], b: tuple[float, float], step: float = 0.03) -> np.ndarray:
    """Points every `step` along a vertical wall from `a` to `b`, at 0.5 and 1.0 m."""
    n = max(2, int(np.hypot(b[0] - a[0], b[1] - a[1]) / step))
    xy = np.linspace(a, b, n)
    return np.vstack([np.column_stack([xy, np.full(n, z)]) for z in (0.5, 1.0)])


def _pillar_points(x: float, y: float, r: float) -> np.ndarray:
    t = np.linspace(0.0, 2.0 * np.pi, 60, endpoint=False)
    return np.column_stack([x + r * np.cos(t), y + r * np.sin(t), np.full(60, 0.8)])


CORRIDOR = np.vstack([_wall_points((-15.0, 1.3), (15.0, 1.3)),
                      _wall_points((-15.0, -1.3), (15.0, -1.3))])  # fmt: skip
PILLARS = [(3, 1), (-2, 4), (5, -3), (-4, -2), (1, 6), (7, 5), (-6, 3), (2, -6)]
YARD = np.vstack([_pillar_points(x, y, 0.3) for x, y in PILLARS])


def test_a_bare_corridor_is_degenerate_and_a_yard_of_pillars_is_not() -> None:
    assert horizontal_observability(CORRIDOR) < 0.1
    assert horizontal_observability(YARD) > 0.7
    # Pillars in the corridor give the motion along it something to hold on to.
    pillars = np.vstack([_pillar_points(x, 1.0, 0.2) for x in (-6.0, 2.0, 7.0)])
    assert horizontal_observability(np.vstack([CORRIDOR, pillars])) > 2 * horizontal_observability(
        CORRIDOR
    )
    assert horizontal_observability(np.zeros((0, 3))) == 0.0


@settings(max_examples=25, deadline=None)
@given(turn=st.floats(0.0, 2.0 * np.pi), dx=st.floats(-2.0, 2.0), dy=st.floats(-2.0, 2.0))
def test_observability_does_not_depend_on_how_the_robot_is_turned(
    turn: float, dx: float, dy: float
) -> None:
    # A property of the scene, not of the frame: the same scene turned and shifted (the
    # 0.1 m cells fall differently on it) stays on its side of the odometry's threshold.
    c, s = np.cos(turn), np.sin(turn)
    for points, low, high in ((CORRIDOR, 0.0, 0.02), (YARD, 0.7, 1.0)):
        moved = points.copy()
        moved[:, 0] = c * points[:, 0] - s * points[:, 1] + dx
        moved[:, 1] = s * points[:, 0] + c * points[:, 1] + dy
        assert low <= horizontal_observability(moved) <= high


def _plan_along_a_corridor(tmp_path: Path, inside: list[Cylinder]) -> Path:
    """A walk down a bare 2.6 m corridor (and `inside`), pose stripped, 0.4 s at 10 Hz, then
    `plan --odometry lidar` on it: the run's folder."""
    walls = [Wall(shape="wall", start=(-2.0, y), end=(14.0, y), thickness=0.15, height=1.4)
             for y in (1.3, -1.3)]  # fmt: skip
    corridor = Scenario(name="corridor", yaw_deg=0.0, target=(11.0, 0.0),
                        obstacles=[*walls, *inside], perception="vlp16")  # fmt: skip
    bag = tmp_path / "corridor"
    record_walk(corridor, load_robot("octopus3"), bag, mode="vlp16", sensors=("vlp16",),
                pose=False, duration_s=0.4)  # fmt: skip
    result = runner.invoke(app, ["plan", str(bag), "--topic", "/velodyne_points", "--target",
                                 "11", "0", "--odometry", "lidar", "--no-bag",
                                 "--out", str(tmp_path / "out")])  # fmt: skip
    assert result.exit_code == 0, result.output
    return tmp_path / "out" / "latest"


def _lines(path: Path) -> list[dict]:  # type: ignore[type-arg]
    return [json.loads(x) for x in path.open()]


def test_a_bare_corridor_walk_is_an_odometry_failure_and_the_robot_stops(tmp_path: Path) -> None:
    run = _plan_along_a_corridor(tmp_path, [])
    frames = _lines(run / "obstacles.jsonl")
    assert frames and all("one direction only" in f["odometry_failure"] for f in frames)
    plans = _lines(run / "plan.jsonl")
    assert plans and all(p["status"] == "stopped" and p["distance_m"] == 0 for p in plans)
    assert not (run / "joints.csv").exists()


def test_the_same_corridor_with_pillars_is_registered(tmp_path: Path) -> None:
    pillars = [Cylinder(x=x, y=0.9 * (-1) ** k, r=0.25, height=1.2)
               for k, x in enumerate((1.5, 3.0, 4.5, 6.0, 7.5, 9.0))]  # fmt: skip
    frames = _lines(_plan_along_a_corridor(tmp_path, pillars) / "obstacles.jsonl")
    assert frames and all(f["odometry_failure"] is None for f in frames)
    assert {f["pose_source"] for f in frames} == {"lidar"}
