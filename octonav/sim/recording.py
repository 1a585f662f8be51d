"""Synthetic recordings: walk a scenario with simulated sensors, write a ROS bag and truth.json."""

from __future__ import annotations

import json
import os
import shutil
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Literal, TypeGuard, get_args

import numpy as np

from octonav.config import RobotConfig, load_sensor
from octonav.runs.closed_loop import run_closed_loop
from octonav.sim.scenario import Scenario
from octonav.sim.sensing import PRESETS, Sensing, SensorMode
from octonav.sim.sensors import DepthCamera, Lidar, pose_matrix
from octonav.sim.world import build_world
from octonav.sinks.atomic import atomic_write_text
from octonav.sinks.bagio import BagWriter, as_structured
from octonav.sources.velodyne_packets import encode_scan

Storage = Literal["sqlite3", "mcap"]
EPOCH_S = 1_700_000_000.0  # bag time of the walk's t = 0 (s since 1970)
DEPTH_TOPIC = "/camera/depth/image_raw"
INFO_TOPIC = "/camera/depth/camera_info"
POINTS_TOPIC = "/velodyne_points"
PACKETS_TOPIC = "/velodyne_packets"
CAMERA_FRAME = "camera_depth_optical_frame"
LIDAR_FRAME = "velodyne"
CLOUD_FIELDS = ("x", "y", "z", "intensity", "ring")


def is_storage(value: object) -> TypeGuard[Storage]:
    """True for a known ROS 2 storage (sqlite3, mcap)."""
    return value in get_args(Storage)


class RecordingError(ValueError):
    """A recording that cannot be made (bad output path, unknown storage)."""


@dataclass(frozen=True)
class RecordingSummary:
    """What was written: bag path and format, truth.json, frame count, how the walk ended."""

    bag: Path
    fmt: str
    truth: Path
    frames: int
    status: str


def bag_format(out: Path, storage: Storage | None) -> str:
    """`.bag` → ros1; otherwise a ROS 2 folder with sqlite3 (default) or mcap storage."""
    if out.suffix == ".bag":
        if storage is not None:
            raise RecordingError(f"{out}: --storage applies to ROS 2 folders, not a .bag")
        return "ros1"
    if storage not in (None, "sqlite3", "mcap"):
        raise RecordingError(f"unknown storage '{storage}' (sqlite3, mcap)")
    return storage or "sqlite3"


RATES_HZ: dict[str, float] = {"kinect": 30.0, "vlp16": 10.0}  # the sensors' real frame rates
SENSORS = tuple(RATES_HZ)


def frame_times(
    end_s: float, sensors: tuple[str, ...], rate_hz: float | None
) -> list[tuple[float, str]]:
    """`(t, sensor)` of every frame from 0 to `end_s`, each sensor at its rate (or `rate_hz`)."""
    events = []
    for sensor in sensors:
        period = 1.0 / (rate_hz or RATES_HZ[sensor])
        count = int(np.floor(end_s / period + 1e-9)) + 1
        events += [(round(k * period, 9), sensor) for k in range(count)]
    return sorted(events)


def trajectory(result: Any, scenario: Scenario) -> tuple[np.ndarray, np.ndarray]:
    """Walked times `(n,)` and positions `(n, 2)` of a closed-loop walk, the start first."""
    times = np.concatenate([[0.0], *[cycle.times for cycle in result.walked]])
    positions = result.walked_path
    keep = np.concatenate([[True], np.diff(times) > 1e-12])  # np.interp wants increasing times
    return times[keep], positions[keep]


class _Recorder:
    """Writes sensor frames at the robot's pose along the walk, /tf, and truth rows."""

    def __init__(self, bag: BagWriter, world: Any, scenario: Scenario, *, pose: bool) -> None:
        self.bag = bag
        self.world = world
        self.scenario = scenario
        self.pose = pose
        self.camera = DepthCamera()
        self.lidar = Lidar()
        self.kinect_mount = load_sensor(PRESETS["kinect"]).extrinsic
        self.lidar_mount = load_sensor(PRESETS["vlp16"]).extrinsic
        self.rows: list[dict[str, Any]] = []
        self.rng = np.random.default_rng(12345)

    def __call__(self, t: float, sensors: list[str], map_from_base: np.ndarray) -> None:
        stamp = EPOCH_S + t
        world = self.world
        if not self.rows:
            self.bag.tf(
                stamp,
                [
                    ("base_link", CAMERA_FRAME, self.kinect_mount),
                    ("base_link", LIDAR_FRAME, self.lidar_mount),
                ],
                static=True,
            )
        if self.pose:
            self.bag.tf(stamp, [("odom", "base_link", map_from_base)])
        if "kinect" in sensors:
            depth, _ = self.camera.render(world, map_from_base @ self.kinect_mount, t, rng=self.rng)
            self.bag.depth(DEPTH_TOPIC, stamp, depth, self.camera.intrinsics,
                           frame_id=CAMERA_FRAME, info_topic=INFO_TOPIC)  # fmt: skip
        if "vlp16" in sensors:
            scan = self.lidar.scan(world, map_from_base @ self.lidar_mount, t, rng=self.rng)
            scan = replace(scan, stamp=stamp)
            cloud = as_structured(scan.points(), CLOUD_FIELDS)
            self.bag.pointcloud(POINTS_TOPIC, stamp, cloud, frame_id=LIDAR_FRAME)
            self.bag.velodyne_scan(PACKETS_TOPIC, stamp, encode_scan(scan), frame_id=LIDAR_FRAME)
        pose = map_from_base
        self.rows.append({
            "t": round(t, 6), "stamp": round(stamp, 6), "sensors": sensors,
            "pose": {"x": float(pose[0, 3]), "y": float(pose[1, 3]), "z": float(pose[2, 3]),
                     "yaw": float(np.arctan2(pose[1, 0], pose[0, 0]))},
            "obstacles": world.truth_at(t),
            "circles": [dict(zip(("x", "y", "r", "vx", "vy"), map(float, c), strict=True))
                        for c in self.scenario.circles_at(t)],
        })  # fmt: skip


def record_walk(
    scenario: Scenario,
    robot: RobotConfig,
    out: Path | str,
    *,
    mode: SensorMode = "kinect",
    storage: Storage | None = None,
    seed: int = 0,
    rate_hz: float | None = None,
    sensors: tuple[str, ...] = SENSORS,
    pose: bool = True,
    duration_s: float | None = None,
) -> RecordingSummary:
    """Walk `scenario` in the closed loop, sensing with `mode`, then record the walk.

    Each of `sensors` is recorded at its real rate (VLP-16 10 Hz, Kinect 30 Hz) or at
    `rate_hz`, at the robot's pose along the walked path at that instant, for the whole walk
    (or its first `duration_s`). The bag gets depth Image + CameraInfo, PointCloud2
    (x y z intensity ring), VelodyneScan packets, /tf odom → base_link (odom = map; left out
    with `pose=False`) and /tf_static base_link → sensors; `<stem>.truth.json` beside it holds
    the world's obstacles in the map frame and the robot pose at every frame.
    """
    out = Path(out)
    fmt = bag_format(out, storage)
    truth_path = out.with_name(f"{out.stem}.truth.json")
    if out.exists():
        raise RecordingError(f"{out}: already exists; choose another --out or remove it")
    unknown = sorted(set(sensors) - set(SENSORS))
    if unknown or not sensors:
        raise RecordingError(f"--sensors: unknown {unknown or 'none'} (kinect, vlp16)")
    if rate_hz is not None and not (0.0 < rate_hz <= 1000.0):
        raise RecordingError(f"--rate-hz must lie in (0, 1000], got {rate_hz}")
    world = build_world(scenario)
    sensing = Sensing(world, mode, seed=seed)
    result = run_closed_loop(scenario, robot, sensing=sensing)
    times, positions = trajectory(result, scenario)
    end_s = float(times[-1]) if duration_s is None else min(float(times[-1]), duration_s)
    staging = out.parent / f".{out.name}.part"  # written here, renamed when complete
    shutil.rmtree(staging, ignore_errors=True)
    staging.mkdir(parents=True)
    events = frame_times(end_s, tuple(sensors), rate_hz)
    try:
        with BagWriter(staging / out.name, fmt=fmt) as bag:  # type: ignore[arg-type]
            recorder = _Recorder(bag, world, scenario, pose=pose)
            i = 0
            while i < len(events):  # frames of both sensors at one instant share a pose
                t = events[i][0]
                group = [s for tt, s in events[i:] if tt == t]
                x, y = np.interp(t, times, positions[:, 0]), np.interp(t, times, positions[:, 1])
                recorder(t, group, pose_matrix(x, y, world.ground_height(x, y), scenario.yaw))
                i += len(group)
        os.replace(staging / out.name, out)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    truth = {
        "scenario": scenario.name, "frame": "map", "odom_is_map": True, "epoch_s": EPOCH_S,
        "perception": mode, "status": result.status, "ground": scenario.ground,
        "slope_deg": scenario.slope_deg, "bag": out.name, "format": fmt,
        "rates_hz": {s: rate_hz or RATES_HZ[s] for s in sensors}, "pose_recorded": pose,
        "walk_s": float(times[-1]), "recorded_s": end_s,
        "topics": {"depth": DEPTH_TOPIC, "camera_info": INFO_TOPIC, "points": POINTS_TOPIC,
                   "packets": PACKETS_TOPIC},
        "frames": recorder.rows,
    }  # fmt: skip
    atomic_write_text(truth_path, json.dumps(truth, indent=1))
    return RecordingSummary(out, fmt, truth_path, len(recorder.rows), result.status)


__all__ = [
    "RATES_HZ",
    "RecordingError",
    "RecordingSummary",
    "bag_format",
    "frame_times",
    "record_walk",
]
