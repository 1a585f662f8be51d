"""Velodyne scans to and from real 1206-byte data packets (VLP-16, VLP-32C, HDL-32E; decoding by
velodyne_decoder), for the simulator and the tests."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cache

import numpy as np
import velodyne_decoder as vd
import yaml
from numpy.typing import NDArray

from octonav.sim.sensors import VLP16_ELEVATIONS_DEG, LidarScan
from octonav.sources.velodyne_models import (
    BLOCK_DTYPE,
    BLOCKS_PER_PACKET,
    PACKET_BYTES,
    PACKET_DTYPE,
)

BLOCK_FLAG = 0xEEFF  # bytes FF EE, read little-endian
DISTANCE_UNIT_M = 0.002
RETURN_STRONGEST = 0x37
RETURN_LAST = 0x38
RETURN_DUAL = 0x39
PRODUCT_VLP16 = 0x22


class PacketError(ValueError):
    """A packet that is not a data packet of the expected model, or a scan that cannot be packed."""


@dataclass(frozen=True)
class PacketModel:
    """What the encoder needs of a model: product byte, lasers, firings per block, timing."""

    name: str
    product: int
    lasers: int  # lasers in one firing sequence
    calibration_file: str  # velodyne_decoder's bundled calibration (elevations by laser id)
    block_dt_s: float  # time between two data blocks (single return)


ENCODABLE: dict[str, PacketModel] = {
    "VLP16": PacketModel("VLP16", PRODUCT_VLP16, 16, "VLP-16.yml", 110.592e-6),
    "VLP32C": PacketModel("VLP32C", 0x28, 32, "VLP-32C.yml", 55.296e-6),
    "HDL32E": PacketModel("HDL32E", 0x21, 32, "HDL-32E.yml", 46.080e-6),
    "PuckHiRes": PacketModel("PuckHiRes", 0x24, 16, "Puck Hi-Res.yml", 110.592e-6),
}


def _model(name: str) -> PacketModel:
    if name not in ENCODABLE:
        raise PacketError(f"cannot encode {name!r} packets (encodable: {', '.join(ENCODABLE)})")
    return ENCODABLE[name]


@cache
def elevations_deg(model: str = "VLP16") -> tuple[float, ...]:
    """Laser elevations (deg) by laser id, i.e. in firing order, from the bundled calibration."""
    if model == "VLP16":
        return tuple(float(e) for e in VLP16_ELEVATIONS_DEG)
    from importlib.resources import files

    text = (files("velodyne_decoder.calibrations") / _model(model).calibration_file).read_text()
    lasers = sorted(yaml.safe_load(text)["lasers"], key=lambda laser: laser["laser_id"])
    return tuple(float(np.degrees(laser["vert_correction"])) for laser in lasers)


def ideal_calibration(model: str = "VLP16") -> vd.Calibration:
    """The model's nominal geometry: its elevations, no rotational or distance offsets.

    For the VLP-16 the same geometry as Nebula's VLP16.yaml.
    """
    lasers = "\n".join(
        f"  - laser_id: {k}\n    rot_correction: 0\n    vert_correction: {np.radians(e):.10f}\n"
        "    vert_offset_correction: 0"
        for k, e in enumerate(elevations_deg(model))
    )
    return vd.Calibration.from_string(
        f"distance_resolution: {DISTANCE_UNIT_M}\nlasers:\n{lasers}\nnum_lasers: "
        f"{len(elevations_deg(model))}\n"
    )


def encode_blocks(
    model: str,
    block_azimuth_deg: NDArray[np.float64],
    ranges: NDArray[np.floating],
    intensity: NDArray[np.integer],
    *,
    stamp: float = 0.0,
    last_ranges: NDArray[np.floating] | None = None,
) -> list[tuple[float, bytes]]:
    """Pack data blocks of `model` into packets: (packet time s, 1206 bytes) each.

    `ranges`/`intensity`: (B, 32) per block (a VLP-16 block is two firings of 16 lasers), 0 =
    no return; `block_azimuth_deg`: (B,). With `last_ranges` the packets are dual-return: each
    firing becomes a pair of blocks at the same azimuth (last return, then strongest), as the
    sensors send them; the last returns carry the same intensities.
    """
    spec = _model(model)
    blocks = len(block_azimuth_deg)
    dual = last_ranges is not None
    per_packet = BLOCKS_PER_PACKET // (2 if dual else 1)
    if ranges.shape != (blocks, 32) or blocks % per_packet:
        raise PacketError(f"{blocks} blocks of {ranges.shape} ranges do not fill whole packets")
    azimuth = np.round(np.asarray(block_azimuth_deg) * 100.0).astype(np.int64) % 36000
    strongest = _distance(ranges)
    if last_ranges is not None:
        pairs = np.stack([_distance(last_ranges), strongest], axis=1).reshape(-1, 32)
        distance, azimuth = pairs, np.repeat(azimuth, 2)
        intensity = np.repeat(intensity, 2, axis=0)
    else:
        distance = strongest
    flat = np.zeros(len(azimuth), dtype=BLOCK_DTYPE)
    flat["flag"] = BLOCK_FLAG
    flat["azimuth"] = azimuth
    flat["records"]["d"] = distance
    flat["records"]["r"] = intensity
    packets = np.zeros(len(flat) // BLOCKS_PER_PACKET, dtype=PACKET_DTYPE)
    packets["blocks"] = flat.reshape(-1, BLOCKS_PER_PACKET)
    first = stamp + np.arange(len(packets)) * per_packet * spec.block_dt_s
    packets["stamp_us"] = np.round(np.mod(first, 3600.0) * 1e6).astype(np.uint64) % (3600 * 10**6)
    packets["ret"] = RETURN_DUAL if dual else RETURN_STRONGEST
    packets["product"] = spec.product
    return [(float(t), packet.tobytes()) for t, packet in zip(first, packets, strict=True)]


def _distance(ranges: NDArray[np.floating]) -> NDArray[np.uint16]:
    distance = np.round(np.asarray(ranges, dtype=np.float64) / DISTANCE_UNIT_M)
    if distance.max(initial=0.0) > np.iinfo(np.uint16).max:
        raise PacketError(f"a range of {np.max(ranges):.1f} m does not fit a uint16 of 2 mm")
    return distance.astype(np.uint16)


def encode_scan(scan: LidarScan) -> list[tuple[float, bytes]]:
    """Pack a VLP-16 revolution into strongest-return data packets: (packet time s, bytes) each."""
    firings = scan.ranges.shape[0]
    if scan.ranges.shape[1] != 16 or firings % (2 * BLOCKS_PER_PACKET):
        raise PacketError(f"scan of {scan.ranges.shape} firings×lasers does not fill whole packets")
    blocks = firings // 2
    packets = encode_blocks(
        "VLP16", scan.azimuth_deg[0::2, 0], scan.ranges.reshape(blocks, 32),
        scan.intensity.reshape(blocks, 32),
    )  # fmt: skip
    # The simulated firing times, not the nominal block pace, stamp the packets.
    first_firing = scan.stamp + scan.times[0 :: 2 * BLOCKS_PER_PACKET, 0]
    out = []
    for stamp, (_, data) in zip(first_firing, packets, strict=True):
        packet = np.frombuffer(data, dtype=PACKET_DTYPE).copy()
        packet["stamp_us"] = np.round(np.mod(stamp, 3600.0) * 1e6).astype(np.uint64) % (
            3600 * 10**6
        )
        out.append((float(stamp), packet.tobytes()))
    return out


def check_packet(data: bytes, *, product: int = PRODUCT_VLP16) -> None:
    """Raise PacketError unless `data` is a data packet of `product` (size, block flags, byte)."""
    if len(data) != PACKET_BYTES:
        raise PacketError(f"packet of {len(data)} bytes, expected {PACKET_BYTES}")
    packet = np.frombuffer(data, dtype=PACKET_DTYPE)[0]
    if (packet["blocks"]["flag"] != BLOCK_FLAG).any():
        raise PacketError("packet blocks lack the 0xFFEE flag")
    if packet["product"] != product:
        raise PacketError(
            f"product byte 0x{int(packet['product']):02x} is not the stream's (0x{product:02x})"
        )


def decode_packets(
    packets: Sequence[tuple[float, bytes]],
    *,
    model: str = "VLP16",
    calibration: vd.Calibration | None = None,
    min_range_m: float = 0.1,
    max_range_m: float = 200.0,
) -> NDArray[np.float32]:
    """Decode one revolution's packets: (N, 8) x y z intensity time column ring return_type.

    The one code path for simulated and recorded scans (velodyne_decoder's ScanDecoder); rings are
    sorted by elevation (0 = lowest), axes REP-103 (x forward, y left, z up), metres.
    """
    if not packets:
        return np.zeros((0, 8), dtype=np.float32)
    spec = _model(model)
    for _, data in packets:
        check_packet(data, product=spec.product)
    config = vd.Config(
        model=getattr(vd.Model, model), calibration=calibration or ideal_calibration(model)
    )
    config.min_range = min_range_m
    config.max_range = max_range_m
    vector = vd.PacketVector([vd.VelodynePacket(stamp, data) for stamp, data in packets])
    _, points = vd.ScanDecoder(config).decode(vector)
    return np.asarray(points, dtype=np.float32).reshape(-1, 8)


__all__ = [
    "ENCODABLE",
    "PACKET_BYTES",
    "PacketError",
    "check_packet",
    "decode_packets",
    "elevations_deg",
    "encode_blocks",
    "encode_scan",
    "ideal_calibration",
]
