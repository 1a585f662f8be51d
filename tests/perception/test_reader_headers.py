"""Readers check files against their headers: counts, sizes, types; values finite."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from perception import SensorFileError
from perception.io import read_depth_image, read_kitti_bin, read_point_cloud
from tests.perception import files


def _write(tmp_path: Path, name: str, data: bytes) -> Path:
    path = tmp_path / name
    path.write_bytes(data)
    return path


@pytest.mark.parametrize("data", ["ascii", "binary", "binary_compressed"])
def test_pcd_round_trip(tmp_path: Path, data: str) -> None:
    points = files.cloud()
    got = read_point_cloud(_write(tmp_path, "a.pcd", files.pcd(points, data)))
    assert np.allclose(got, points[:, :3], atol=1e-5)


@pytest.mark.parametrize("data", ["ascii", "binary", "binary_compressed"])
def test_pcd_promising_more_points_is_an_error(tmp_path: Path, data: str) -> None:
    """The defect: an ASCII PCD promising 1000 points for 50 gave ~950 made-up points, 'ok'."""
    points = files.cloud()
    raw = files.pcd(points, data, promise=1000)
    with pytest.raises(SensorFileError, match="a.pcd: PCD .*1000 points"):
        read_point_cloud(_write(tmp_path, "a.pcd", raw))


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        ((b"SIZE 4 4 4 4", b"SIZE 4 4 4"), "4 FIELDS but 3 SIZE"),
        ((b"TYPE F F F F", b"TYPE F F F Q"), "TYPE Q"),
        ((b"FIELDS x y z", b"FIELDS a y z"), "no x field"),
        ((b"POINTS 50", b"POINTS 49"), "POINTS 49"),
        ((b"WIDTH 50", b"WIDTH fifty"), "WIDTH"),
        ((b"DATA binary", b"DATA zip"), "DATA 'zip'"),
    ],  # fmt: skip
)
def test_pcd_header_inconsistent(tmp_path: Path, edit: tuple[bytes, bytes], message: str) -> None:
    raw = files.pcd(files.cloud()).replace(*edit)
    with pytest.raises(SensorFileError, match=message):
        read_point_cloud(_write(tmp_path, "a.pcd", raw))


@pytest.mark.parametrize("fmt", ["ascii", "binary_little_endian", "binary_big_endian"])
def test_ply_round_trip_and_short_data(tmp_path: Path, fmt: str) -> None:
    points = files.cloud()
    got = read_point_cloud(_write(tmp_path, "a.ply", files.ply(points, fmt)))
    assert np.allclose(got, points[:, :3], atol=1e-5)
    with pytest.raises(SensorFileError, match="promises 80 vertices"):
        read_point_cloud(_write(tmp_path, "b.ply", files.ply(points, fmt, promise=80)))


def test_kitti_non_finite_points_dropped(tmp_path: Path) -> None:
    points = files.cloud()
    points[3, 1] = np.nan
    points[7, 3] = np.inf
    got = read_kitti_bin(_write(tmp_path, "a.bin", files.kitti(points)))
    assert len(got) == 48 and np.isfinite(got).all()
    with pytest.raises(SensorFileError, match="16-byte"):
        read_kitti_bin(_write(tmp_path, "b.bin", files.kitti(points)[:-3]))


def test_depth_8bit_and_bad_scale_are_errors(tmp_path: Path) -> None:
    """The defect: 8-bit depth and a negative --depth-scale were silently 'empty'."""
    import cv2

    eight = tmp_path / "d8.png"
    cv2.imwrite(str(eight), np.full((10, 10), 200, np.uint8))
    with pytest.raises(SensorFileError, match="8-bit"):
        read_depth_image(eight)
    good = _write(tmp_path, "d16.png", files.depth_png())
    for scale in (-1000.0, 0.0, float("nan"), float("inf")):
        with pytest.raises(SensorFileError, match="depth scale"):
            read_depth_image(good, depth_scale=scale)
    assert np.nanmax(read_depth_image(good)) < 4.0
