"""Sources on real recordings, the frame window, format guessing and clear errors on bad input."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial import cKDTree

from octonav.sinks.bagio import BagWriter, as_structured, pose_matrix, write_velodyne_pcap
from octonav.sources import SourceError, UnsupportedSourceError, guess_source, open_source
from octonav.sources.rosbag import RosbagSource

VLP16 = "velodyne_vlp16_rosbag2"
REF_FIELDS = "x y z intensity return_type channel azimuth elevation distance time_stamp"
REF_DTYPE = np.dtype(
    list(zip(REF_FIELDS.split(), "<f4 <f4 <f4 u1 u1 <u2 <f4 <f4 <f4 <u4".split(), strict=True))
)


def reference_cloud(folder: Path) -> np.ndarray:
    """The Nebula-decoded reference `.pcd` (binary, 30-byte records)."""
    raw = (folder / "1673400472138016708.pcd").read_bytes()
    start = raw.index(b"DATA binary\n") + len(b"DATA binary\n")
    return np.frombuffer(raw[start:], REF_DTYPE)


def test_real_vlp16_bag_decodes_like_the_reference(shared_data: Path) -> None:
    folder = shared_data / VLP16
    with open_source(
        folder / "1673400471837873222", velodyne_calibration=folder / "VLP16.yaml"
    ) as src:
        frames = list(src)
        assert src.describe()["type"] == "velodyne_msgs/msg/VelodyneScan"
    assert len(frames) == 4 and all(f.frame_id == "velodyne" for f in frames)
    # header stamps (first packet), not the bag's recording times
    assert frames[3].stamp == pytest.approx(1673400472.038354, abs=1e-5)
    assert frames[3].meta["bag_time"] == pytest.approx(1673400472.138017, abs=1e-5)
    ref = reference_cloud(folder)
    xyz = np.c_[ref["x"], ref["y"], ref["z"]]
    dist, index = cKDTree(frames[3].points[:, :3]).query(xyz)
    # Nebula gives each dual-return strongest block the azimuth of the next block pair; the
    # other 95.6 % of its points coincide with ours to well under a millimetre.
    assert np.median(dist) < 1e-4
    assert np.mean(dist < 0.01) > 0.95

    assert dist.max() < 0.07  # the shifted ones: one block pair (0.4°) at up to 10 m


def test_vlp16_default_calibration_and_window(shared_data: Path) -> None:
    bag = shared_data / VLP16 / "1673400471837873222" / "metadata.yaml"
    assert guess_source(bag) is RosbagSource
    with open_source(bag, skip=1, n_frames=2) as src:
        frames = list(src)
    assert [f.index for f in frames] == [1, 2] and frames[0].points.shape[1] == 8
    with open_source(bag, start=0.15, end=0.25) as src:
        assert [f.index for f in src] == [2]


def test_pcap_of_the_same_packets(shared_data: Path, tmp_path: Path) -> None:
    with RosbagSource(shared_data / VLP16 / "1673400471837873222") as src:
        packets = [(p.stamp.sec + p.stamp.nanosec * 1e-9, bytes(p.data))
                   for conn, _, raw in src.raw_messages()
                   for p in src.reader.deserialize(raw, conn.msgtype).packets]  # fmt: skip
    write_velodyne_pcap(tmp_path / "scan.pcap", packets)
    with open_source(tmp_path / "scan.pcap") as src:
        frames = list(src)
    assert len(frames) >= 3 and all(abs(len(f.points) - 14850) < 400 for f in frames[1:3])


def test_ouster_recordings_open_as_ouster(shared_data: Path) -> None:
    """The raw-packet bag and the pcap (metadata beside it) go to ouster-sdk, not the bag reader."""
    from octonav.sources.ouster import OusterSource

    for path in ("512x10_raw.bag", "OS-1-32-G_v2.1.1_1024x10.pcap"):
        with open_source(shared_data / "ouster" / path) as src:
            assert isinstance(src, OusterSource)
            (frame,) = list(src)
        assert frame.points.shape[1] == 8 and np.isfinite(frame.points).all()


def test_file_sources(shared_data: Path) -> None:
    with open_source(shared_data / "semantickitti_seq00" / "velodyne", n_frames=1) as src:
        (frame,) = list(src)
    assert frame.points.shape[1] == 4 and frame.source.endswith("000000.bin")
    with open_source(shared_data / "tum_rgbd_open3d", depth_scale=5000) as src:
        (frame,) = list(src)  # the RGB image beside it is not taken for depth
    assert frame.depth.shape == (480, 640) and frame.intrinsics.fx == 525.0
    assert 0.5 < np.nanmedian(frame.depth) < 4.0
    tiff = shared_data / "kinect_floor_objects_pcl" / "frame_20121214T142255.814212_depth.tiff"
    with open_source(tiff) as src:  # intrinsics from frame_….xml beside it
        (frame,) = list(src)
    assert frame.intrinsics.width == 640 and np.nanmax(frame.depth) < 12


def write_cloud_bag(path: Path, cloud: np.ndarray, **kwargs: bool) -> Path:
    with BagWriter(path) as bag:
        for i in range(3):
            bag.write("/points", 1.0 + i, bag_cloud(bag, 1.0 + i, cloud, **kwargs))
    return path


def bag_cloud(bag: BagWriter, stamp: float, cloud: np.ndarray, **kwargs: bool) -> object:
    from octonav.sinks.bagio import pointcloud2_msg

    return pointcloud2_msg(bag.store, stamp, cloud, frame_id="lidar", **kwargs)


def test_pointcloud2_any_layout(tmp_path: Path) -> None:
    dtype = np.dtype({"names": ["ring", "y", "x", "z", "intensity"],
                      "formats": ["<u2", "<f4", "<f4", "<f8", "u1"],
                      "offsets": [0, 4, 12, 16, 30], "itemsize": 40})  # fmt: skip
    cloud = np.zeros((2, 5), dtype)  # organized, padded, reordered, float64 z
    cloud["x"], cloud["y"] = np.arange(10).reshape(2, 5), -1.0
    cloud["z"], cloud["ring"], cloud["intensity"] = 0.5, 7, 200
    cloud["x"][1, 2] = np.nan
    with open_source(write_cloud_bag(tmp_path / "odd.bag", cloud)) as src:
        frame = next(iter(src))
    assert frame.meta["fields"] == ["x", "y", "z", "intensity", "ring"]
    np.testing.assert_array_equal(frame.points[:, 0], [0, 1, 2, 3, 4, 5, 6, 8, 9])
    assert (frame.points[:, 1:] == [-1.0, 0.5, 200, 7]).all()


@pytest.mark.parametrize(
    ("names", "kwargs", "match"),
    [(("x", "y", "intensity"), {}, "no z field"),
     (("x", "y", "z"), {"is_bigendian": True}, "big-endian PointCloud2 is not supported")],
)  # fmt: skip
def test_unreadable_clouds_name_file_and_topic(tmp_path: Path, names, kwargs, match) -> None:
    path = write_cloud_bag(tmp_path / "bad.bag", as_structured(np.ones((4, 3)), names), **kwargs)
    with pytest.raises(SourceError, match=match) as info, open_source(path):
        pass
    assert f"{path}: /points" in str(info.value)


def test_depth_without_camera_info(tmp_path: Path) -> None:
    from octonav.sinks.bagio import image_msg

    with BagWriter(tmp_path / "depth.bag") as bag:
        bag.write("/cam/depth/image", 1.0, image_msg(bag.store, 1.0, np.ones((4, 4)),
                                                     frame_id="cam", encoding="16UC1"))  # fmt: skip
    with pytest.raises(
        SourceError, match="depth topic /cam/depth/image has no sensor_msgs/CameraInfo"
    ):
        with open_source(tmp_path / "depth.bag"):
            pass


@pytest.mark.parametrize("name", ["rec.bag", "rec_sqlite"])
def test_no_sensor_topic_and_wrong_topic(tmp_path: Path, name: str) -> None:
    path = tmp_path / name
    with BagWriter(path) as bag:
        bag.odometry("/odom", 1.0, pose_matrix(0, 0, 0))
    with pytest.raises(
        UnsupportedSourceError,
        match=r"no PointCloud2.*topics found: /odom \[nav_msgs/msg/Odometry\]",
    ):
        with open_source(path):
            pass
    with pytest.raises(UnsupportedSourceError, match="topic /odom holds nav_msgs/msg/Odometry"):
        with open_source(path, topic="/odom"):
            pass


def test_truncated_bags(tmp_path: Path) -> None:
    cloud = as_structured(np.random.default_rng(1).normal(size=(2000, 3)))
    full = write_cloud_bag(tmp_path / "full.bag", cloud)
    cut = tmp_path / "cut.bag"
    cut.write_bytes(full.read_bytes()[: full.stat().st_size // 2])
    with pytest.raises(SourceError, match=f"{cut}: cannot open bag"), open_source(cut):
        pass
    folder = tmp_path / "ros2"
    with BagWriter(folder, fmt="sqlite3") as bag:
        bag.pointcloud("/points", 1.0, cloud, frame_id="lidar")
    (db,) = folder.glob("*.db3")
    db.write_bytes(db.read_bytes()[:1000])
    with pytest.raises(SourceError, match=str(folder)), open_source(folder) as src:
        list(src)


def test_missing_and_unknown_paths(tmp_path: Path) -> None:
    with pytest.raises(SourceError, match="no such file"):
        open_source(tmp_path / "nope.bag")
    (tmp_path / "notes.txt").write_text("x")
    with pytest.raises(SourceError, match="unknown recording format '.txt'"):
        open_source(tmp_path / "notes.txt")
    shutil.copy(tmp_path / "notes.txt", tmp_path / "bad.bin")
    with open_source(tmp_path / "bad.bin") as src:
        assert list(src) == [] and "bad.bin" in src.errors[0]


def test_topic_choice(tmp_path: Path) -> None:
    path = tmp_path / "two.bag"
    with BagWriter(path) as bag:
        for i, topic in enumerate(("/front/points", "/rear/points")):
            bag.pointcloud(topic, 1.0, as_structured(np.full((3, 3), i + 1.0)), frame_id=topic[1:5])
    with open_source(path) as src:
        assert next(iter(src)).topic == "/front/points"
    with open_source(path, topic="/rear/points") as src:
        (frame,) = list(src)
    assert frame.frame_id == "rear" and (frame.points == 2.0).all()
    with pytest.raises(SourceError, match="no topic /side; topics found: /front/points"):
        with open_source(path, topic="/side"):
            pass


def test_undecodable_frame_is_reported_and_skipped(shared_data: Path, tmp_path: Path) -> None:
    with RosbagSource(shared_data / VLP16 / "1673400471837873222") as src:
        conn, _, raw = next(iter(src.raw_messages()))
        scan = src.reader.deserialize(raw, conn.msgtype)
    packets = [(p.stamp.sec + p.stamp.nanosec * 1e-9, bytes(p.data)) for p in scan.packets]
    path = tmp_path / "scans"
    with BagWriter(path, fmt="mcap") as bag:
        for i in range(3):
            timed = packets if i != 1 else []  # a scan that lost its packets
            bag.velodyne_scan("/velodyne_packets", 5.0 + 0.1 * i, timed, frame_id="velodyne")
    with open_source(path) as src:
        frames = list(src)
    assert [f.index for f in frames] == [0, 2]
    (error,) = src.errors
    assert f"{path}: /velodyne_packets at t=5.100 s" in error and "holds no packets" in error


@pytest.mark.parametrize("name", ["scans.bag", "scans_mcap"])
def test_velodyne_scans_in_ros1_and_mcap_decode_like_the_real_bag(
    shared_data: Path, tmp_path: Path, name: str
) -> None:
    with RosbagSource(shared_data / VLP16 / "1673400471837873222") as src:
        frames = list(src)
        scans = [src.reader.deserialize(raw, c.msgtype) for c, _, raw in src.raw_messages()]
    path = tmp_path / name
    with BagWriter(path, fmt="ros1" if name.endswith(".bag") else "mcap") as bag:
        for scan, frame in zip(scans, frames, strict=True):
            packets = [(p.stamp.sec + p.stamp.nanosec * 1e-9, bytes(p.data)) for p in scan.packets]
            bag.velodyne_scan("/velodyne_packets", frame.stamp, packets, frame_id="velodyne")
    with open_source(path) as src:
        again = list(src)
    assert [f.stamp for f in again] == pytest.approx([f.stamp for f in frames], abs=1e-9)
    for a, b in zip(again, frames, strict=True):
        np.testing.assert_array_equal(a.points, b.points)


def test_pose_from_odometry_interpolated(tmp_path: Path) -> None:
    path = tmp_path / "odom.bag"
    with BagWriter(path) as bag:
        bag.odometry("/odom", 1.0, pose_matrix(0.0, 0.0, 0.0))
        bag.odometry("/odom", 2.0, pose_matrix(1.0, 2.0, np.pi / 2))
        bag.pointcloud("/points", 1.5, as_structured(np.ones((4, 3))), frame_id="base_link")
    with open_source(path) as src:
        (frame,) = list(src)
    np.testing.assert_allclose(frame.pose, pose_matrix(0.5, 1.0, np.pi / 4), atol=1e-12)
    np.testing.assert_array_equal(frame.extrinsic, np.eye(4))  # the cloud is in base_link
