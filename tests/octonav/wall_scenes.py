"""Walls raycast by octonav's simulator (world + Kinect / VLP-16), with per-point truth."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from octonav.config import load_sensor
from octonav.sim.scenario import Scenario, Wall
from octonav.sim.sensors import DepthCamera, Lidar, pose_matrix
from octonav.sim.world import GROUND_ID, build_world
from perception import Detection, Intrinsics, detect
from perception.points import depth_to_points

PRESET = {"kinect": "kinect-v1", "vlp16": "vlp16"}


@dataclass(frozen=True)
class SimFrame:
    """One frame seen from base_link at the map origin (x forward): detection and truth."""

    detection: Detection
    xyz: np.ndarray  # (N, 3) base_link points, NaN where invalid (pixels for the Kinect)
    truth: np.ndarray  # (N,) obstacle index, GROUND_ID, or < GROUND_ID for no return
    max_bulge_m: float  # the preset's circles.max_bulge_m
    data: np.ndarray  # what detect was given: the depth image or the sensor-frame points
    intrinsics: Intrinsics | None = None

    def truth_xy(self, which: str) -> np.ndarray:
        """x, y of the true ground or obstacle points the grid and range can see."""
        cfg = self.detection.grid
        x, y = self.xyz[:, 0], self.xyz[:, 1]
        nx, ny = cfg.shape
        with np.errstate(invalid="ignore"):
            seen = (
                (x >= cfg.x_min) & (x < cfg.x_min + nx * cfg.resolution)
                & (y >= cfg.y_min) & (y < cfg.y_min + ny * cfg.resolution)
            )  # fmt: skip
        mask = seen & ((self.truth == GROUND_ID) if which == "ground" else (self.truth >= 0))
        return self.xyz[mask, :2].astype(np.float64)


def walls(*segments: tuple[tuple[float, float], tuple[float, float]], height: float = 1.4):
    """Wall obstacles 0.1 m thick from (start, end) pairs (m, map = base_link frame)."""
    return [Wall(shape="wall", start=a, end=b, height=height) for a, b in segments]


def sim_frame(
    obstacles: list, mode: str, *, seed: int = 0, pose: tuple[float, float, float] = (0, 0, 0)
) -> SimFrame:
    """The obstacles seen by the mode's preset from map pose (x, y, yaw rad), noise on (seeded);
    points and circles in base_link."""
    scenario = Scenario(name="walls", start=(0.0, 0.0), yaw_deg=0.0, target=(5.0, 0.0),
                        obstacles=obstacles)  # fmt: skip
    world = build_world(scenario)
    config = load_sensor(PRESET[mode])
    sensor = pose_matrix(pose[0], pose[1], 0.0, pose[2]) @ config.extrinsic
    rng = np.random.default_rng(seed)
    if mode == "kinect":
        camera = DepthCamera(min_m=config.range.min_m, max_m=config.range.max_m)
        depth, index = camera.render(world, sensor, 0.0, rng=rng)
        detection = detect(depth, config, intrinsics=camera.intrinsics)
        xyz = depth_to_points(depth, camera.intrinsics, extrinsic=config.extrinsic)
        return SimFrame(detection, xyz, index.ravel(), config.circles.max_bulge_m, depth,
                        camera.intrinsics)  # fmt: skip
    scan = Lidar().scan(world, sensor, 0.0, rng=rng)
    points = scan.points()
    detection = detect(points, config)
    xyz = points[:, :3] @ config.extrinsic[:3, :3].T.astype(np.float32) + config.extrinsic[:3, 3]
    truth = scan.obstacle[scan.ranges > 0]
    return SimFrame(detection, xyz.astype(np.float32), truth, config.circles.max_bulge_m, points)
