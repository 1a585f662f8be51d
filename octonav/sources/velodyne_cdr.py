"""`velodyne_msgs/VelodyneScan` straight from its serialized bytes (ROS 2 CDR or ROS1) with numpy:
the packets as one `(P, 1206)` array and their stamps, without building a message per packet."""

from __future__ import annotations

import struct
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

PACKET_BYTES = 1206
# One VelodynePacket: builtin_interfaces/Time (int32 sec, uint32 nanosec), uint8[1206] data.
PACKET_DTYPE = np.dtype([("sec", "<i4"), ("nsec", "<u4"), ("data", "u1", (PACKET_BYTES,))])
_CDR_LE = (b"\x00\x01", b"\x00\x03")  # CDR / PL_CDR, little-endian
_U32 = struct.Struct("<I")


@dataclass(frozen=True)
class RawScan:
    """A VelodyneScan's header and packets, as views into the message bytes."""

    stamp: float  # header stamp (s)
    frame_id: str
    stamps: NDArray[np.float64]  # (P,) packet stamps (s)
    packets: NDArray[np.uint8]  # (P, 1206), a strided view: `np.ascontiguousarray` to copy


def parse_scan(raw: bytes | memoryview, *, ros1: bool) -> RawScan | None:
    """The scan in `raw`, or None when the bytes do not lay out as a VelodyneScan (the caller
    then deserialises the message the ordinary way and reports what is wrong)."""
    try:
        return _parse_ros1(raw) if ros1 else _parse_cdr(raw)
    except (struct.error, ValueError, UnicodeDecodeError):
        return None


def _packets(raw: bytes | memoryview, at: int, count: int, stride: int) -> RawScan | None:
    need = at + stride * (count - 1) + PACKET_DTYPE.itemsize if count else at
    if count < 0 or len(raw) < need:
        return None
    if count == 0:
        empty = np.zeros((0, PACKET_BYTES), np.uint8)
        return RawScan(0.0, "", np.zeros(0), empty)
    view = np.ndarray((count,), dtype=PACKET_DTYPE, buffer=raw, offset=at, strides=(stride,))
    stamps = view["sec"].astype(np.float64) + view["nsec"].astype(np.float64) * 1e-9
    return RawScan(0.0, "", stamps, view["data"])


def _parse_cdr(raw: bytes | memoryview) -> RawScan | None:
    if bytes(raw[:2]) not in _CDR_LE:
        return None  # big-endian CDR: left to the generic deserialiser
    base = 4  # alignment counts from the end of the encapsulation header
    sec, nsec = struct.unpack_from("<iI", raw, base)
    (length,) = _U32.unpack_from(raw, base + 8)
    name_at = base + 12
    frame_id = bytes(raw[name_at : name_at + length]).rstrip(b"\x00").decode()
    at = name_at + length
    at += -(at - base) % 4
    (count,) = _U32.unpack_from(raw, at)
    scan = _packets(raw, at + 4, count, stride=1216)  # 1214 bytes, padded to 4
    if scan is None:
        return None
    return RawScan(sec + nsec * 1e-9, frame_id, scan.stamps, scan.packets)


def _parse_ros1(raw: bytes | memoryview) -> RawScan | None:
    _seq, sec, nsec, length = struct.unpack_from("<IIII", raw, 0)
    frame_id = bytes(raw[16 : 16 + length]).decode()
    (count,) = _U32.unpack_from(raw, 16 + length)
    scan = _packets(raw, 20 + length, count, stride=PACKET_DTYPE.itemsize)
    if scan is None:
        return None
    return RawScan(sec + nsec * 1e-9, frame_id, scan.stamps, scan.packets)
