"""Velodyne datagrams → scans: validation, assembly (decoded as packets come), a receiver thread."""

from __future__ import annotations

import logging
import socket
import struct
import sys
import threading
import time
from abc import ABC, abstractmethod
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import velodyne_decoder as vd

from octonav.runs.live.chunked_decoder import ChunkedStreamDecoder
from octonav.runs.live.handoff import LatestSlot
from octonav.sources.velodyne import (
    MAX_REJECTED_SHARE,
    MODEL_OF_PRODUCT,
    VelodyneSettings,
    packet_problem,
)

log = logging.getLogger(__name__)

PACKET_BYTES = 1206
BLOCK_FLAG = b"\xff\xee"
BLOCK_OFFSETS = tuple(range(0, 1200, 100))
MAX_DATAGRAM = 65535
FULL_SWEEP = 35000  # hundredths of a degree: a pending revolution this wide is complete
IDLE_FLUSH_S = 0.01  # a complete revolution is handed over after this long without packets
# The kernel's receive time of each datagram (Linux `SO_TIMESTAMPNS`, which Python does not
# name): how late the receiver thread read a packet, e.g. while another thread held the GIL.
SO_TIMESTAMPNS = getattr(socket, "SO_TIMESTAMPNS", 35 if sys.platform.startswith("linux") else 0)


@dataclass(frozen=True)
class Scan:
    """One assembled revolution with the arrival times of its packets (monotonic seconds)."""

    index: int
    stamp: float  # host wall-clock time (s) the decoder gives the scan
    points: np.ndarray  # (N, 8) x y z intensity time column ring return_type, sensor frame
    first_packet: float
    last_packet: float
    completed: float
    packets: int
    last_arrival: float | None = None  # monotonic s the kernel received the last packet


def malformation(data: bytes, model: str | None = None) -> str | None:
    """Why `data` is not a data packet (of `model`, if given), or None if it is one.

    Size, block flags (the reason names the byte), factory bytes, azimuths, distances: see
    `octonav.sources.velodyne.packet_problem`.
    """
    return packet_problem(data, model)


class RejectCounter(ABC):
    """What the Velodyne and Ouster assemblers share: a datagram's content never ends the stream.

    Subclasses implement `_feed` (one datagram, may raise on content) and `_restart` (drop the
    partial scan); `feed` counts any failure as a malformed datagram instead.
    """

    malformed: int
    _rejected: int  # since the last scan boundary
    last_reason: str

    def feed(self, data: bytes, wall: float, now: float) -> Scan | None:
        """Take one datagram received at `wall` (epoch s) / `now` (monotonic s)."""
        try:
            return self._feed(data, wall, now)
        except Exception as exc:  # content never ends the stream: counted, partial scan dropped
            self._reject(f"packet not handled: {type(exc).__name__}: {exc}")
            self._restart()
            return None

    @abstractmethod
    def _feed(self, data: bytes, wall: float, now: float) -> Scan | None:
        """One datagram; may raise on its content (`feed` counts that as malformed)."""

    @abstractmethod
    def _restart(self) -> None:
        """Drop the partial scan."""

    def _reject(self, reason: str) -> None:
        self.malformed += 1
        self._rejected += 1
        self.last_reason = reason
        if self.malformed <= 10 or self.malformed % 1000 == 0:
            log.warning("malformed datagram #%d: %s", self.malformed, reason)


class ScanAssembler(RejectCounter):
    """Feeds checked packets to a StreamDecoder (velodyne_decoder's boundaries, decoded as the
    packets come: `ChunkedStreamDecoder`); counts what it rejects.

    The stream's model is the one given, else the one the first valid packet names; a later
    packet of another model is malformed. A revolution with more than MAX_REJECTED_SHARE of
    its packets rejected is dropped (`scans_dropped`). Nothing a datagram holds raises.
    """

    def __init__(self, config: vd.Config | VelodyneSettings, *, gap_s: float) -> None:
        if isinstance(config, VelodyneSettings):
            self.settings = config
        else:  # a bare decoder config: its model (and calibration) fixed
            model = None if config.model is None else config.model.name
            self.settings = VelodyneSettings(model=model)
            self.settings._calibration = config.calibration
        self.model = self.settings.model
        self.gap_s = gap_s
        self.decoder: ChunkedStreamDecoder | None = None
        self.malformed = 0
        self.packets = 0
        self.scans = 0
        self.partials_dropped = 0
        self.scans_dropped = 0
        self.last_reason = ""
        self._rejected = 0  # since the last revolution boundary
        self._first: float | None = None
        self._last: float | None = None
        self._count = 0
        self._azimuth: int | None = None
        self._sweep = 0

    def _decoder_for(self, data: bytes) -> ChunkedStreamDecoder:
        if self.decoder is None:
            if self.model is None:  # the first valid packet fixes the stream's model
                self.model = MODEL_OF_PRODUCT[data[-1]]
            self.decoder = ChunkedStreamDecoder(self.settings.config(self.model))
        return self.decoder

    def _feed(self, data: bytes, wall: float, now: float) -> Scan | None:
        reason = malformation(data, self.model)
        if reason is not None:
            self._reject(reason)
            return None
        if self._last is not None and now - self._last > self.gap_s:
            self._restart()  # stale half-revolution from before an outage: never mixed in
        decoder = self._decoder_for(data)
        try:
            result = decoder.decode(wall, data)
        except Exception as exc:  # the decoder raises plain RuntimeErrors on bad packets
            self._reject(f"packet does not decode: {exc}")
            return None
        self.packets += 1
        scan = None
        if result is not None and self._first is not None and self._last is not None:
            scan = self._scan(*result)
            self._first, self._count, self._sweep = now, 0, 0
        azimuth = int.from_bytes(data[2:4], "little")
        if self._azimuth is not None and self._count:
            self._sweep += (azimuth - self._azimuth) % 36000
        self._azimuth = azimuth
        if self._first is None:
            self._first = now
        self._last = now
        self._count += 1
        return scan

    def idle(self, now: float) -> Scan | None:
        """The pending revolution, once packets have paused and it spans a full turn."""
        if not self._count or self._last is None or now - self._last < IDLE_FLUSH_S:
            return None
        if self._sweep < FULL_SWEEP or self.decoder is None:
            return None
        try:
            result = self.decoder.finish()
        except Exception as exc:  # as in `feed`: never fatal
            self._reject(f"revolution not decoded: {type(exc).__name__}: {exc}")
            result = None
        scan = None if result is None else self._scan(*result)
        self._restart()
        return scan

    def _scan(self, pair: Any, points: Any) -> Scan | None:
        """The revolution, or None (counted) when too many of its packets were rejected."""
        if self._first is None or self._last is None:
            raise RuntimeError("receiver: a scan ended before any packet was added")
        rejected, self._rejected = self._rejected, 0
        if rejected > MAX_REJECTED_SHARE * (self._count + rejected):
            self.scans_dropped += 1
            log.warning("revolution dropped: %d of its %d packets rejected (%s)", rejected,
                        self._count + rejected, self.last_reason)  # fmt: skip
            return None
        self.scans += 1
        return Scan(
            index=self.scans - 1, stamp=float(pair.host), points=np.asarray(points, np.float32),
            first_packet=self._first, last_packet=self._last, completed=time.monotonic(),
            packets=self._count,
        )  # fmt: skip

    def _restart(self) -> None:
        self.decoder = None  # a fresh one on the next valid packet
        if self._count and self._sweep < FULL_SWEEP:
            self.partials_dropped += 1
        self._first, self._last, self._count = None, None, 0
        self._azimuth, self._sweep = None, 0


class Receiver(threading.Thread):
    """Reads datagrams from a bound socket, assembles scans, offers each to a `LatestSlot`."""

    def __init__(
        self, sock: socket.socket, assembler: ScanAssembler, slot: LatestSlot[Scan],
        stop: threading.Event,
    ) -> None:  # fmt: skip
        super().__init__(name="octonav-live-receiver", daemon=True)
        self.sock = sock
        self.assembler = assembler
        self.slot = slot
        self.stop = stop
        self.datagrams = 0
        self.last_complete: float | None = None
        self.error: BaseException | None = None
        self.stamped = _enable_timestamps(sock)
        # Kernel receive time of the last few datagrams, by the time they were read: a scan's
        # last packet is one of them (malformed datagrams may have come after it).
        self._arrivals: dict[float, float] = {}

    def _offer(self, scan: Scan | None) -> None:
        if scan is not None:
            self.last_complete = scan.completed
            arrival = self._arrivals.get(scan.last_packet)
            self.slot.put(replace(scan, last_arrival=arrival))

    def _receive(self) -> tuple[bytes, float, float]:
        """One datagram, the monotonic time it was read, and when the kernel received it."""
        if not self.stamped:
            data = self.sock.recv(MAX_DATAGRAM)
            now = time.monotonic()
            return data, now, now
        data, ancillary, _, _ = self.sock.recvmsg(MAX_DATAGRAM, 64)
        now, wall = time.monotonic(), time.time()
        for level, kind, payload in ancillary:
            if level == socket.SOL_SOCKET and kind == SO_TIMESTAMPNS and len(payload) >= 16:
                seconds, nanoseconds = struct.unpack("qq", payload[:16])
                return data, now, now - max(0.0, wall - (seconds + nanoseconds * 1e-9))
        return data, now, now

    def run(self) -> None:
        """Receive until `stop` is set (the socket's timeout bounds each wait)."""
        try:
            while not self.stop.is_set():
                try:
                    data, now, arrival = self._receive()
                except TimeoutError:
                    self._offer(self.assembler.idle(time.monotonic()))
                    continue
                wall = time.time()
                self.datagrams += 1
                self._arrivals[now] = arrival
                if len(self._arrivals) > 16:
                    del self._arrivals[next(iter(self._arrivals))]
                self._offer(self.assembler.feed(data, wall, now))
        except BaseException as exc:  # handed to the processing thread, which re-raises
            if not self.stop.is_set():
                self.error = exc
                log.debug("receiver stopped: %s", exc)  # the live loop reports it, once


def _enable_timestamps(sock: socket.socket) -> bool:
    """Ask the kernel to stamp each datagram's arrival; False where it cannot."""
    if not SO_TIMESTAMPNS:
        return False
    try:
        sock.setsockopt(socket.SOL_SOCKET, SO_TIMESTAMPNS, 1)
    except OSError:
        return False
    return True
