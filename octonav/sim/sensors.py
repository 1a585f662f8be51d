"""Simulated sensors: a Kinect V1 depth camera and a Velodyne VLP-16, raycast into a `World`."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from octonav.sim.world import NO_HIT, World
from perception import Intrinsics

# VLP-16 laser elevations (deg) by laser id, i.e. in firing order within one sequence.
VLP16_ELEVATIONS_DEG = (-15, 1, -13, 3, -11, 5, -9, 7, -7, 9, -5, 11, -3, 13, -1, 15)
VLP16_LASER_DT_S = 2.304e-6  # between two lasers of one firing sequence
VLP16_SEQUENCE_DT_S = 55.296e-6  # between two firing sequences (two per data block)


class SensorError(ValueError):
    """An impossible sensor set-up or pose."""


def pose_matrix(x: float, y: float, z: float, yaw: float) -> NDArray[np.float64]:
    """4×4 map ← base_link for a level robot at (x, y, z) (m) turned by yaw (rad)."""
    c, s = np.cos(yaw), np.sin(yaw)
    out = np.eye(4)
    out[:2, :2] = [[c, -s], [s, c]]
    out[:3, 3] = (x, y, z)
    return out


def _check_pose(pose: NDArray[np.float64], what: str) -> NDArray[np.float64]:
    pose = np.asarray(pose, dtype=np.float64)
    if pose.shape != (4, 4) or not np.isfinite(pose).all():
        raise SensorError(f"{what}: expected a finite 4×4 pose, got shape {pose.shape}")
    return pose


@dataclass(frozen=True)
class DepthCamera:
    """Kinect V1: 640×480 pinhole, 57°×43° field of view, valid depth 0.8–4.0 m, noise σ = k·z²."""

    width: int = 640
    height: int = 480
    hfov_deg: float = 57.0
    vfov_deg: float = 43.0
    min_m: float = 0.8
    max_m: float = 4.0
    noise_k: float = 1.425e-3  # σ_z = k·z² (1/m): Khoshelham & Elberink 2012, 1.4 mm at 1 m
    quantum_m: float = 0.001  # depth resolution of the 16UC1 mm image
    rate_hz: float = 30.0

    def __post_init__(self) -> None:
        if not (0.0 < self.min_m < self.max_m):
            raise SensorError(
                f"depth camera: need 0 < min_m < max_m, got {self.min_m}, {self.max_m}"
            )
        if not (0.0 < self.hfov_deg < 180.0 and 0.0 < self.vfov_deg < 180.0):
            raise SensorError("depth camera: fields of view must lie in (0°, 180°)")

    @property
    def intrinsics(self) -> Intrinsics:
        """Pinhole intrinsics from the field of view; pixel (u, v) is centred at integer u, v."""
        fx = self.width / 2.0 / np.tan(np.radians(self.hfov_deg) / 2.0)
        fy = self.height / 2.0 / np.tan(np.radians(self.vfov_deg) / 2.0)
        return Intrinsics(
            self.width,
            self.height,
            float(fx),
            float(fy),
            (self.width - 1) / 2.0,
            (self.height - 1) / 2.0,
        )

    def ray_directions(self) -> NDArray[np.float32]:
        """(H·W, 3) optical-frame directions with unit z: the ray parameter is the z-depth."""
        k = self.intrinsics
        u, v = np.meshgrid(np.arange(self.width), np.arange(self.height))
        x = (u - k.cx) / k.fx
        y = (v - k.cy) / k.fy
        return np.column_stack([x.ravel(), y.ravel(), np.ones(x.size)]).astype(np.float32)

    def render(
        self,
        world: World,
        map_from_optical: NDArray[np.float64],
        t: float,
        *,
        rng: np.random.Generator | None = None,
    ) -> tuple[NDArray[np.float32], NDArray[np.int32]]:
        """Depth image (H, W) in metres (0 = no reading) and the obstacle index hit per pixel."""
        pose = _check_pose(map_from_optical, "depth camera pose")
        directions = self.ray_directions() @ pose[:3, :3].T.astype(np.float32)
        hit = world.cast(pose[:3, 3], directions, t)
        depth = hit.t_hit.astype(np.float64)
        if rng is not None:
            depth = depth + rng.standard_normal(depth.shape) * self.noise_k * np.square(
                np.where(np.isfinite(depth), depth, 0.0)
            )
        depth = np.round(depth / self.quantum_m) * self.quantum_m
        valid = np.isfinite(depth) & (depth >= self.min_m) & (depth <= self.max_m)
        image = np.where(valid, depth, 0.0).astype(np.float32)
        index = np.where(valid, hit.obstacle, NO_HIT).astype(np.int32)
        return image.reshape(self.height, self.width), index.reshape(self.height, self.width)

    def points(self, depth: NDArray[np.float32]) -> NDArray[np.float32]:
        """Back-projected (N, 3) optical-frame points of the valid pixels of `depth` (m)."""
        if depth.shape != (self.height, self.width):
            raise SensorError(f"depth image {depth.shape} is not {self.height}×{self.width}")
        flat = depth.ravel()
        valid = flat > 0.0
        return (self.ray_directions()[valid] * flat[valid, None]).astype(np.float32)


@dataclass(frozen=True)
class LidarScan:
    """One VLP-16 revolution: ranges (F firings × 16 lasers, 0 = no return) at known angles."""

    stamp: float  # s, time of the first firing
    azimuth_deg: NDArray[np.float64]  # (F, 16) clockwise from +x, as in the packets
    ranges: NDArray[np.float32]  # (F, 16) m
    intensity: NDArray[np.uint8]  # (F, 16) calibrated reflectivity 0..255
    obstacle: NDArray[np.int32]  # (F, 16) obstacle index hit (world truth)
    times: NDArray[np.float64]  # (F, 16) s after `stamp`

    def points(self) -> NDArray[np.float32]:
        """(N, 5) sensor-frame x y z intensity ring of the returns (ring 0 = lowest laser)."""
        elevation = np.radians(np.asarray(VLP16_ELEVATIONS_DEG, dtype=np.float64))[None, :]
        azimuth = np.radians(self.azimuth_deg)
        r = self.ranges.astype(np.float64)
        xyz = np.stack(
            [
                r * np.cos(elevation) * np.cos(azimuth),
                -r * np.cos(elevation) * np.sin(azimuth),
                r * np.sin(elevation) * np.ones_like(azimuth),
            ],
            axis=-1,
        )
        ring = np.broadcast_to(np.argsort(np.argsort(VLP16_ELEVATIONS_DEG)), r.shape)
        valid = r > 0.0
        return np.column_stack([xyz[valid], self.intensity[valid], ring[valid]]).astype(np.float32)


@dataclass(frozen=True)
class Lidar:
    """Velodyne VLP-16: 16 lasers −15°..+15°, 0.2° azimuth steps at 10 Hz, 100 m, σ ≈ 2 cm."""

    rate_hz: float = 10.0
    azimuth_step_deg: float = 0.2  # per firing sequence at 600 rpm
    min_m: float = 0.4
    max_m: float = 100.0
    noise_m: float = 0.02  # range noise σ
    ground_reflectivity: float = 30.0
    obstacle_reflectivity: float = 90.0

    def __post_init__(self) -> None:
        if not (0.0 < self.min_m < self.max_m):
            raise SensorError(f"lidar: need 0 < min_m < max_m, got {self.min_m}, {self.max_m}")
        if round(360.0 / self.azimuth_step_deg) % 2:
            raise SensorError("lidar: a revolution must hold an even number of firing sequences")

    @property
    def firings(self) -> int:
        """Firing sequences per revolution (1800 at 0.2°)."""
        return int(round(360.0 / self.azimuth_step_deg))

    def angles(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Azimuth (deg, (F, 16)) and time after the scan start (s, (F, 16)) of every laser shot.

        Each data block holds two firing sequences; its azimuth is that of the first, and a laser's
        azimuth is interpolated by its firing time across the block, as decoders do.
        """
        f = np.arange(self.firings)[:, None]
        k = np.arange(16)[None, :]
        block_az = (f // 2) * 2.0 * self.azimuth_step_deg
        offset_s = (f % 2) * VLP16_SEQUENCE_DT_S + k * VLP16_LASER_DT_S
        azimuth = block_az + 2.0 * self.azimuth_step_deg * offset_s / (2.0 * VLP16_SEQUENCE_DT_S)
        times = (f // 2) * 2.0 * VLP16_SEQUENCE_DT_S + offset_s
        return np.asarray(azimuth, dtype=np.float64), np.asarray(times, dtype=np.float64)

    def scan(
        self,
        world: World,
        map_from_sensor: NDArray[np.float64],
        t: float,
        *,
        rng: np.random.Generator | None = None,
    ) -> LidarScan:
        """One revolution seen from `map_from_sensor` at time t (s), the pose held for the scan."""
        pose = _check_pose(map_from_sensor, "lidar pose")
        azimuth, times = self.angles()
        elevation = np.radians(np.asarray(VLP16_ELEVATIONS_DEG, dtype=np.float64))[None, :]
        a = np.radians(azimuth)
        directions = np.stack(
            [
                np.cos(elevation) * np.cos(a),
                -np.cos(elevation) * np.sin(a),
                np.sin(elevation) * np.ones_like(a),
            ],
            axis=-1,
        ).reshape(-1, 3)
        hit = world.cast(pose[:3, 3], directions @ pose[:3, :3].T, t)
        r = hit.t_hit.astype(np.float64)
        if rng is not None:
            r = r + rng.standard_normal(r.shape) * self.noise_m
        valid = np.isfinite(r) & (r >= self.min_m) & (r <= self.max_m)
        world_dirs = directions @ pose[:3, :3].T
        cos_incidence = np.abs(np.sum(hit.normal * world_dirs, axis=1))
        base = np.where(hit.obstacle >= 0, self.obstacle_reflectivity, self.ground_reflectivity)
        intensity = np.where(
            valid, np.clip(np.round(base * (0.3 + 0.7 * cos_incidence)), 1, 255), 0
        )
        shape = azimuth.shape
        return LidarScan(
            stamp=t,
            azimuth_deg=azimuth,
            ranges=np.where(valid, r, 0.0).astype(np.float32).reshape(shape),
            intensity=intensity.astype(np.uint8).reshape(shape),
            obstacle=np.where(valid, hit.obstacle, NO_HIT).astype(np.int32).reshape(shape),
            times=times,
        )


__all__ = [
    "VLP16_ELEVATIONS_DEG",
    "DepthCamera",
    "Lidar",
    "LidarScan",
    "SensorError",
    "pose_matrix",
]
