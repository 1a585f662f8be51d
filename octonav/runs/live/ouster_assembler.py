"""Ouster UDP lidar packets → complete frames through ouster-sdk's FrameBatcher, packets checked."""

from __future__ import annotations

import logging
import time
from pathlib import Path
from typing import Any

import numpy as np

from octonav.runs.live.receiver import RejectCounter, Scan
from octonav.sources.ouster import describe_info, frame_points, ouster_sdk, read_metadata

log = logging.getLogger(__name__)

# Rated ranges (m) of the families; a packet with many returns beyond it is not a sensor's.
RATED_RANGE_M = {"OS0": 100.0, "OS1": 240.0, "OS2": 450.0}
MAX_FAR_SHARE = 0.1
MAX_REJECTED_SHARE = 0.2  # of a frame's packets: more and the frame is dropped


class OusterAssembler(RejectCounter):
    """The `ScanAssembler` interface for an Ouster sensor described by its metadata JSON.

    A datagram of the IMU packet size is ignored; any other size, column measurement ids that are
    out of range or not consecutive, or implausible ranges are malformed (counted, never fatal).
    """

    def __init__(self, meta: Path | str, *, returns: str = "first", gap_s: float = 0.3) -> None:
        self.core = core = ouster_sdk().core
        self.info = read_metadata(meta)
        self.format = core.PacketFormat(self.info)
        self.size = int(self.format.lidar_packet_size)
        self.imu_size = int(self.format.imu_packet_size)
        self.columns = int(self.info.format.columns_per_frame)
        family = str(self.info.prod_line).replace("-", "")[:3].upper()
        self.rated_mm = RATED_RANGE_M.get(family, 450.0) * 1000.0
        self.lut = core.XYZLut(self.info)
        self.returns = returns
        self.gap_s = gap_s
        self.model = describe_info(self.info)
        self.malformed = 0
        self.packets = 0
        self.scans = 0
        self.partials_dropped = 0
        self.scans_dropped = 0
        self.last_reason = ""
        self._restart()

    def _restart(self) -> None:
        if getattr(self, "_count", 0):
            self.partials_dropped += 1
        self.batcher = self.core.FrameBatcher(self.info)
        self.frame = self.core.LidarFrame(self.info)
        self._first: float | None = None
        self._last: float | None = None
        self._count = 0
        self._rejected = 0

    def problem(self, data: bytes) -> str | None:
        """Why a datagram is not a lidar packet of this sensor (None if it is one)."""
        if len(data) != self.size:
            return (f"datagram of {len(data)} bytes (a {self.info.prod_line} lidar packet has "
                    f"{self.size})")  # fmt: skip
        buf = np.frombuffer(data, dtype=np.uint8)
        ids = np.asarray(self.format.packet_header(self.core.ColHeader.MEASUREMENT_ID, buf))
        if (ids >= self.columns).any() or (np.diff(ids.astype(np.int64)) != 1).any():
            return "column measurement ids out of range or not consecutive"
        rng = np.asarray(self.format.packet_field(self.core.ChanField.RANGE, buf))
        returns = max(int((rng > 0).sum()), 1)
        if (rng > self.rated_mm).sum() / returns > MAX_FAR_SHARE:
            return f"ranges beyond the {self.info.prod_line}'s rated {self.rated_mm / 1000:.0f} m"
        return None

    def _feed(self, data: bytes, wall: float, now: float) -> Scan | None:
        if len(data) == self.imu_size and self.imu_size != self.size:
            return None  # IMU packets share the stream in some set-ups: not lidar data
        reason = self.problem(data)
        if reason is not None:
            self._reject(reason)
            return None
        if self._last is not None and now - self._last > self.gap_s:
            self._restart()  # a frame begun before an outage is never completed with new data
        packet = self.core.LidarPacket(self.format)
        packet.buf[:] = np.frombuffer(data, dtype=np.uint8)
        packet.host_timestamp = int(wall * 1e9)
        released = self.batcher.batch(packet, self.frame)
        self.packets += 1
        if self._first is None:
            self._first = now
        self._last = now
        self._count += 1
        if released or self.frame.complete():
            scan = self._scan(wall)
            self._count = 0
            self._restart()
            return scan
        return None

    def idle(self, now: float) -> Scan | None:
        """Frames are released by their last packet; nothing is pending between them."""
        return None

    def _scan(self, wall: float) -> Scan | None:
        if self._first is None or self._last is None:
            raise RuntimeError("ouster receiver: a frame ended before any packet was added")
        rejected = self._rejected
        if rejected > MAX_REJECTED_SHARE * (self._count + rejected):
            self.scans_dropped += 1
            return None
        self.scans += 1
        return Scan(
            index=self.scans - 1, stamp=wall,
            points=frame_points(self.frame, self.lut, returns=self.returns),
            first_packet=self._first, last_packet=self._last, completed=time.monotonic(),
            packets=self._count,
        )  # fmt: skip


def make_assembler(settings: Any, *, gap_s: float) -> Any:
    """A `ScanAssembler` for Velodyne settings, an `OusterAssembler` for `OusterLive`."""
    from octonav.runs.live.receiver import ScanAssembler

    if isinstance(settings, OusterLive):
        return OusterAssembler(settings.meta, returns=settings.returns, gap_s=gap_s)
    return ScanAssembler(settings, gap_s=gap_s)


class OusterLive:
    """What a live Ouster run needs: its metadata (checked at once) and the returns to keep."""

    def __init__(self, meta: Path | str, returns: str = "first") -> None:
        read_metadata(meta)
        self.meta = Path(meta)
        self.returns = returns
