"""Perception on the real recordings in ../shared/data (SemanticKITTI, KITTI, Kinect, TUM)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import least_squares

from octonav.config import load_sensor
from perception import Detection, PerceptionConfig, detect, transform_points
from perception.evaluation import ground_score, read_semantic_labels
from perception.io import (
    depth_from_organized,
    read_depth_image,
    read_intrinsics,
    read_kitti_bin,
    read_point_cloud,
)
from perception.points import depth_to_points

FLOOR_OBJECTS = "kinect_floor_objects_pcl/frame_20121214T142255.814212"
FLOOR_OBJECTS_2 = "kinect_floor_objects_pcl/frame_20121214T142256.068683"
PCL_FLOOR = np.array([-0.0103586, 0.997011, 0.0765573, -1.26614])  # camera frame, PCL's test


def assert_circles_cover_obstacles(result: Detection, base_points: np.ndarray) -> None:
    """Every obstacle-labelled point lies inside some circle in the ground plane."""
    xy = base_points[result.labels == 2, :2].astype(np.float64)
    assert len(xy) > 0 and len(result.circles) > 0
    covered = np.zeros(len(xy), dtype=bool)
    for cx, cy, r in result.circles:
        covered |= np.hypot(xy[:, 0] - cx, xy[:, 1] - cy) <= r + 1e-6
    assert covered.all(), f"{(~covered).sum()} obstacle points outside every circle"


@pytest.mark.parametrize("frame", ["000000", "000001"])
def test_semantickitti_ground_f1(shared_data: Path, frame: str) -> None:
    folder = shared_data / "semantickitti_seq00"
    scan = read_kitti_bin(folder / f"velodyne/{frame}.bin")
    semantic = read_semantic_labels(folder / f"labels/{frame}.label", count=len(scan))
    result = detect(scan, load_sensor("kitti-hdl64"))
    assert result.status == "ok" and result.labels.shape == (len(scan),)
    plus = ground_score(result.labels == 1, semantic, scan[:, 2], protocol="patchwork++")
    classic = ground_score(result.labels == 1, semantic, scan[:, 2], protocol="patchwork")
    assert plus.f1 >= 0.95 and plus.precision > 0.98 and plus.recall > 0.98  # measured: 0.991
    assert classic.f1 >= 0.95  # low vegetation counts as ground here; measured 0.963
    assert_circles_cover_obstacles(result, transform_points(scan, result_extrinsic("kitti-hdl64")))


def result_extrinsic(preset: str) -> np.ndarray:
    """The preset's base_link ← sensor transform."""
    return load_sensor(preset).extrinsic


def test_kitti_object_pedestrian_circle(shared_data: Path) -> None:
    folder = shared_data / "kitti_object"
    calib = {}
    for line in (folder / "calib/000000.txt").read_text().splitlines():
        if ":" in line:
            key, values = line.split(":", 1)
            calib[key] = np.array(values.split(), dtype=float)
    rect = np.eye(4)
    rect[:3, :3] = calib["R0_rect"].reshape(3, 3)
    velo_to_cam = np.eye(4)
    velo_to_cam[:3, :] = calib["Tr_velo_to_cam"].reshape(3, 4)
    fields = (folder / "label_2/000000.txt").read_text().split()
    assert fields[0] == "Pedestrian"
    h, _, _, x, y, z = map(float, fields[8:14])
    centre = np.linalg.inv(rect @ velo_to_cam) @ np.array([x, y - h / 2, z, 1.0])
    assert centre[:2] == pytest.approx([8.74, -1.87], abs=0.01)  # README's table
    result = detect(read_kitti_bin(folder / "velodyne/000000.bin"), load_sensor("kitti-hdl64"))
    distance = np.hypot(result.circles[:, 0] - centre[0], result.circles[:, 1] - centre[1])
    assert distance.min() < 0.5
    assert 0.2 < result.circles[np.argmin(distance), 2] < 0.9


def calibrated(source: Path, out: Path, base: str, *options: str) -> PerceptionConfig:
    """The sensor YAML `octonav calibrate` measures on a recording (the mounts of these
    frames are not documented upstream, and the presets' limits allow 5° and 0.15 m)."""
    from typer.testing import CliRunner

    from octonav.cli import app

    args = ["calibrate", str(source), "--config", base, "--out", str(out), *options]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    return load_sensor(out)


def test_five_people_floor_and_five_obstacles(shared_data: Path, tmp_path: Path) -> None:
    path = shared_data / "kinect_five_people_pcl/five_people.pcd"
    cloud = read_point_cloud(path, keep_invalid=True)
    # A corridor seen from about 1.3 m: the floor holds 15 % of the points (walls, people).
    config = calibrated(path, tmp_path / "five.yaml", "kinect-v1", "--min-floor-share", "0.1")
    result = detect(cloud, config)
    assert result.status == "ok" and result.ground is not None
    # The floor plane in the camera frame against PCL's coefficients.
    matrix = config.extrinsic
    normal_cam = matrix[:3, :3].T @ result.ground.normal
    offset_cam = result.ground.offset + result.ground.normal @ matrix[:3, 3]
    pcl = PCL_FLOOR[:3] / np.linalg.norm(PCL_FLOOR[:3])
    angle = np.degrees(np.arccos(abs(normal_cam @ pcl)))
    assert angle < 2.0
    assert abs(abs(offset_cam) - abs(PCL_FLOOR[3]) / np.linalg.norm(PCL_FLOOR[:3])) < 0.05
    # Five person-sized circles in the walkway between the corridor's walls.
    x, y, r = result.circles.T
    people = (np.abs(y) < 1.2) & (x > 1.5) & (x < 3.5) & (r > 0.2) & (r < 0.45)
    assert people.sum() == 5
    assert_circles_cover_obstacles(result, transform_points(np.nan_to_num(cloud), matrix))


@pytest.fixture(scope="module")
def floor_objects_config(shared_data: Path, tmp_path_factory: pytest.TempPathFactory):  # type: ignore[no-untyped-def]
    # Hand-held, looking down at the carpet (about 0.7 m, 46°); objects at 0.7-1.7 m. The
    # set-up extends the preset; its mount is calibrated on the first frame (both are scored).
    folder = tmp_path_factory.mktemp("floor-objects")
    (folder / "setup.yaml").write_text(
        "extends: kinect-v1\nrange: {min_m: 0.5, max_m: 2.0}\n"
        "grid: {resolution_m: 0.02, x_range_m: [0, 2.5], y_range_m: [-1.5, 1.5]}\n"
    )
    return calibrated(
        shared_data / f"{FLOOR_OBJECTS}_depth.tiff", folder / "calibrated.yaml",
        str(folder / "setup.yaml"), "--intrinsics", str(shared_data / f"{FLOOR_OBJECTS}.xml"),
    )  # fmt: skip


def test_floor_objects_two_objects_on_the_floor(
    shared_data: Path, floor_objects_config: PerceptionConfig
) -> None:
    intrinsics = read_intrinsics(shared_data / f"{FLOOR_OBJECTS}.xml")
    config = floor_objects_config
    results = []
    for stem in (FLOOR_OBJECTS, FLOOR_OBJECTS_2):
        depth = read_depth_image(shared_data / f"{stem}_depth.tiff")
        result = detect(depth, config, intrinsics=intrinsics)
        assert result.status == "ok"
        labels = result.labels.reshape(480, 640)
        assert (labels[180:240, 180:300] == 2).mean() > 0.95  # the laptop
        assert (labels[190:225, 380:420] == 2).mean() > 0.95  # the box
        assert (labels[360:440, 200:400] == 1).mean() > 0.98  # carpet
        points = depth_to_points(depth, intrinsics, extrinsic=config.extrinsic)
        assert_circles_cover_obstacles(result, np.nan_to_num(points, nan=1e3))
        results.append(result)
    # The same objects 0.25 s later: the circle around the laptop moves less than 5 cm.
    first, second = (
        r.circles[np.argmin(np.hypot(*(r.circles[:, :2] - [0.66, 0.0]).T))] for r in results
    )
    assert np.hypot(*(first[:2] - second[:2])) < 0.05


def test_organized_pcd_and_depth_give_the_same_labels(
    shared_data: Path, floor_objects_config: PerceptionConfig
) -> None:
    cloud = read_point_cloud(shared_data / f"{FLOOR_OBJECTS}.pcd", keep_invalid=True)
    intrinsics = read_intrinsics(shared_data / f"{FLOOR_OBJECTS}.xml")
    config = floor_objects_config.with_updates(depth={"stride": 1})  # stride: images only
    from_cloud = detect(cloud, config)
    from_depth = detect(depth_from_organized(cloud, (480, 640)), config, intrinsics=intrinsics)
    assert (from_cloud.labels == from_depth.labels).mean() > 0.999
    assert np.allclose(from_cloud.circles, from_depth.circles, atol=0.01)


def test_tum_floor_and_chair_legs(shared_data: Path, tmp_path: Path) -> None:
    folder = shared_data / "tum_rgbd_open3d"
    depth = read_depth_image(folder / "TUM_depth.png", depth_scale=5000)
    intrinsics = read_intrinsics(folder / "camera_primesense.json")

    # Pose unknown upstream. Measured here, not taken from the detector: roll, pitch and height
    # that put a floor patch picked by eye (bottom left, rows 440-475, columns 240-330, between
    # the red chair's wheels and the desk leg) at z = 0. The regions scored below are others.
    def config_of(mount: np.ndarray) -> PerceptionConfig:
        roll, pitch, height = (float(v) for v in mount)
        return load_sensor("kinect-v1").with_updates(
            mount={"xyz": [0, 0, height], "rpy_deg": [roll, pitch, 0]}
        )

    def patch_z(mount: np.ndarray) -> np.ndarray:
        base = depth_to_points(depth, intrinsics, extrinsic=config_of(mount).extrinsic)
        z = base.reshape(480, 640, 3)[440:475, 240:330, 2].ravel()
        return z[np.isfinite(z)]

    fit = least_squares(patch_z, [0.0, 30.0, 1.5])
    # The patch is flat to the Kinect's depth noise (sigma ~ 1.5 mm z^2 = 7 mm at its 2.2 m).
    assert np.sqrt(np.mean(fit.fun**2)) < 0.01
    config = config_of(fit.x)
    result = detect(depth, config, intrinsics=intrinsics)
    assert result.status == "ok" and result.ground is not None
    # Issue 13's plausibility: the floor within 5° and 0.15 m of the mount's floor. (Patches
    # elsewhere in this frame give mounts up to 11° apart: the depth is not calibrated.)
    assert result.ground.tilt_deg < 5.0
    assert abs(result.ground.offset / result.ground.normal[2]) < 0.15
    labels = result.labels.reshape(480, 640)
    assert (labels[430:455, 330:420] == 1).mean() > 0.98  # floor between the chairs
    assert (labels[368:378, 436:456] == 2).mean() > 0.85  # the right chair's star base
    points = depth_to_points(depth, intrinsics, extrinsic=config.extrinsic)
    hub = points[372 * 640 + 445]  # centre of that star base, on the floor
    inside = np.hypot(*(result.circles[:, :2] - hub[:2]).T) < result.circles[:, 2]
    assert inside.any() and (result.circles[inside, 2] < 0.5).all()
    assert_circles_cover_obstacles(result, np.nan_to_num(points, nan=1e3))


def test_vlp16_reference_cloud_shows_no_floor(shared_data: Path, tmp_path: Path) -> None:
    path = shared_data / "velodyne_vlp16_rosbag2/1673400472138016708.pcd"
    cloud = read_point_cloud(path)
    # Clutter all round (median range 1.7 m): 99.5 % of the returns lie less than 0.4 m below
    # the sensor, so no floor is in view 0.7 m (or the preset's 1.1 m) below it.
    assert (cloud[:, 2] > -0.4).mean() > 0.99
    for height in (0.7, 1.1):
        config = load_sensor("vlp16").with_updates(mount={"xyz": [0, 0, height]})
        result = detect(cloud, config)
        assert result.status == "no_ground" and result.labels.shape == (len(cloud),)
        assert "octonav calibrate" in result.message and result.ground is None
        # Obstacles all round, measured from the mount's floor (z = 0), each inside a circle:
        # the obstacle band is then a band of base_link z. Nothing outside it is an obstacle;
        # inside it only points of cells under min_points_per_cell may be left out.
        base = transform_points(cloud, config.extrinsic)
        band, z = config.obstacles, base[:, 2]
        inside = (z >= band.min_height_m) & (z <= band.max_height_m)
        assert not (result.labels[~inside] == 2).any()
        assert (result.labels[inside] == 2).mean() > 0.95
        assert_circles_cover_obstacles(result, base)
    # Nor can a mount be measured on it.
    from typer.testing import CliRunner

    from octonav.cli import app

    out = tmp_path / "never.yaml"
    refused = CliRunner().invoke(app, ["calibrate", str(path), "--config", "vlp16",
                                       "--out", str(out)])  # fmt: skip
    assert refused.exit_code == 2 and "frame 0" in refused.output and not out.exists()


def _kitti_boxes(folder: Path, stem: str) -> list[tuple[str, np.ndarray, float]]:
    """KITTI label_2 boxes as (kind, band-point mask, range) for that frame's scan, by hand:
    points into the rectified camera frame (R0_rect Tr_velo_to_cam), into the box's own axes
    (rotation_y about the camera's y, location at the bottom centre), then inside l x w and
    between 0.25 m above the bottom (the preset's min_height_m) and min(h, 2.5 m)."""
    calib = {}
    for line in (folder / f"calib/{stem}.txt").read_text().splitlines():
        if ":" in line:
            key, values = line.split(":", 1)
            calib[key] = np.array(values.split(), dtype=float)
    rect = np.eye(4)
    rect[:3, :3] = calib["R0_rect"].reshape(3, 3)
    velo_to_cam = np.eye(4)
    velo_to_cam[:3, :] = calib["Tr_velo_to_cam"].reshape(3, 4)
    scan = read_kitti_bin(folder / f"velodyne/{stem}.bin")
    cam = (rect @ velo_to_cam @ np.column_stack([scan[:, :3], np.ones(len(scan))]).T).T
    boxes = []
    for line in (folder / f"label_2/{stem}.txt").read_text().splitlines():
        fields = line.split()
        if fields[0] == "DontCare":
            continue
        h, w, length, x, y, z, rot = map(float, fields[8:15])
        d = cam[:, :3] - [x, y, z]
        along = np.cos(rot) * d[:, 0] - np.sin(rot) * d[:, 2]
        across = np.sin(rot) * d[:, 0] + np.cos(rot) * d[:, 2]
        up = -d[:, 1]
        mask = (np.abs(along) <= length / 2) & (np.abs(across) <= w / 2)
        mask &= (up > 0.25) & (up <= min(h, 2.5))
        boxes.append((fields[0], mask, float(np.hypot(x, z))))
    return boxes


@pytest.mark.parametrize("stem", ["000000", "000002"])
def test_kitti_hdl64_preset_on_frames_it_was_not_tuned_on(shared_data: Path, stem: str) -> None:
    # kitti-hdl64 was tuned on SemanticKITTI seq 00 scans 000000-000001; these KITTI object
    # frames come from other drives. Truth: the KITTI set-up (Velodyne 1.73 m above the road)
    # and the label_2 boxes, read here.
    folder = shared_data / "kitti_object"
    scan = read_kitti_bin(folder / f"velodyne/{stem}.bin")
    result = detect(scan, load_sensor("kitti-hdl64"))
    assert result.status == "ok" and result.ground is not None
    # Issue 13's plausibility: the road within 5° and 0.15 m of the mount's floor.
    assert result.ground.tilt_deg < 5.0
    assert abs(result.ground.offset / result.ground.normal[2]) < 0.15
    boxes = _kitti_boxes(folder, stem)
    assert boxes
    for kind, mask, distance in boxes:
        xy = scan[mask, :2]
        inside = np.zeros(len(xy), dtype=bool)
        for cx, cy, r in result.circles:
            inside |= np.hypot(xy[:, 0] - cx, xy[:, 1] - cy) <= r + 1e-6
        assert mask.sum() >= 20 and inside.any(), kind  # every labelled object is touched
        if distance <= 20.0:
            # Issue 14's cover target (>= 95 % of obstacle points inside circles), within the
            # 20 m the pole evaluation uses; beyond it the 0.5 m cells hold single returns.
            assert (result.labels[mask] == 2).mean() >= 0.95, kind
            assert inside.mean() >= 0.95, kind
    assert_circles_cover_obstacles(result, transform_points(scan, result_extrinsic("kitti-hdl64")))
