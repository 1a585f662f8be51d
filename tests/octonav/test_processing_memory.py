"""The per-frame pipeline keeps a map-frame memory of obstacles that left the sensor's view."""

from __future__ import annotations

import numpy as np

from octonav.config import load_robot, load_sensor
from octonav.runs.processing import Pipeline
from octonav.sources import Frame

SENSOR_Z = 1.1  # the vlp16 preset's mount height (m)


def _scan(pole_xy: tuple[float, float] | None) -> np.ndarray:
    """A flat floor around the sensor (sensor frame), with a 0.15 m pole if given."""
    g = np.arange(-9.0, 9.0, 0.15)
    x, y = np.meshgrid(g, g)
    floor = np.column_stack([x.ravel(), y.ravel(), np.full(x.size, -SENSOR_Z)])
    parts = [floor]
    if pole_xy is not None:
        a, z = np.meshgrid(
            np.linspace(0, 2 * np.pi, 40, endpoint=False), np.linspace(-1.0, 0.4, 15)
        )
        pole = np.column_stack([pole_xy[0] + 0.15 * np.cos(a.ravel()),
                                pole_xy[1] + 0.15 * np.sin(a.ravel()), z.ravel()])  # fmt: skip
        parts.append(pole)
    points = np.vstack(parts).astype(np.float32)
    return np.column_stack([points, np.zeros(len(points), np.float32)])


def _frame(t: float, robot_x: float, pole_xy: tuple[float, float] | None) -> Frame:
    pose = np.eye(4)
    pose[0, 3] = robot_x
    return Frame(stamp=t, source="test", topic="/points", frame_id="velodyne",
                 points=_scan(pole_xy), pose=pose)  # fmt: skip


def test_memory_keeps_what_left_the_view_and_drops_what_is_gone() -> None:
    pipeline = Pipeline(load_robot(), load_sensor("vlp16"), target=None, memory=True)
    first = pipeline.process(_frame(0.0, 0.0, (5.0, 0.0)))
    assert len(first.obstacles_map) == 1 and first.memory is not None and len(first.memory) == 1
    pole = first.memory[0, :2]
    assert np.hypot(*(pole - [5.0, 0.0])) < 0.1
    # The robot walks 13 m back: the pole is 18 m off, beyond the view's reliable reach.
    away = pipeline.process(_frame(1.0, -13.0, None))
    assert len(away.obstacles_map) == 0
    assert away.memory is not None and len(away.memory) == 1  # remembered
    assert np.allclose(away.memory[0, :2], pole)
    # Back where the pole should be seen, but it is gone: dropped after a few misses.
    results = [pipeline.process(_frame(2.0 + k, 0.0, None)) for k in range(4)]
    assert results[0].memory is not None and len(results[0].memory) == 1
    assert results[-1].memory is not None and len(results[-1].memory) == 0


def test_without_memory_the_planner_sees_only_this_frame() -> None:
    pipeline = Pipeline(load_robot(), load_sensor("vlp16"), target=None)  # the default
    pipeline.process(_frame(0.0, 0.0, (5.0, 0.0)))
    away = pipeline.process(_frame(1.0, -13.0, None))
    assert away.memory is not None and len(away.memory) == 0


def test_plan_cli_with_memory_plans_on_tracked_obstacles(tmp_path) -> None:  # type: ignore[no-untyped-def]
    import json
    from pathlib import Path

    from typer.testing import CliRunner

    from octonav.cli import app

    bag = Path(__file__).resolve().parents[2] / "datasets" / "samples" / "experiment1-kinect.bag"
    result = CliRunner().invoke(
        app,
        ["plan", str(bag), "--target", "0", "8", "--frame", "odom", "--topic",
         "/camera/depth/image_raw", "--config", "kinect-v1", "--memory", "--no-bag",
         "--out", str(tmp_path)],
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    lines = [json.loads(line) for line in (tmp_path / "latest" / "plan.jsonl").open()]
    assert lines and all(len(o) == 5 for line in lines for o in line["obstacles"])  # x y r vx vy
    first = np.array(lines[0]["obstacles"])[:, :2]
    assert np.hypot(*(first - [0.463, 1.338]).T).min() < 0.05  # Table 1's obstacle 1, map frame


def test_a_perception_stop_is_decided_before_the_memory_update() -> None:
    """A stop needs no map: it is decided first, the memory is updated after it as usual."""
    import time

    pipeline = Pipeline(load_robot(), load_sensor("vlp16"), target=(6.0, 0.0), memory=True)
    pipeline.process(_frame(0.0, 0.0, (5.0, 0.0)))  # an ok frame: the memory holds the pole
    remembered_at: list[float] = []
    remember = pipeline.remember

    def timed(*args, **kwargs):  # noqa: ANN002, ANN003, ANN202
        out = remember(*args, **kwargs)
        remembered_at.append(time.monotonic())
        return out

    pipeline.remember = timed  # type: ignore[method-assign]
    raised = _scan((5.0, 0.0))
    raised[:, 2] += 0.6  # the floor 0.6 m off the mount's: no ground, a perception stop
    frame = Frame(stamp=4.0, source="test", topic="/points", frame_id="velodyne",
                  points=raised, pose=np.eye(4))  # fmt: skip
    result = pipeline.process(frame)
    assert result.detection.status != "ok" and result.plan is not None
    assert result.plan.status == "stopped"
    assert remembered_at and result.decided_at < remembered_at[0]
    assert result.memory is not None and len(result.memory) >= 1  # still updated, and kept
    walking = pipeline.process(_frame(8.0, 0.0, (5.0, 0.0)))  # ok again: plans on the map
    assert walking.plan is not None and walking.decided_at > remembered_at[-1]
