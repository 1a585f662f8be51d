"""VLP-16 scans to and from real 1206-byte Velodyne data packets (decoding by velodyne_decoder)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import velodyne_decoder as vd
from numpy.typing import NDArray

from octonav.sim.sensors import VLP16_ELEVATIONS_DEG, LidarScan

PACKET_BYTES = 1206
BLOCKS_PER_PACKET = 12
BLOCK_FLAG = 0xEEFF  # bytes FF EE, read little-endian
DISTANCE_UNIT_M = 0.002
RETURN_STRONGEST = 0x37
RETURN_DUAL = 0x39
PRODUCT_VLP16 = 0x22

_BLOCK = np.dtype(
    [("flag", "<u2"), ("azimuth", "<u2"), ("records", [("d", "<u2"), ("r", "u1")], 32)]
)
_PACKET = np.dtype(
    [("blocks", _BLOCK, BLOCKS_PER_PACKET), ("stamp_us", "<u4"), ("ret", "u1"), ("product", "u1")]
)
assert _PACKET.itemsize == PACKET_BYTES


class PacketError(ValueError):
    """A packet that is not a VLP-16 data packet, or a scan that cannot be packed."""


def ideal_calibration() -> vd.Calibration:
    """The VLP-16's nominal geometry: elevations −15°..15°, no offsets (as Nebula's VLP16.yaml)."""
    lasers = "\n".join(
        f"  - laser_id: {k}\n    rot_correction: 0\n    vert_correction: {np.radians(e):.10f}\n"
        "    vert_offset_correction: 0"
        for k, e in enumerate(VLP16_ELEVATIONS_DEG)
    )
    return vd.Calibration.from_string(
        f"distance_resolution: {DISTANCE_UNIT_M}\nlasers:\n{lasers}\nnum_lasers: 16\n"
    )


def encode_scan(scan: LidarScan) -> list[tuple[float, bytes]]:
    """Pack a revolution into strongest-return data packets: (packet time s, 1206 bytes) each."""
    firings = scan.ranges.shape[0]
    if scan.ranges.shape[1] != 16 or firings % (2 * BLOCKS_PER_PACKET):
        raise PacketError(f"scan of {scan.ranges.shape} firings×lasers does not fill whole packets")
    distance = np.round(scan.ranges.astype(np.float64) / DISTANCE_UNIT_M)
    if distance.max(initial=0.0) > np.iinfo(np.uint16).max:
        raise PacketError(f"a range of {scan.ranges.max():.1f} m does not fit a uint16 of 2 mm")
    blocks = firings // 2
    packets = np.zeros(blocks // BLOCKS_PER_PACKET, dtype=_PACKET)
    flat = np.zeros(blocks, dtype=_BLOCK)
    flat["flag"] = BLOCK_FLAG
    flat["azimuth"] = np.round(scan.azimuth_deg[0::2, 0] * 100.0).astype(np.int64) % 36000
    flat["records"]["d"] = distance.astype(np.uint16).reshape(blocks, 32)
    flat["records"]["r"] = scan.intensity.reshape(blocks, 32)
    packets["blocks"] = flat.reshape(-1, BLOCKS_PER_PACKET)
    first_firing = scan.stamp + scan.times[0 :: 2 * BLOCKS_PER_PACKET, 0]
    packets["stamp_us"] = np.round(np.mod(first_firing, 3600.0) * 1e6).astype(np.uint64) % (
        3600 * 10**6
    )
    packets["ret"] = RETURN_STRONGEST
    packets["product"] = PRODUCT_VLP16
    return [
        (float(stamp), packet.tobytes())
        for stamp, packet in zip(first_firing, packets, strict=True)
    ]


def check_packet(data: bytes) -> None:
    """Raise PacketError unless `data` is a VLP-16 data packet (size, block flags, product byte)."""
    if len(data) != PACKET_BYTES:
        raise PacketError(f"packet of {len(data)} bytes, expected {PACKET_BYTES}")
    packet = np.frombuffer(data, dtype=_PACKET)[0]
    if (packet["blocks"]["flag"] != BLOCK_FLAG).any():
        raise PacketError("packet blocks lack the 0xFFEE flag")
    if packet["product"] != PRODUCT_VLP16:
        raise PacketError(f"product byte 0x{int(packet['product']):02x} is not a VLP-16 (0x22)")


def decode_packets(
    packets: Sequence[tuple[float, bytes]],
    *,
    calibration: vd.Calibration | None = None,
    min_range_m: float = 0.1,
    max_range_m: float = 200.0,
) -> NDArray[np.float32]:
    """Decode one revolution's packets: (N, 8) x y z intensity time column ring return_type.

    The one code path for simulated and recorded scans (velodyne_decoder's ScanDecoder); rings are
    sorted by elevation (0 = −15°), axes REP-103 (x forward, y left, z up), metres.
    """
    if not packets:
        return np.zeros((0, 8), dtype=np.float32)
    for _, data in packets:
        check_packet(data)
    config = vd.Config(model=vd.Model.VLP16, calibration=calibration or ideal_calibration())
    config.min_range = min_range_m
    config.max_range = max_range_m
    vector = vd.PacketVector([vd.VelodynePacket(stamp, data) for stamp, data in packets])
    _, points = vd.ScanDecoder(config).decode(vector)
    return np.asarray(points, dtype=np.float32).reshape(-1, 8)


__all__ = [
    "PACKET_BYTES",
    "PacketError",
    "check_packet",
    "decode_packets",
    "encode_scan",
    "ideal_calibration",
]
