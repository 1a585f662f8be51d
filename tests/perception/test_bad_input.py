"""Bad input: each a clear PerceptionError or an empty result with a status, never a traceback."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from octonav.config import load_sensor
from perception import Intrinsics, PerceptionError, SensorFileError, detect
from perception.io import read_kitti_bin

KINECT = Intrinsics(640, 480, 525.0, 525.0, 319.5, 239.5)


def test_empty_cloud_is_status_empty() -> None:
    result = detect(np.zeros((0, 3), np.float32), load_sensor("vlp16"))
    assert result.status == "empty" and result.ground is None
    assert result.circles.shape == (0, 3) and result.labels.shape == (0,)
    assert "total" in result.timing_ms


def test_all_nan_depth_is_status_empty() -> None:
    depth = np.full((480, 640), np.nan, np.float32)
    result = detect(depth, load_sensor("kinect-v1"), intrinsics=KINECT)
    assert result.status == "empty"
    assert result.labels.shape == (480 * 640,) and not result.labels.any()


def test_all_out_of_range_cloud_is_status_empty() -> None:
    far = np.full((100, 3), 500.0, np.float32)
    assert detect(far, load_sensor("vlp16")).status == "empty"


def test_cloud_without_ground_is_status_no_ground() -> None:
    rng = np.random.default_rng(1)
    # A wall 3 m ahead, 0.5-2.5 m high: the largest plane, but vertical.
    wall = np.column_stack(
        [np.full(4000, 3.0), rng.uniform(-3, 3, 4000), rng.uniform(0.5, 2.5, 4000)]
    ).astype(np.float32)
    sensor = wall - np.array([0, 0, 1.1], np.float32)  # vlp16 preset: sensor 1.1 m up
    config = load_sensor("vlp16")
    result = detect(sensor, config)
    assert result.status == "no_ground" and result.ground is None and "expected" in result.message
    # The wall is still an obstacle, measured from the mount's floor: a chain along it.
    assert len(result.circles) >= 4 and np.allclose(result.circles[:, 0], 3.0, atol=0.3)
    below_overhang = wall[:, 2] <= config.obstacles.max_height_m  # m above the floor
    assert ((result.labels == 2) == below_overhang).mean() > 0.99
    assert not (result.labels == 1).any()
    strict = detect(sensor, config.with_updates(ground={"fallback_to_expected": False}))
    assert strict.status == "no_ground" and strict.circles.shape == (0, 3)
    assert not strict.labels.any()


def test_wrong_sized_depth_is_an_error() -> None:
    with pytest.raises(PerceptionError, match="320x240, intrinsics say 640x480"):
        detect(np.ones((240, 320), np.float32), load_sensor("kinect-v1"), intrinsics=KINECT)


def test_depth_without_intrinsics_is_an_error() -> None:
    with pytest.raises(PerceptionError, match="needs intrinsics"):
        detect(np.ones((480, 640), np.float32), load_sensor("kinect-v1"))


def test_wrong_shapes_and_types_are_errors() -> None:
    config = load_sensor("vlp16")
    with pytest.raises(PerceptionError, match="got"):
        detect(np.zeros((4, 4, 3), np.float32), config)
    with pytest.raises(PerceptionError, match="numeric"):
        detect(np.array([["a", "b", "c"]]), config)
    with pytest.raises(PerceptionError, match="4x4"):
        detect(np.zeros((10, 3), np.float32), config, extrinsic=np.eye(3))
    with pytest.raises(PerceptionError, match="orthonormal"):
        detect(np.zeros((10, 3), np.float32), config, extrinsic=np.diag([2.0, 1, 1, 1]))


def test_truncated_bin_is_an_error(shared_data: Path, tmp_path: Path) -> None:
    cut = tmp_path / "000000.bin"
    cut.write_bytes((shared_data / "semantickitti_seq00/velodyne/000000.bin").read_bytes()[:1001])
    with pytest.raises(SensorFileError, match="16-byte"):
        read_kitti_bin(cut)


def test_nan_rows_in_a_cloud_are_label_zero() -> None:
    rng = np.random.default_rng(2)
    ground = np.column_stack(
        [rng.uniform(-8, 8, 3000), rng.uniform(-8, 8, 3000), rng.normal(-1.1, 0.01, 3000)]
    ).astype(np.float32)
    ground[::10] = np.nan
    result = detect(ground, load_sensor("vlp16"))
    assert result.status == "ok"
    assert not result.labels[::10].any() and (result.labels[1::10] == 1).mean() > 0.95


def test_uint16_depth_in_millimetres_equals_metres() -> None:
    rng = np.random.default_rng(3)
    millimetres = rng.integers(500, 5000, (480, 640)).astype(np.uint16)
    millimetres[:10] = 0  # invalid
    config = load_sensor("kinect-v1").with_updates(range={"min_m": 0.0, "max_m": 4.0})
    raw = detect(millimetres, config, intrinsics=KINECT)
    as_metres = millimetres.astype(np.float32) * np.float32(1 / 1000)  # the same rounding
    metres = detect(as_metres, config, intrinsics=KINECT)
    assert np.array_equal(raw.labels, metres.labels)
    assert not raw.labels[: 10 * 640].any()
