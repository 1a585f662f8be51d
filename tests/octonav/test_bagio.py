"""Round trips: frames written by octonav.sinks.bagio read back by sources, rosbags and mcap."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from rosbags.highlevel import AnyReader

from octonav.sinks.bagio import BagWriter, pose_matrix, write_frames
from octonav.sources import Frame, open_source
from octonav.sources.msgtypes import typestore_for
from perception import Intrinsics

FORMATS = {"ros1": "rec.bag", "sqlite3": "rec_sqlite", "mcap": "rec_mcap"}
EXTRINSIC = pose_matrix(0.2, 0.0, 0.1, z=0.6)
INTRINSICS = Intrinsics(width=8, height=6, fx=5.0, fy=5.0, cx=3.5, cy=2.5)


def lidar_frames(count: int = 3) -> list[Frame]:
    """Clouds with intensity and a NaN point, moving along x."""
    rng = np.random.default_rng(0)
    frames = []
    for i in range(count):
        points = rng.uniform(-5, 5, (50, 4)).astype(np.float32)
        points[7, :3] = np.nan
        frames.append(Frame(stamp=100.0 + 0.1 * i, source="sim", topic="/points", frame_id="lidar",
                            points=points, extrinsic=EXTRINSIC, pose=pose_matrix(0.1 * i, 0, 0),
                            meta={"fields": ("x", "y", "z", "intensity")}))  # fmt: skip
    return frames


def depth_frames() -> list[Frame]:
    """Two small depth images in metres with an invalid pixel."""
    depth = np.full((6, 8), 1.5, np.float32)
    depth[0, 0] = np.nan
    return [Frame(stamp=5.0 + 0.5 * i, source="sim", topic="", frame_id="cam", depth=depth + i,
                  intrinsics=INTRINSICS) for i in range(2)]  # fmt: skip


@pytest.mark.parametrize("fmt", list(FORMATS))
def test_pointcloud_round_trip(tmp_path: Path, fmt: str) -> None:
    frames = lidar_frames()
    path = write_frames(tmp_path / FORMATS[fmt], frames, fmt=fmt)  # type: ignore[arg-type]
    with open_source(path) as source:
        back = list(source)
    assert [f.stamp for f in back] == pytest.approx([f.stamp for f in frames], abs=1e-9)
    for want, got in zip(frames, back, strict=True):
        valid = np.isfinite(want.points[:, :3]).all(axis=1)
        np.testing.assert_array_equal(got.points, want.points[valid])
        np.testing.assert_allclose(got.extrinsic, EXTRINSIC, atol=1e-12)
        np.testing.assert_allclose(got.pose, want.pose, atol=1e-12)
        assert got.frame_id == "lidar" and got.topic == "/points"
        assert got.meta["fields"] == ["x", "y", "z", "intensity"]
    if fmt == "mcap":  # the bare .mcap file inside the bag folder reads the same
        (bare,) = path.glob("*.mcap")
        with open_source(bare) as source:
            again = list(source)
        assert len(again) == len(back) and np.array_equal(again[0].points, back[0].points)


@pytest.mark.parametrize("fmt", list(FORMATS))
@pytest.mark.parametrize("encoding", ["16UC1", "32FC1"])
def test_depth_round_trip(tmp_path: Path, fmt: str, encoding: str) -> None:
    frames = depth_frames()
    path = write_frames(tmp_path / FORMATS[fmt], frames, fmt=fmt, encoding=encoding)  # type: ignore[arg-type]
    with open_source(path) as source:
        back = list(source)
    assert len(back) == 2
    for want, got in zip(frames, back, strict=True):
        np.testing.assert_allclose(got.depth, want.depth, atol=1e-6, equal_nan=True)
        assert got.intrinsics == INTRINSICS
        assert got.extrinsic is None and got.pose is None


@pytest.mark.parametrize("fmt", list(FORMATS))
def test_annotations_read_back_with_rosbags(tmp_path: Path, fmt: str) -> None:
    path = tmp_path / FORMATS[fmt]
    circles = np.array([[1.0, 2.0, 0.3], [3.0, -1.0, 0.5]])
    poses = np.array([[0, 0, 0], [0.5, 0.1, 0.2], [1.0, 0.3, 0.4]])
    packets = [(7.0 + 0.001 * i, bytes([i]) * 1206) for i in range(3)]
    with BagWriter(path, fmt=fmt) as bag:  # type: ignore[arg-type]
        bag.markers("/octonav/obstacles", 7.0, circles, frame_id="map")
        bag.path_plan("/octonav/plan", 7.0, poses, frame_id="map")
        bag.odometry("/odom", 7.0, pose_matrix(1, 2, 0.5))
        bag.markers("/octonav/none", 7.0, np.zeros((0, 5)), frame_id="map")  # no obstacle
        bag.path_plan("/octonav/empty_plan", 7.0, np.zeros((0, 3)), frame_id="map")
        bag.velodyne_scan("/velodyne_packets", 7.0, packets, frame_id="velodyne")
    store = typestore_for(ros1=fmt == "ros1")
    with AnyReader([path], default_typestore=store) as reader:
        msgs = {c.topic: reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages()}
    markers = msgs["/octonav/obstacles"].markers
    assert markers[0].action == 3  # DELETEALL, then one cylinder per circle
    assert [(m.pose.position.x, m.pose.position.y, m.scale.x / 2) for m in markers[1:]] == [
        (1.0, 2.0, 0.3), (3.0, -1.0, 0.5)]  # fmt: skip
    got = [(p.pose.position.x, p.pose.position.y) for p in msgs["/octonav/plan"].poses]
    np.testing.assert_allclose(got, poses[:, :2])
    assert msgs["/odom"].pose.pose.position.x == 1.0 and msgs["/odom"].child_frame_id == "base_link"
    assert msgs["/octonav/none"].markers[0].action == 3 and len(msgs["/octonav/none"].markers) == 1
    assert msgs["/octonav/empty_plan"].poses == []
    scan = msgs["/velodyne_packets"]
    assert [bytes(p.data) for p in scan.packets] == [data for _, data in packets]


def test_mcap_bag_reads_with_mcap_library(tmp_path: Path) -> None:
    from mcap.reader import make_reader

    path = tmp_path / "annotated"
    with BagWriter(path, fmt="mcap") as bag:
        bag.markers("/octonav/obstacles", 1.0, np.array([[1.0, 0.0, 0.2]]), frame_id="map")
        bag.path_plan("/octonav/plan", 1.0, np.zeros((2, 3)), frame_id="map")
    (mcap_file,) = path.glob("*.mcap")
    with mcap_file.open("rb") as handle:
        reader = make_reader(handle)
        summary = reader.get_summary()
        assert summary is not None
        schemas = {c.topic: summary.schemas[c.schema_id].name for c in summary.channels.values()}
        records = list(reader.iter_messages())
    assert schemas == {"/octonav/obstacles": "visualization_msgs/msg/MarkerArray",
                       "/octonav/plan": "nav_msgs/msg/Path"}  # fmt: skip
    assert len(records) == 2 and all(m.log_time == 1_000_000_000 for _, _, m in records)


@pytest.mark.parametrize("ros1", [True, False])
def test_fast_marker_bytes_equal_rosbags(ros1: bool) -> None:
    from octonav.sinks.markers import MarkerSerializer

    serializer = MarkerSerializer(typestore_for(ros1=ros1), ros1=ros1, frame_id="odom")
    assert serializer.ok
    rng = np.random.default_rng(7)
    for n in [*range(12), 57]:
        circles = np.c_[rng.uniform(-20, 20, (n, 2)), rng.uniform(0.01, 3, n), np.ones((n, 2))]
        stamp = float(rng.uniform(0, 2e9))
        assert serializer.serialize(stamp, circles) == serializer.slow(stamp, circles), n
