"""Simulated sensors: flat-floor depth is the analytic depth; cylinder points on its surface."""

from __future__ import annotations

import numpy as np
import pytest

from octonav.sim.scenario import Cylinder
from octonav.sim.sensors import DepthCamera, Lidar, SensorError, pose_matrix
from octonav.sim.world import NO_HIT, Terrain, World

BODY_FROM_OPTICAL = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])


def _camera_pose(height: float, pitch_deg: float) -> np.ndarray:
    pitch = np.radians(pitch_deg)
    ry = np.array(
        [[np.cos(pitch), 0, np.sin(pitch)], [0, 1, 0], [-np.sin(pitch), 0, np.cos(pitch)]]
    )
    pose = np.eye(4)
    pose[:3, :3] = ry @ BODY_FROM_OPTICAL
    pose[:3, 3] = (0.0, 0.0, height)
    return pose


def test_flat_floor_depth_matches_analytic_within_noise() -> None:
    camera = DepthCamera()
    world = World(terrain=Terrain(), obstacles=[])
    pose = _camera_pose(1.0, 30.0)
    depth, index = camera.render(world, pose, 0.0, rng=np.random.default_rng(0))
    rays = camera.ray_directions() @ pose[:3, :3].T  # z-depth parameter
    with np.errstate(divide="ignore"):
        analytic = np.where(rays[:, 2] < 0, -1.0 / rays[:, 2], np.inf).reshape(depth.shape)
    valid = depth > 0
    inside = (analytic >= 0.85) & (analytic <= 3.9)
    assert valid[inside].mean() > 0.999 and not valid[analytic > 4.15].any()
    sigma = camera.noise_k * analytic[valid] ** 2
    z = (depth[valid] - analytic[valid]) / np.hypot(sigma, camera.quantum_m / np.sqrt(12))
    assert abs(z.mean()) < 0.05 and 0.9 < z.std() < 1.1  # residual ~ N(0, σ² + q²/12)
    assert np.abs(depth[valid] - analytic[valid]).max() < 5 * sigma.max() + camera.quantum_m
    assert np.allclose(np.round(depth[valid] * 1000), depth[valid] * 1000, atol=1e-3)  # 1 mm
    assert (index[valid] == -1).all() and (index[~valid] == NO_HIT).all()


def test_cylinder_points_lie_on_its_surface() -> None:
    cylinder = Cylinder(x=2.0, y=0.3, r=0.25, height=1.2)
    world = World(terrain=Terrain(), obstacles=[cylinder])
    camera = DepthCamera()
    pose = _camera_pose(1.0, 20.0)
    depth, index = camera.render(world, pose, 0.0)
    points = camera.points(depth) @ pose[:3, :3].T + pose[:3, 3]
    on = index.ravel()[depth.ravel() > 0] == 0
    radial = np.hypot(points[on, 0] - 2.0, points[on, 1] - 0.3)
    assert on.sum() > 5000 and np.abs(radial - 0.25).max() < 0.002
    scan = Lidar().scan(world, pose_matrix(0.0, 0.0, 1.1, 0.0), 0.0)
    lidar_points = scan.points()[:, :3] + np.array([0.0, 0.0, 1.1])
    hit = scan.obstacle[scan.ranges > 0] == 0
    radial = np.hypot(lidar_points[hit, 0] - 2.0, lidar_points[hit, 1] - 0.3)
    assert hit.sum() > 100 and np.abs(radial - 0.25).max() < 0.002
    assert lidar_points[hit, 2].max() <= 1.2 + 1e-3


def test_vlp16_geometry_and_noise() -> None:
    lidar = Lidar()
    world = World(terrain=Terrain(), obstacles=[])
    scan = lidar.scan(world, pose_matrix(0.0, 0.0, 1.1, 0.0), 0.0, rng=np.random.default_rng(2))
    assert scan.ranges.shape == (1800, 16) and lidar.firings * 16 == 28800
    assert scan.times[-1, -1] < 0.1
    down = np.array([-15, -13, -11, -9, -7, -5, -3, -1])
    for elevation in down:
        column = [-15, 1, -13, 3, -11, 5, -9, 7, -7, 9, -5, 11, -3, 13, -1, 15].index(elevation)
        expected = 1.1 / np.sin(np.radians(-elevation))
        r = scan.ranges[:, column]
        if expected <= 15.0:  # the terrain extends 20 m
            assert abs(np.median(r) - expected) < 0.01 and 0.015 < np.std(r) < 0.025


def test_bad_set_ups_raise() -> None:
    with pytest.raises(SensorError):
        DepthCamera(min_m=4.0, max_m=1.0)
    with pytest.raises(SensorError):
        DepthCamera().render(World(terrain=Terrain(), obstacles=[]), np.eye(3), 0.0)
