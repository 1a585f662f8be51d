"""Fail-safe motion: a plan cycle whose perception is not `ok` stops; it walks again after."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from octonav.config import load_robot
from octonav.runs.closed_loop import run_closed_loop
from octonav.runs.live.motion_commands import plan_command
from octonav.runs.processing import Pipeline
from octonav.runs.safety import STOPPED, perception_failure
from octonav.sim.scenario import load_scenario
from octonav.sim.sensing import Sensing, SensorFrame
from octonav.sim.sensors import pose_matrix
from octonav.sim.world import build_world
from octonav.sinks.bagio import pose_matrix as pose4
from octonav.sinks.walk_report import write_walk
from octonav.sources import Frame
from perception import detect

COVERED, RAISED = "covered", "raised"
# The sensor sits this much higher than its mount says (the case): the ground is then
# outside the mount's limits, which the ground check reports as `no_ground`.
RAISE_M = 0.6


class FaultySensing(Sensing):
    """Kinect sensing whose frames fail on chosen calls: a covered lens, a mount 0.6 m off."""

    def __init__(self, faults: dict[int, str], **kwargs: object) -> None:
        super().__init__(build_world(load_scenario("experiment1")), "kinect", **kwargs)  # type: ignore[arg-type]
        self.faults = faults
        self.calls = 0

    def sense(self, x: float, y: float, yaw: float, t: float) -> SensorFrame:
        fault = self.faults.get(self.calls)
        self.calls += 1
        if fault is None:
            return super().sense(x, y, yaw, t)
        base = pose_matrix(x, y, self.world.ground_height(x, y), yaw)
        if fault == RAISED:  # the sensor sits higher than the mount the config says
            z = self.world.ground_height(x, y) + RAISE_M
            lifted = pose_matrix(x, y, z, yaw) @ self.extrinsic
            depth, _ = self.camera.render(self.world, lifted, t, rng=self.rng)
        else:  # something covers the lens: no valid pixel
            depth = np.full((self.camera.intrinsics.height, self.camera.intrinsics.width),
                            np.nan, dtype=np.float32)  # fmt: skip
        detection = detect(depth, self.config, intrinsics=self.camera.intrinsics)
        return SensorFrame(t, base, depth, None, detection, np.zeros((0, 3)))


def test_closed_loop_stops_on_each_failed_cycle_and_walks_again(tmp_path: Path) -> None:
    """Covered on cycles 2-3, mount 0.6 m off on 6: three stops in place, then the target."""
    scenario = load_scenario("experiment1")
    robot = load_robot()
    faults = {2: COVERED, 3: COVERED, 6: RAISED}
    sensing = FaultySensing(faults)
    result = run_closed_loop(scenario, robot, sensing=sensing)
    assert result.reached and not result.collided
    assert [s["after"] for s in result.stops] == [2, 2, 4]
    assert [s["reason"].split(":")[0] for s in result.stops] == [
        "perception empty", "perception empty", "perception no_ground"]  # fmt: skip
    for stop in result.stops:  # it stood where the last walked cycle ended
        assert np.allclose([stop["x"], stop["y"]], result.path[stop["after"]])
    write_walk(result, tmp_path, yaw=scenario.yaw)
    lines = [json.loads(line) for line in (tmp_path / "plan.jsonl").read_text().splitlines()]
    statuses = [line["status"] for line in lines]
    assert statuses[2:4] == [STOPPED, STOPPED] and statuses[6] == STOPPED
    assert statuses.count(STOPPED) == 3 and statuses.count("walking") == len(result.plans)
    assert all(line["distance_m"] == 0.0 for line in lines if line["status"] == STOPPED)
    times = [line["t"] for line in lines]
    assert times == sorted(times)
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["perception_stops"] == 3 and sum(summary["stop_reasons"].values()) == 3


def test_perception_that_never_recovers_ends_stopped() -> None:
    """A lens covered for good: the walk ends `stopped` where it began, never walked blind."""
    scenario = load_scenario("experiment1").model_copy(update={"max_cycles": 5})
    sensing = FaultySensing(dict.fromkeys(range(100), COVERED))
    result = run_closed_loop(scenario, load_robot(), sensing=sensing)
    assert result.status == STOPPED and len(result.stops) == 5 and not result.plans
    assert np.allclose(result.path, [scenario.start]) and "perception empty" in result.reason


def _frame(points: np.ndarray, stamp: float, pose: np.ndarray | None = None) -> Frame:
    return Frame(stamp=stamp, source="test", topic="/points", frame_id="lidar",
                 points=points.astype(np.float32), extrinsic=pose4(0, 0, 0, z=0.6),
                 pose=pose)  # fmt: skip


def _scene(drop: float = 0.0) -> np.ndarray:
    """Flat ground 0.6 m (+ drop) below the sensor, nothing else."""
    rng = np.random.default_rng(0)
    g = rng.uniform(-6, 6, (8000, 2))
    g = g[np.hypot(*g.T) > 1.0]
    return np.c_[g, -0.6 - drop + rng.normal(0, 0.01, len(g))]


@pytest.mark.parametrize(
    ("points", "status"),
    [
        (np.full((500, 3), np.nan), "empty"),
        (np.zeros((0, 3)), "empty"),
        (_scene(drop=RAISE_M), "no_ground"),
    ],  # fmt: skip
    ids=["all-nan", "no-points", "ground-outside-mount-limits"],
)
def test_pipeline_stops_when_perception_is_not_ok(points: np.ndarray, status: str) -> None:
    """The defect: `no_ground` / `empty` frames walked 0.75 m; now `stopped`, nothing walked."""
    pipeline = Pipeline(load_robot(), _vlp16(), (3.0, 0.0))
    result = pipeline.process(_frame(points, 1.0))
    assert result.detection.status == status
    assert result.plan.status == STOPPED and result.motion is None
    line = Pipeline.plan_record(result)
    assert line["status"] == STOPPED and line["distance_m"] == 0.0 and line["path"] == []
    assert line["reason"].startswith(f"perception {status}") and line["perception"] == status
    command = plan_command(line)
    assert command["command"] == "stop" and command["source"] == "perception"
    assert status in command["reason"]
    # perception recovers: the next cycle walks
    again = pipeline.process(_frame(_scene(), 2.0))
    assert again.plan.status == "walking" and again.plan.distance_m > 0


def test_pipeline_stops_on_stale_frame_and_lost_odometry() -> None:
    """A frame older than the last one, or without a pose after poses: stopped."""
    pipeline = Pipeline(load_robot(), _vlp16(), (3.0, 0.0))
    assert pipeline.process(_frame(_scene(), 5.0, pose4(0, 0, 0))).plan.status == "walking"
    stale = pipeline.process(_frame(_scene(), 4.0, pose4(0, 0, 0))).plan
    assert stale.status == STOPPED and stale.reason.startswith("stale frame")
    lost = pipeline.process(_frame(_scene(), 6.0)).plan
    assert lost.status == STOPPED and lost.reason.startswith("odometry lost")
    assert pipeline.process(_frame(_scene(), 7.0, pose4(0, 0, 0))).plan.status == "walking"


def test_failure_reasons() -> None:
    class D:
        status, message = "no_ground", "no plane within the tilt/height limits"

    assert perception_failure(D()) == "perception no_ground: no plane within the tilt/height limits"
    D.status = "ok"
    assert perception_failure(D()) is None


def _vlp16():  # noqa: ANN202
    from octonav.config import load_sensor

    return load_sensor("vlp16")


def test_missing_frame_stops_the_closed_loop() -> None:
    """A sensing that got no frame this cycle (its `failure` says so): stopped, then walks on."""
    scenario = load_scenario("experiment1")

    class Dropout:
        """Ideal circles, but no frame on calls 1 and 2."""

        def __init__(self) -> None:
            self.calls = 0
            self.failure: str | None = None

        def __call__(self, x: float, y: float, yaw: float, t: float) -> np.ndarray:
            self.failure = "no frame this cycle" if self.calls in (1, 2) else None
            self.calls += 1
            return scenario.circles_at(t)

        def report(self, truth: np.ndarray) -> dict[str, object]:
            return {}

    result = run_closed_loop(scenario, load_robot(), sensing=Dropout())
    assert result.reached and [s["reason"] for s in result.stops] == ["no frame this cycle"] * 2
    assert [s["after"] for s in result.stops] == [1, 1]
