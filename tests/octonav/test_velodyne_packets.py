"""VLP-16 packets: simulated scans round-trip within 1 cm; the real bag decodes to Nebula's."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import velodyne_decoder as vd
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from scipy.spatial import cKDTree

from octonav.sim.scenario import load_scenario
from octonav.sim.sensors import Lidar, pose_matrix
from octonav.sim.world import build_world
from octonav.sources.velodyne_packets import (
    PACKET_BYTES,
    PacketError,
    check_packet,
    decode_packets,
    encode_scan,
)

REAL = "velodyne_vlp16_rosbag2"


def _azimuth_deg(xyz: np.ndarray) -> np.ndarray:
    return np.degrees(np.arctan2(-xyz[:, 1], xyz[:, 0])) % 360.0


def test_simulated_scan_round_trips_within_1cm() -> None:
    world = build_world(load_scenario("experiment4"))
    scan = Lidar().scan(world, pose_matrix(0.0, 0.0, 1.1, np.pi / 2), 0.0,
                        rng=np.random.default_rng(1))  # fmt: skip
    packets = encode_scan(scan)
    assert len(packets) == 75 and all(len(p) == PACKET_BYTES for _, p in packets)
    truth = scan.points()
    decoded = decode_packets(packets)
    assert len(decoded) == len(truth)
    error, index = cKDTree(decoded[:, :3]).query(truth[:, :3])
    assert error.max() < 0.01
    assert np.array_equal(decoded[index, 6], truth[:, 4])  # ring
    assert np.array_equal(decoded[index, 3], truth[:, 3])  # intensity


def test_bad_packets_are_rejected() -> None:
    with pytest.raises(PacketError, match="1206"):
        check_packet(b"\x00" * 100)
    with pytest.raises(PacketError, match="0xFFEE"):
        check_packet(b"\x00" * PACKET_BYTES)


def _real_scans(folder: Path) -> list:
    store = get_typestore(Stores.ROS2_HUMBLE)
    store.register(get_types_from_msg(
        "std_msgs/Header header\nvelodyne_msgs/VelodynePacket[] packets",
        "velodyne_msgs/msg/VelodyneScan"))  # fmt: skip
    store.register(get_types_from_msg("builtin_interfaces/Time stamp\nuint8[1206] data",
                                      "velodyne_msgs/msg/VelodynePacket"))  # fmt: skip
    with Reader(folder / "1673400471837873222") as reader:
        return [store.deserialize_cdr(raw, c.msgtype) for c, _, raw in reader.messages()]


def _reference(path: Path) -> np.ndarray:
    raw = path.read_bytes()
    start = raw.index(b"DATA binary\n") + len(b"DATA binary\n")
    names = "x y z intensity return_type channel azimuth elevation distance time_stamp".split()
    kinds = ["<f4", "<f4", "<f4", "u1", "u1", "<u2", "<f4", "<f4", "<f4", "<u4"]
    dtype = np.dtype(list(zip(names, kinds, strict=True)))
    return np.frombuffer(raw, dtype, offset=start)


def test_real_vlp16_bag_decodes_to_reference_cloud(shared_data: Path) -> None:
    folder = shared_data / REAL
    scan = _real_scans(folder)[3]
    packets = [(p.stamp.sec + p.stamp.nanosec * 1e-9, bytes(p.data)) for p in scan.packets]
    calibration = vd.Calibration.read(str(folder / "VLP16.yaml"))
    decoded = decode_packets(packets, calibration=calibration, min_range_m=0.3, max_range_m=300.0)
    default = decode_packets(packets)  # our nominal calibration is the same geometry
    assert np.allclose(np.sort(default[:, :3], axis=0), np.sort(decoded[:, :3], axis=0), atol=1e-5)
    ref = _reference(folder / "1673400472138016708.pcd")
    ref_xyz = np.column_stack([ref["x"], ref["y"], ref["z"]]).astype(np.float64)
    # Nebula cuts its cloud at azimuth 0 while the message's packets start at 2.68°: compare
    # the azimuths that message alone covers.
    keep_ref = (_azimuth_deg(ref_xyz) > 3.5) & (_azimuth_deg(ref_xyz) < 358.0)
    keep_dec = (_azimuth_deg(decoded[:, :3]) > 3.5) & (_azimuth_deg(decoded[:, :3]) < 358.0)
    ours, theirs = decoded[keep_dec], ref_xyz[keep_ref]
    assert abs(len(ours) - len(theirs)) <= 0.01 * len(theirs)
    error, _ = cKDTree(ours[:, :3]).query(theirs)
    close = error < 0.01
    assert close.mean() > 0.95  # measured: 95.8 %
    # The rest (4 %): Nebula places the second firing of a packet's last dual-return block pair
    # at the block azimuth (no firing-time interpolation: 0.2° + 0.008° per laser) and keeps a
    # different one of two returns. 99 % of all still have a decoded point on their ring within
    # 0.3° and 1 cm of range (measured: 99.2 %).
    ring_ref = ref["channel"][keep_ref]
    r_ref = np.linalg.norm(theirs, axis=1)
    r_ours = np.linalg.norm(ours[:, :3], axis=1)
    unmatched = 0
    for i in np.flatnonzero(~close):
        same = ours[:, 6] == ring_ref[i]
        offset = (_azimuth_deg(ours[same, :3]) - _azimuth_deg(theirs[i : i + 1]) + 180) % 360 - 180
        unmatched += not ((np.abs(r_ours[same] - r_ref[i]) < 0.01) & (np.abs(offset) <= 0.3)).any()
    assert unmatched <= 0.01 * len(theirs)
