"""Raycast scenes (Open3D) with sensor noise: cylinders, boxes, walls, flat and sloped ground."""

from __future__ import annotations

import re

import numpy as np
import pytest

from octonav.config import load_sensor
from perception import Detection, Intrinsics, detect
from tests.perception.scenes import Scene, depth_frame, lidar_scan

KINECT = Intrinsics(640, 480, 525.0, 525.0, 319.5, 239.5)
LidarScene = tuple[Detection, np.ndarray, np.ndarray]  # result, geometry ids, points
LIDAR_CYLINDERS = [
    (4.0, 1.0, 0.15),
    (6.0, -2.0, 0.3),
    (-5.0, 3.0, 0.25),
    (2.5, -1.5, 0.1),
    (-3.0, -6.0, 0.4),
]
KINECT_CYLINDERS = [(2.0, 0.3, 0.15), (3.0, -0.6, 0.25), (2.6, 0.9, 0.2)]


def _on_grid(points: np.ndarray) -> np.ndarray:
    # Points inside the vlp16 preset's ±20 m grid and 30 m range; the others are label 0.
    x, y = points[:, 0], points[:, 1]
    in_range = np.linalg.norm(points, axis=1) <= 30.0
    return (x >= -20.0) & (x < 20.0) & (y >= -20.0) & (y < 20.0) & in_range


def _nearest(result: Detection, x: float, y: float) -> np.ndarray:
    distance = np.hypot(result.circles[:, 0] - x, result.circles[:, 1] - y)
    return result.circles[np.argmin(distance)]


@pytest.fixture(scope="module")
def lidar_scene() -> LidarScene:
    scene = Scene()
    for x, y, r in LIDAR_CYLINDERS:
        scene.add_cylinder(x, y, r)
    scene.add_box(-4.0, -2.0, (0.8, 0.5, 0.7), yaw_deg=30.0)
    scene.add_wall((8.0, -5.0), (8.0, 5.0))
    points, ids = lidar_scan(scene, height_m=1.1)
    ids[~_on_grid(points)] = -1
    return detect(points, load_sensor("vlp16")), ids, points


def test_lidar_cylinders_found_within_3_cm(
    lidar_scene: LidarScene,
) -> None:
    result, _, _ = lidar_scene
    assert result.status == "ok" and result.ground is not None
    for x, y, r in LIDAR_CYLINDERS:
        cx, cy, cr = _nearest(result, x, y)
        assert np.hypot(cx - x, cy - y) < 0.03, (x, y, cx, cy)
        assert abs(cr - r) < 0.03, (r, cr)


def test_wall_becomes_a_chain(lidar_scene: LidarScene) -> None:
    result, _, _ = lidar_scene
    on_wall = np.abs(result.circles[:, 0] - 8.0) < 0.4
    chain = result.circles[on_wall]
    assert len(chain) >= 8  # a 10 m wall
    assert (chain[:, 2] <= load_sensor("vlp16").circles.max_radius_m + 1e-6).all()
    assert (chain[:, 1] - chain[:, 2]).min() < -4.0 and (chain[:, 1] + chain[:, 2]).max() > 4.0


def test_no_phantom_circles(lidar_scene: LidarScene) -> None:
    result, _, _ = lidar_scene
    objects = [(x, y) for x, y, _ in LIDAR_CYLINDERS] + [(-4.0, -2.0)]
    for cx, cy, _ in result.circles:
        near_object = min(np.hypot(cx - x, cy - y) for x, y in objects) < 0.8
        assert near_object or abs(cx - 8.0) < 0.4, (cx, cy)


def test_lidar_labels_follow_the_geometry(lidar_scene: LidarScene) -> None:
    result, ids, points = lidar_scene
    height = points[:, 2] + 1.1  # m above the flat ground (sensor 1.1 m up)
    ground, objects = ids == 0, ids > 0
    assert (result.labels[ground] == 1).mean() > 0.98
    # Object points clear of the ground band are never ground, and obstacles from 0.2 m up.
    assert not (result.labels[objects & (height > 0.15)] == 1).any()
    assert (result.labels[objects & (height > 0.2)] == 2).mean() > 0.98
    assert not result.labels[ids < 0].any()


def test_flat_ground_has_no_obstacle() -> None:
    points, _ = lidar_scan(Scene(), height_m=1.1, noise_m=0.01)
    result = detect(points, load_sensor("vlp16"))
    assert result.status == "ok" and len(result.circles) == 0
    assert (result.labels[_on_grid(points)] == 1).mean() > 0.99


def test_fifteen_degree_slope_under_a_level_mount_is_not_the_ground() -> None:
    # A level robot cannot stand on a 15° slope: the plane is seen, named, and not the
    # ground (the preset allows 5°); a wrong mount looks the same, hence the hint.
    points, _ = lidar_scan(Scene(slope_deg=15.0), height_m=1.1, max_range_m=20.0)
    result = detect(points, load_sensor("vlp16"))
    assert result.status == "no_ground" and result.ground is None
    tilt = re.search(r"tilted ([\d.]+)°", result.message)
    assert tilt is not None and float(tilt[1]) == pytest.approx(15.0, abs=1.0)
    assert "octonav calibrate" in result.message
    # Tilted with the slope (the robot standing on it), the same scan is level ground.
    # base_link on the slope: pitched 15° nose-up, the sensor 1.1 m above the ground's foot
    # point, so 1.1·cos 15° from the plane.
    mount = {"xyz": [0.0, 0.0, 1.1 * np.cos(np.radians(15.0))], "rpy_deg": [0.0, 15.0, 0.0]}
    on_slope = detect(points, load_sensor("vlp16").with_updates(mount=mount))
    assert on_slope.status == "ok" and len(on_slope.circles) == 0
    assert on_slope.ground is not None and on_slope.ground.tilt_deg < 1.0
    assert (on_slope.labels[_on_grid(points)] == 1).mean() > 0.98


@pytest.fixture(scope="module")
def kinect_scene() -> tuple[Detection, np.ndarray]:
    scene = Scene(ground_size_m=20.0)
    for x, y, r in KINECT_CYLINDERS:
        scene.add_cylinder(x, y, r)
    config = load_sensor("kinect-v1")
    depth, ids = depth_frame(scene, KINECT, config.extrinsic)
    return detect(depth, config, intrinsics=KINECT), ids.ravel()


def test_kinect_cylinders_found_within_3_cm(kinect_scene: tuple[Detection, np.ndarray]) -> None:
    result, _ = kinect_scene
    assert result.status == "ok" and len(result.circles) == len(KINECT_CYLINDERS)
    for x, y, r in KINECT_CYLINDERS:
        cx, cy, cr = _nearest(result, x, y)
        assert np.hypot(cx - x, cy - y) < 0.03 and abs(cr - r) < 0.03, (x, y, r, cx, cy, cr)


def test_kinect_labels_per_pixel(kinect_scene: tuple[Detection, np.ndarray]) -> None:
    result, ids = kinect_scene
    assert result.labels.shape == (480 * 640,)
    seen = result.labels > 0
    assert (result.labels[(ids == 0) & seen] == 1).mean() > 0.99
    assert (result.labels[(ids > 0) & seen] == 2).mean() > 0.95
    assert result.ground is not None and result.ground.tilt_deg < 0.5


# A short seed sweep: the sensor noise and the RANSAC draw both change with the seed (the long
# sweep, 200 seeds, is benchmarks/seed_sweep.py). Seed 0 is the fixtures' scene above.
@pytest.mark.parametrize("seed", [1, 2, 3, 4, 5])
def test_cylinders_found_within_3_cm_for_any_noise_seed(seed: int) -> None:
    lidar = Scene()
    for x, y, r in LIDAR_CYLINDERS:
        lidar.add_cylinder(x, y, r)
    points, _ = lidar_scan(lidar, height_m=1.1, seed=seed)
    result = detect(points, load_sensor("vlp16").with_updates(ground={"seed": seed}))
    kinect = Scene(ground_size_m=20.0)
    for x, y, r in KINECT_CYLINDERS:
        kinect.add_cylinder(x, y, r)
    config = load_sensor("kinect-v1").with_updates(ground={"seed": seed})
    depth, _ = depth_frame(kinect, KINECT, config.extrinsic, seed=seed)
    depth_result = detect(depth, config, intrinsics=KINECT)
    for found, truth in ((result, LIDAR_CYLINDERS), (depth_result, KINECT_CYLINDERS)):
        assert found.status == "ok" and found.ground is not None and found.ground.tilt_deg < 0.5
        assert len(found.circles) == len(truth)  # nothing else stands in these scenes
        for x, y, r in truth:
            cx, cy, cr = _nearest(found, x, y)
            assert np.hypot(cx - x, cy - y) < 0.03 and abs(cr - r) < 0.03, (seed, x, y, cx, cy, cr)
