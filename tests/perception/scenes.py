"""Synthetic sensor frames by Open3D raycasting: cylinders, boxes and walls on a ground plane."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import open3d as o3d

from perception import Intrinsics

CPU = o3d.core.Device("CPU:0")  # Open3D's default device (its stubs make `device` required)


@dataclass
class Scene:
    """Meshes in base_link (x forward, y left, z up), ground through the origin."""

    slope_deg: float = 0.0
    ground_size_m: float = 60.0
    meshes: list[o3d.geometry.TriangleMesh] = field(default_factory=list)

    def ground_z(self, x: float) -> float:
        """Ground height (m) at x for a slope rising along +x."""
        return float(np.tan(np.radians(self.slope_deg)) * x)

    def add_cylinder(self, x: float, y: float, r: float, height: float = 1.2) -> Scene:
        """A vertical cylinder of radius r (m) standing on the ground."""
        mesh = o3d.geometry.TriangleMesh.create_cylinder(radius=r, height=height, resolution=96)
        mesh.translate((x, y, self.ground_z(x) + height / 2 - 0.05))
        self.meshes.append(mesh)
        return self

    def add_box(self, x: float, y: float, size: tuple[float, float, float], yaw_deg: float = 0.0):
        """A box of length × width × height (m) centred on (x, y), on the ground."""
        length, width, height = size
        mesh = o3d.geometry.TriangleMesh.create_box(length, width, height)
        mesh.translate((-length / 2, -width / 2, 0.0))
        rot = o3d.geometry.get_rotation_matrix_from_xyz((0.0, 0.0, np.radians(yaw_deg)))
        mesh.rotate(rot, center=(0.0, 0.0, 0.0))
        mesh.translate((x, y, self.ground_z(x) - 0.05))
        self.meshes.append(mesh)
        return self

    def add_wall(
        self, start: tuple[float, float], end: tuple[float, float], thickness=0.2, height=1.5
    ):
        """A wall between two ground points (m)."""
        (x0, y0), (x1, y1) = start, end
        length = float(np.hypot(x1 - x0, y1 - y0))
        yaw = float(np.degrees(np.arctan2(y1 - y0, x1 - x0)))
        return self.add_box((x0 + x1) / 2, (y0 + y1) / 2, (length, thickness, height), yaw)

    def raycasting(self) -> o3d.t.geometry.RaycastingScene:
        """The scene with the ground as geometry 0."""
        size = self.ground_size_m
        ground = o3d.geometry.TriangleMesh.create_box(size, size, 0.01)
        ground.translate((-size / 2, -size / 2, -0.01))
        rot = o3d.geometry.get_rotation_matrix_from_xyz((0.0, -np.radians(self.slope_deg), 0.0))
        ground.rotate(rot, center=(0.0, 0.0, 0.0))
        scene = o3d.t.geometry.RaycastingScene()
        for mesh in [ground, *self.meshes]:
            scene.add_triangles(o3d.t.geometry.TriangleMesh.from_legacy(mesh))
        return scene


def lidar_scan(
    scene: Scene,
    *,
    height_m: float = 1.1,
    rings: int = 16,
    fov_deg: tuple[float, float] = (-15.0, 15.0),
    columns: int = 1800,
    noise_m: float = 0.005,
    max_range_m: float = 60.0,
    seed: int = 0,
) -> tuple[np.ndarray, np.ndarray]:
    """A spinning-LiDAR scan in the sensor frame `(N, 3)` float32 and each point's geometry id."""
    elev = np.radians(np.linspace(fov_deg[0], fov_deg[1], rings))
    azim = np.linspace(-np.pi, np.pi, columns, endpoint=False)
    ee, aa = np.meshgrid(elev, azim, indexing="ij")
    dirs = np.stack([np.cos(ee) * np.cos(aa), np.cos(ee) * np.sin(aa), np.sin(ee)], -1).reshape(
        -1, 3
    )
    origin = np.tile([0.0, 0.0, height_m], (len(dirs), 1))
    rays = o3d.core.Tensor(
        np.hstack([origin, dirs]).astype(np.float32), dtype=o3d.core.Dtype.Float32, device=CPU
    )
    hit = scene.raycasting().cast_rays(rays)
    t = hit["t_hit"].numpy()
    ids = hit["geometry_ids"].numpy().astype(np.int64)
    ok = np.isfinite(t) & (t < max_range_m)
    rng = np.random.default_rng(seed)
    r = t[ok] + rng.normal(0.0, noise_m, ok.sum())
    points = (dirs[ok] * r[:, None]).astype(np.float32)
    return points, ids[ok]


def depth_frame(
    scene: Scene,
    intrinsics: Intrinsics,
    extrinsic: np.ndarray,
    *,
    noise_m: float = 0.003,
    seed: int = 0,
) -> tuple[np.ndarray, np.ndarray]:
    """A depth image (m, NaN = no hit) from a camera at `extrinsic` (base_link ← optical)."""
    k = o3d.core.Tensor(intrinsics.matrix, dtype=o3d.core.Dtype.Float64, device=CPU)
    world_to_cam = o3d.core.Tensor(
        np.linalg.inv(extrinsic), dtype=o3d.core.Dtype.Float64, device=CPU
    )
    rays = o3d.t.geometry.RaycastingScene.create_rays_pinhole(
        k, world_to_cam, intrinsics.width, intrinsics.height
    )
    hit = scene.raycasting().cast_rays(rays)
    depth = hit["t_hit"].numpy().astype(np.float32)  # z-depth for pinhole rays
    ids = hit["geometry_ids"].numpy().astype(np.int64)
    rng = np.random.default_rng(seed)
    depth = depth + rng.normal(0.0, noise_m, depth.shape).astype(np.float32)
    depth[~np.isfinite(depth)] = np.nan
    return depth, ids
