"""Ground scoring under the Patchwork and Patchwork++ protocols, and a few detect properties."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import open3d as o3d
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from octonav.config import load_sensor
from perception import PerceptionError, detect
from perception.evaluation import VEGETATION_Z_M, ground_score, read_semantic_labels
from perception.io import read_point_cloud


def test_protocols_differ_only_on_vegetation() -> None:
    semantic = np.array([40, 48, 70, 70, 50, 0, 1])
    z = np.array([-1.7, -1.6, -1.5, 0.5, -1.6, -1.7, -1.7])
    predicted = np.array([True, False, True, False, True, True, False])
    plus = ground_score(predicted, semantic, z, protocol="patchwork++")
    # vegetation ignored; unlabeled/outlier never false positives: tp 1, fp 1 (building), fn 1
    assert (plus.tp, plus.fp, plus.fn) == (1, 1, 1)
    classic = ground_score(predicted, semantic, z, protocol="patchwork")
    # low vegetation (z < −1.2975 m) is ground, high vegetation is not: tp 2, fp 1, fn 1
    assert (classic.tp, classic.fp, classic.fn) == (2, 1, 1)
    assert classic.f1 == pytest.approx(2 * 2 / (2 * 2 + 1 + 1))
    assert VEGETATION_Z_M == pytest.approx(-1.2975)


def test_score_errors(tmp_path: Path) -> None:
    with pytest.raises(PerceptionError, match="predictions"):
        ground_score(np.zeros(3, bool), np.zeros(4, np.uint32), np.zeros(3))
    with pytest.raises(PerceptionError, match="protocol"):
        ground_score(np.zeros(1, bool), np.zeros(1), np.zeros(1), protocol="kitti")  # type: ignore[arg-type]
    bad = tmp_path / "x.label"
    bad.write_bytes(b"abc")
    with pytest.raises(PerceptionError, match="uint32"):
        read_semantic_labels(str(bad))


def test_ply_round_trip(tmp_path: Path) -> None:
    points = np.random.default_rng(0).normal(size=(100, 3))
    path = tmp_path / "cloud.ply"
    o3d.io.write_point_cloud(str(path), o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points)))
    assert np.allclose(read_point_cloud(path), points, atol=1e-6)


def test_depth_stride_keeps_per_pixel_labels() -> None:
    from tests.perception.scenes import Scene, depth_frame
    from tests.perception.test_synthetic import KINECT

    scene = Scene(ground_size_m=20.0).add_cylinder(2.2, 0.0, 0.2).add_box(3.0, 0.8, (0.4, 0.4, 0.6))
    config = load_sensor("kinect-v1")
    depth, _ = depth_frame(scene, KINECT, config.extrinsic)
    full = detect(depth, config.with_updates(depth={"stride": 1}), intrinsics=KINECT)
    strided = detect(depth, config.with_updates(depth={"stride": 2}), intrinsics=KINECT)
    assert strided.labels.shape == full.labels.shape == (480 * 640,)
    assert (strided.labels == full.labels).mean() > 0.995
    assert len(strided.circles) == len(full.circles) == 2


@settings(max_examples=25, deadline=None)
@given(
    st.lists(
        st.tuples(st.floats(-8, 8), st.floats(-8, 8), st.floats(0.05, 0.8), st.floats(0.3, 1.4)),
        min_size=1,
        max_size=6,
    ),
    st.integers(0, 1000),
)
def test_circles_cover_every_obstacle_point(
    blobs: list[tuple[float, float, float, float]], seed: int
) -> None:
    # Random blobs of points (x, y, spread, height) on a noisy floor 1.1 m below the sensor.
    rng = np.random.default_rng(seed)
    floor = np.column_stack(
        [rng.uniform(-10, 10, 4000), rng.uniform(-10, 10, 4000), rng.normal(-1.1, 0.01, 4000)]
    )
    parts = [floor]
    for x, y, spread, height in blobs:
        n = 300
        parts.append(
            np.column_stack(
                [
                    rng.normal(x, spread / 2, n),
                    rng.normal(y, spread / 2, n),
                    rng.uniform(-1.1, -1.1 + height, n),
                ]
            )
        )
    cloud = np.vstack(parts).astype(np.float32)
    result = detect(cloud, load_sensor("vlp16"))
    assert result.status == "ok"
    xy = cloud[result.labels == 2, :2].astype(np.float64)
    if len(xy):
        d = np.hypot(
            xy[:, None, 0] - result.circles[None, :, 0], xy[:, None, 1] - result.circles[None, :, 1]
        )
        assert (d <= result.circles[None, :, 2] + 1e-6).any(axis=1).all()
    assert (result.circles[:, 2] > 0).all()
