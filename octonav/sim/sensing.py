"""Closed-loop sensing: simulated sensor → perception.detect → map frame → tracks and memory."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal, TypeGuard, get_args

import numpy as np
from numpy.typing import NDArray

from octonav.config import RobotConfig, load_sensor
from octonav.runs.safety import perception_failure
from octonav.sim.scenario import Scenario
from octonav.sim.sensors import DepthCamera, Lidar, LidarScan, pose_matrix
from octonav.sim.world import World, build_world
from perception import Detection, PerceptionConfig, detect
from perception.matching import match_centres
from perception.memory import ObstacleMemory, ViewLimits, observe, static_config_for
from perception.tracking import TrackerConfig

SensorMode = Literal["kinect", "vlp16"]
PRESETS: dict[str, str] = {"kinect": "kinect-v1", "vlp16": "vlp16"}
MATCH_GATE_M = 0.5  # a detected circle further than this from every true one is unmatched


def is_sensor_mode(value: object) -> TypeGuard[SensorMode]:
    """True for a known sensing mode (kinect, vlp16)."""
    return value in get_args(SensorMode)


class SensingError(ValueError):
    """An unknown sensing mode or an impossible set-up."""


@dataclass(frozen=True)
class SensorFrame:
    """One simulated frame: the robot pose, the raw data, and what perception made of it."""

    t: float  # s
    map_from_base: NDArray[np.float64]  # 4×4
    depth: NDArray[np.float32] | None  # (H, W) m, Kinect
    scan: LidarScan | None  # VLP-16
    detection: Detection
    circles: NDArray[np.float64]  # (M, 3) detected circles in the map frame


# Kinect 1 m high, pitched 20° down: the view's lower edge meets 0.1 m high at ~1.0 m ahead, and
# depth ends at 4 m; VLP-16: all round, its −15° ring meets the ground 4 m out, +15° clears 1.5 m.
KINECT_VIEW = ViewLimits(
    near_edge_m=0.8, far_edge_m=3.6, half_fov_deg=26.5, sigma_m=0.02, sigma_per_m2=0.01
)
VLP16_VIEW = ViewLimits(
    near_edge_m=0.6, far_edge_m=15.0, half_fov_deg=180.0, sigma_m=0.03, sigma_per_m2=0.001
)


def circles_to_map(
    circles: NDArray[np.float64], map_from_base: NDArray[np.float64]
) -> NDArray[np.float64]:
    """(M, 3) base_link circles x y r → map frame (the robot stands level)."""
    xy = circles[:, :2] @ map_from_base[:2, :2].T + map_from_base[:2, 3]
    return np.column_stack([xy, circles[:, 2]])


class Sensing:
    """Perception in the loop: call it with the robot's pose, get remembered map-frame circles."""

    def __init__(
        self,
        world: World,
        mode: SensorMode,
        *,
        config: PerceptionConfig | None = None,
        tracker: TrackerConfig | None = None,
        seed: int = 0,
        frames_per_cycle: int | None = None,
        on_frame: Callable[[SensorFrame], None] | None = None,
    ) -> None:
        if mode not in PRESETS:
            raise SensingError(f"unknown sensing mode '{mode}' (kinect, vlp16)")
        self.world = world
        self.mode = mode
        self.config = config or load_sensor(PRESETS[mode])
        self.extrinsic = self.config.extrinsic  # base_link ← sensor data frame
        self.camera = DepthCamera(min_m=self.config.range.min_m, max_m=self.config.range.max_m)
        self.lidar = Lidar()
        self.view = KINECT_VIEW if mode == "kinect" else VLP16_VIEW
        # The map every run keeps (plan, live): tracks, and wall chains in a static layer.
        self.tracker = ObstacleMemory(tracker, static_config_for(self.config))
        self.rng = np.random.default_rng(seed)
        self.frames_per_cycle = frames_per_cycle or 1
        if self.frames_per_cycle < 1:
            raise SensingError(f"frames_per_cycle must be ≥ 1, got {self.frames_per_cycle}")
        self.on_frame = on_frame
        self.frame_count = 0
        self.last_t = 0.0
        # Why the latest frame cannot be planned on (perception not `ok`), else None: the
        # closed loop stops that plan cycle. `failures` counts such frames by reason.
        self.failure: str | None = None
        self.failures: dict[str, int] = {}
        self._last_pose: tuple[float, float, float, float] | None = None  # x, y, yaw, t

    def sense(self, x: float, y: float, yaw: float, t: float) -> SensorFrame:
        """One frame from the robot at map (x, y, yaw) at time t (s), through perception.detect."""
        base = pose_matrix(x, y, self.world.ground_height(x, y), yaw)
        sensor = base @ self.extrinsic
        depth: NDArray[np.float32] | None = None
        scan: LidarScan | None = None
        if self.mode == "kinect":
            depth, _ = self.camera.render(self.world, sensor, t, rng=self.rng)
            detection = detect(depth, self.config, intrinsics=self.camera.intrinsics)
        else:
            scan = self.lidar.scan(self.world, sensor, t, rng=self.rng)
            detection = detect(scan.points(), self.config)
        circles = circles_to_map(
            np.asarray(detection.circles, dtype=np.float64).reshape(-1, 3), base
        )
        return SensorFrame(t, base, depth, scan, detection, circles)

    def __call__(self, x: float, y: float, yaw: float, t: float) -> NDArray[np.float64]:
        """Map-frame circles `(M, 5)` x y r vx vy: tracks of this and earlier frames.

        The sensor keeps running while the robot walks a cycle: besides the frame at (x, y, t),
        `frames_per_cycle − 1` frames are taken at poses interpolated along the straight line
        walked since the previous call (a plan cycle walks one direction).
        """
        out = np.zeros((0, 5))
        for fx, fy, fyaw, ft in self._poses(x, y, yaw, t):
            out = self._update(self.sense(fx, fy, fyaw, ft), fyaw)
        self._last_pose = (x, y, yaw, t)
        self.last_t = t
        return out

    def _poses(
        self, x: float, y: float, yaw: float, t: float
    ) -> list[tuple[float, float, float, float]]:
        if self._last_pose is None or t <= self._last_pose[3]:
            return [(x, y, yaw, t)]
        x0, y0, yaw0, t0 = self._last_pose
        n = self.frames_per_cycle
        turn = (yaw - yaw0 + np.pi) % (2.0 * np.pi) - np.pi
        return [
            (
                x0 + (x - x0) * k / n,
                y0 + (y - y0) * k / n,
                yaw0 + turn * k / n,
                t0 + (t - t0) * k / n,
            )
            for k in range(1, n + 1)
        ]

    def _update(self, frame: SensorFrame, yaw: float) -> NDArray[np.float64]:
        if self.on_frame is not None:
            self.on_frame(frame)
        self.frame_count += 1
        self.failure = perception_failure(frame.detection)
        if self.failure is not None:
            key = frame.detection.status
            self.failures[key] = self.failures.get(key, 0) + 1
        sensor_xy = (frame.map_from_base @ self.extrinsic)[:2, 3]
        return observe(self.tracker, self.view, frame.circles, sensor_xy, yaw, frame.t)

    def report(self, truth: NDArray[np.float64] | None = None) -> dict[str, Any]:
        """summary.json's perception block: final memory vs truth circles (map frame)."""
        detected = self.tracker.tracked()[:, :3]
        if truth is None:
            truth = (
                np.vstack([o.circles_at(self.last_t) for o in self.world.obstacles])
                if self.world.obstacles
                else np.zeros((0, 3))
            )
        return match_report(detected, np.asarray(truth, dtype=np.float64)[:, :3])


def match_report(
    detected: NDArray[np.float64], truth: NDArray[np.float64], *, gate_m: float = MATCH_GATE_M
) -> dict[str, Any]:
    """Pair detected and true circles (nearest first, within the gate); centre and radius errors."""
    match = match_centres(detected, truth, gate_m)
    centre = match.distance_m
    radius = np.abs(detected[match.pairs[:, 0], 2] - truth[match.pairs[:, 1], 2])

    def stats(values: NDArray[np.float64]) -> dict[str, float | None]:
        if values.size == 0:
            return {"median": None, "max": None}
        return {"median": round(float(np.median(values)), 4), "max": round(float(values.max()), 4)}

    def rows(c: NDArray[np.float64]) -> list[dict[str, float]]:
        return [
            {"x": round(float(a), 4), "y": round(float(b), 4), "r": round(float(r), 4)}
            for a, b, r in c[:, :3]
        ]

    return {
        "detected": rows(detected),
        "truth": rows(truth),
        "matched": len(match.pairs),
        "centre_error_m": stats(centre),
        "radius_error_m": stats(radius),
    }


def make_sensing(
    scenario: Scenario, mode: SensorMode, robot: RobotConfig, *, seed: int = 0
) -> Sensing:
    """Sensing for the closed loop: the scenario's world seen by the Kinect or the VLP-16 preset."""
    del robot  # the mount comes from the perception preset (datasets/sensors), shared with `plan`
    return Sensing(build_world(scenario), mode, seed=seed)


__all__ = [
    "KINECT_VIEW",
    "PRESETS",
    "VLP16_VIEW",
    "SensorFrame",
    "Sensing",
    "SensingError",
    "ViewLimits",
    "circles_to_map",
    "make_sensing",
    "match_report",
]
