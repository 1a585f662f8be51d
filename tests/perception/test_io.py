"""File readers on the real recordings, and their errors on broken files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from perception import Intrinsics, PerceptionError, SensorFileError
from perception.io import (
    depth_from_organized,
    read_depth_image,
    read_intrinsics,
    read_kitti_bin,
    read_pcd_shape,
    read_point_cloud,
)


def test_kitti_bin_reads_all_points(shared_data: Path) -> None:
    scan = read_kitti_bin(shared_data / "semantickitti_seq00/velodyne/000000.bin")
    assert scan.shape == (124668, 4) and scan.dtype == np.float32
    assert -80 < scan[:, 0].min() < -70 and 0.0 <= scan[:, 3].min() <= scan[:, 3].max() <= 1.0


def test_truncated_kitti_bin_is_a_clear_error(shared_data: Path, tmp_path: Path) -> None:
    data = (shared_data / "kitti_object/velodyne/000000.bin").read_bytes()
    broken = tmp_path / "cut.bin"
    broken.write_bytes(data[:-6])
    with pytest.raises(SensorFileError, match="truncated"):
        read_kitti_bin(broken)


def test_pcl_binary_compressed_organized_pcd(shared_data: Path) -> None:
    path = shared_data / "kinect_five_people_pcl/five_people.pcd"
    assert read_pcd_shape(path) == (480, 640)
    organized = read_point_cloud(path, keep_invalid=True)
    finite = read_point_cloud(path)
    assert organized.shape == (307200, 3)
    assert finite.shape == (239075, 3) and np.isfinite(finite).all()
    assert 1.7 < finite[:, 2].min() and finite[:, 2].max() < 9.8


def test_organized_pcd_equals_back_projected_tiff(shared_data: Path) -> None:
    folder = shared_data / "kinect_floor_objects_pcl"
    cloud = read_point_cloud(folder / "frame_20121214T142255.814212.pcd", keep_invalid=True)
    depth = read_depth_image(folder / "frame_20121214T142255.814212_depth.tiff")
    assert np.allclose(depth_from_organized(cloud, (480, 640)), depth, atol=1e-6, equal_nan=True)


def test_binary_pcd_with_extra_fields(shared_data: Path) -> None:
    cloud = read_point_cloud(shared_data / "velodyne_vlp16_rosbag2/1673400472138016708.pcd")
    assert cloud.shape == (14831, 3)


def test_depth_png_scale_and_invalid(shared_data: Path) -> None:
    depth = read_depth_image(shared_data / "tum_rgbd_open3d/TUM_depth.png", depth_scale=5000)
    assert depth.shape == (480, 640) and depth.dtype == np.float32
    assert 0.78 < np.isfinite(depth).mean() < 0.84  # README: 81 % valid
    assert np.nanmedian(depth) == pytest.approx(2.42, abs=0.02)


def test_wrong_sized_depth_file(shared_data: Path) -> None:
    with pytest.raises(SensorFileError, match="expected 320x240"):
        read_depth_image(shared_data / "tum_rgbd_open3d/TUM_depth.png", expected_shape=(240, 320))


def test_colour_image_is_not_depth(shared_data: Path) -> None:
    with pytest.raises(SensorFileError, match="single-channel"):
        read_depth_image(shared_data / "tum_rgbd_open3d/TUM_color.png")


def test_intrinsics_open3d_json_and_pcl_xml(shared_data: Path) -> None:
    tum = read_intrinsics(shared_data / "tum_rgbd_open3d/camera_primesense.json")
    assert tum == Intrinsics(640, 480, 525.0, 525.0, 319.5, 239.5)
    pcl = read_intrinsics(shared_data / "kinect_floor_objects_pcl/frame_20121214T142255.814212.xml")
    assert (pcl.fx, pcl.fy, pcl.cx, pcl.cy) == (525.0, 525.0, 320.0, 240.0)


def test_intrinsics_text_forms(tmp_path: Path) -> None:
    four = tmp_path / "k.txt"
    four.write_text("525 525 319.5 239.5\n")
    assert read_intrinsics(four).width == 640
    six = tmp_path / "k6.txt"
    six.write_text("300, 300, 160, 120, 320, 240")
    assert read_intrinsics(six) == Intrinsics(320, 240, 300.0, 300.0, 160.0, 120.0)
    bad = tmp_path / "bad.txt"
    bad.write_text("525 525")
    with pytest.raises(SensorFileError, match="fx fy cx cy"):
        read_intrinsics(bad)


def test_missing_and_unsupported_files(tmp_path: Path) -> None:
    with pytest.raises(SensorFileError, match="no such file"):
        read_kitti_bin(tmp_path / "nope.bin")
    other = tmp_path / "cloud.xyz"
    other.write_text("0 0 0\n")
    with pytest.raises(SensorFileError, match="unsupported"):
        read_point_cloud(other)
    assert issubclass(SensorFileError, PerceptionError)


def test_truncated_pcd_is_a_clear_error(shared_data: Path, tmp_path: Path) -> None:
    data = (shared_data / "velodyne_vlp16_rosbag2/1673400472138016708.pcd").read_bytes()
    broken = tmp_path / "cut.pcd"
    broken.write_bytes(data[: len(data) // 2])
    with pytest.raises(SensorFileError):
        read_point_cloud(broken)
