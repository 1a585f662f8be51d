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
from octonav.sim.sensing import PRESETS, Sensing, SensorFrame, SensorMode
from octonav.sim.sensors import DepthCamera, Lidar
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


class _Recorder:
    """Writes every sensing frame: both sensors at the robot's pose, /tf, and truth rows."""

    def __init__(self, bag: BagWriter, sensing: Sensing, scenario: Scenario) -> None:
        self.bag = bag
        self.sensing = sensing
        self.scenario = scenario
        self.camera = DepthCamera()
        self.lidar = Lidar()
        self.kinect_mount = load_sensor(PRESETS["kinect"]).extrinsic
        self.lidar_mount = load_sensor(PRESETS["vlp16"]).extrinsic
        self.rows: list[dict[str, Any]] = []
        self.rng = np.random.default_rng(12345)

    def __call__(self, frame: SensorFrame) -> None:
        stamp = EPOCH_S + frame.t
        world = self.sensing.world
        if not self.rows:
            self.bag.tf(
                stamp,
                [
                    ("base_link", CAMERA_FRAME, self.kinect_mount),
                    ("base_link", LIDAR_FRAME, self.lidar_mount),
                ],
                static=True,
            )
        self.bag.tf(stamp, [("odom", "base_link", frame.map_from_base)])
        depth = frame.depth
        if depth is None:
            depth, _ = self.camera.render(
                world, frame.map_from_base @ self.kinect_mount, frame.t, rng=self.rng
            )
        self.bag.depth(
            DEPTH_TOPIC,
            stamp,
            depth,
            self.camera.intrinsics,
            frame_id=CAMERA_FRAME,
            info_topic=INFO_TOPIC,
        )
        scan = frame.scan
        if scan is None:
            scan = self.lidar.scan(
                world, frame.map_from_base @ self.lidar_mount, frame.t, rng=self.rng
            )
        scan = replace(scan, stamp=stamp)
        cloud = as_structured(scan.points(), CLOUD_FIELDS)
        self.bag.pointcloud(POINTS_TOPIC, stamp, cloud, frame_id=LIDAR_FRAME)
        self.bag.velodyne_scan(PACKETS_TOPIC, stamp, encode_scan(scan), frame_id=LIDAR_FRAME)
        pose = frame.map_from_base
        self.rows.append({
            "t": round(frame.t, 6), "stamp": round(stamp, 6),
            "pose": {"x": float(pose[0, 3]), "y": float(pose[1, 3]), "z": float(pose[2, 3]),
                     "yaw": float(np.arctan2(pose[1, 0], pose[0, 0]))},
            "obstacles": world.truth_at(frame.t),
            "circles": [dict(zip(("x", "y", "r", "vx", "vy"), map(float, c), strict=True))
                        for c in self.scenario.circles_at(frame.t)],
        })  # fmt: skip


def record_walk(
    scenario: Scenario,
    robot: RobotConfig,
    out: Path | str,
    *,
    mode: SensorMode = "kinect",
    storage: Storage | None = None,
    seed: int = 0,
) -> RecordingSummary:
    """Walk `scenario` in the closed loop, sensing with `mode`, recording both sensors per frame.

    The bag gets depth Image + CameraInfo, PointCloud2 (x y z intensity ring), VelodyneScan
    packets, /tf odom → base_link (odom = map) and /tf_static base_link → sensors;
    `<stem>.truth.json` beside it holds the world's obstacles in the map frame at every frame.
    """
    out = Path(out)
    fmt = bag_format(out, storage)
    truth_path = out.with_name(f"{out.stem}.truth.json")
    if out.exists():
        raise RecordingError(f"{out}: already exists; choose another --out or remove it")
    sensing = Sensing(build_world(scenario), mode, seed=seed)
    staging = out.parent / f".{out.name}.part"  # written here, renamed when complete
    shutil.rmtree(staging, ignore_errors=True)
    staging.mkdir(parents=True)
    try:
        with BagWriter(staging / out.name, fmt=fmt) as bag:  # type: ignore[arg-type]
            recorder = _Recorder(bag, sensing, scenario)
            sensing.on_frame = recorder
            result = run_closed_loop(scenario, robot, sensing=sensing)
        os.replace(staging / out.name, out)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    truth = {
        "scenario": scenario.name, "frame": "map", "odom_is_map": True, "epoch_s": EPOCH_S,
        "perception": mode, "status": result.status, "ground": scenario.ground,
        "slope_deg": scenario.slope_deg, "bag": out.name, "format": fmt,
        "topics": {"depth": DEPTH_TOPIC, "camera_info": INFO_TOPIC, "points": POINTS_TOPIC,
                   "packets": PACKETS_TOPIC},
        "frames": recorder.rows,
    }  # fmt: skip
    atomic_write_text(truth_path, json.dumps(truth, indent=1))
    return RecordingSummary(out, fmt, truth_path, len(recorder.rows), result.status)


__all__ = ["RecordingError", "RecordingSummary", "bag_format", "record_walk"]
