"""velodyne_decoder's StreamDecoder, decoding a revolution while it arrives instead of at its end.

`StreamDecoder.decode` buffers a revolution's packets and decodes all of them when the packet
that closes it arrives: 2.5–4 ms for a dual-return VLP-16 revolution on a 2-core machine, added
to every scan's latency. Here the same revolution boundaries are kept (velodyne_decoder 3's
`ScanBatcher`: a revolution closes on the packet whose last-block azimuth wraps past the first
packet's once more than half a turn is covered — that packet belongs to it — or, without it, when
the next packet would make it span more than `DURATION_S`), but packets are decoded
`CHUNK_PACKETS` at a time as they come, with velodyne_decoder's `ScanDecoder`, into one buffer;
the closing call decodes only the last few. Each piece's `time` column (relative to its own last
packet) is re-based onto the revolution's last packet and its `column` (the decoder numbers
the firings that returned anything, from 0) continued from the pieces before, so the points
equal StreamDecoder's (tests/octonav/test_chunked_decoder.py).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import velodyne_decoder as vd

CHUNK_PACKETS = 8  # packets decoded together while a revolution arrives (~5 ms of a VLP-16)
DURATION_S = 0.3  # velodyne_decoder's longest revolution (a sensor turning at ≥ ~3.3 Hz)
FULL_TURN = 36000  # azimuth units (0.01°)
_LAST_AZIMUTH = 11 * 100 + 2  # the 12th block's azimuth (blocks of 2 flag + 2 azimuth + 96)
_TIME, _COLUMN = 4, 5  # velodyne_decoder's point columns (octonav.sources.velodyne.COLUMNS)


def packet_azimuth(data: bytes) -> int:
    """The last block's azimuth (0.01°): the one velodyne_decoder's batcher cuts revolutions on."""
    return int.from_bytes(data[_LAST_AZIMUTH : _LAST_AZIMUTH + 2], "little")


class ChunkedStreamDecoder:
    """`vd.StreamDecoder`'s `decode(stamp, packet)` / `finish()`, decoding as packets arrive."""

    def __init__(self, config: vd.Config, *, chunk_packets: int = CHUNK_PACKETS) -> None:
        self.config = config
        self.chunk_packets = chunk_packets
        self._scan_decoder = vd.ScanDecoder(config)
        self._reset(-1)

    def _reset(self, initial_azimuth: int) -> None:
        self._initial = initial_azimuth
        self._coverage = 0
        self._first_host: float | None = None
        self._pending: list[Any] = []  # packets not decoded yet
        self._count = 0  # packets in this revolution
        self._points = np.empty((0, 8), np.float32)  # the revolution so far (its first rows)
        self._rows = 0
        self._base: float | None = None  # times are kept relative to this until the end
        self._last_pair: Any = None
        self._columns_before = 0

    def decode(self, stamp: float, packet: bytes) -> tuple[Any, np.ndarray] | None:
        """Take one packet received at `stamp`; the revolution it closes, or None."""
        azimuth = packet_azimuth(packet)
        if self._initial < 0:
            self._initial = azimuth
        overdue = None
        if self._first_host is not None and stamp - self._first_host > DURATION_S:
            overdue = self._close()  # too long a revolution: this packet opens the next one
            self._reset(self._last_azimuth)
        self._push(stamp, packet, azimuth)
        coverage = (azimuth - self._initial + FULL_TURN) % FULL_TURN
        closed = self._coverage > FULL_TURN // 2 and self._coverage > coverage
        self._coverage = coverage
        if not closed:
            return overdue
        scan = self._close()
        self._reset(azimuth)  # the closing packet's azimuth starts the next revolution
        return scan if overdue is None else overdue

    def finish(self) -> tuple[Any, np.ndarray] | None:
        """The partial revolution (as `StreamDecoder.finish`), or None when there is none."""
        if not self._count:
            return None
        scan = self._close()
        self._reset(-1)
        return scan

    def _push(self, stamp: float, packet: bytes, azimuth: int) -> None:
        if self._first_host is None:
            self._first_host = stamp
        # A list converts to the packet's bytes ~20× faster than a numpy array (0.3 ms).
        self._pending.append(vd.VelodynePacket(stamp, list(packet)))
        self._count += 1
        self._last_azimuth = azimuth
        if len(self._pending) >= self.chunk_packets:
            self._decode_pending()

    def _decode_pending(self) -> None:
        pending, self._pending = self._pending, []  # a piece that raises is dropped, not retried
        pair, points = self._scan_decoder.decode(vd.PacketVector(pending))
        self._last_pair = pair
        if self._base is None:
            self._base = _seconds(pair)
        points = np.asarray(points, np.float32)
        # A piece's times are relative to its own last packet, its columns start at 0.
        points[:, _TIME] += np.float32(_seconds(pair) - self._base)
        if len(points):
            # The decoder numbers the firings that returned anything, from 0 in each piece.
            points[:, _COLUMN] += np.float32(self._columns_before)
            self._columns_before = int(points[-1, _COLUMN]) + 1
        rows = self._rows + len(points)
        if rows > len(self._points):
            grown = np.empty((max(rows, 2 * len(self._points), 4096), 8), np.float32)
            grown[: self._rows] = self._points[: self._rows]
            self._points = grown
        self._points[self._rows : rows] = points
        self._rows = rows

    def _close(self) -> tuple[Any, np.ndarray]:
        if self._pending:
            self._decode_pending()
        points = self._points[: self._rows]
        if self._base is not None:  # relative to the revolution's last packet, as the decoder's
            points[:, _TIME] -= np.float32(_seconds(self._last_pair) - self._base)
        return self._last_pair, points


def _seconds(pair: Any) -> float:
    """The time a decoded piece's `time` column is relative to (its last packet's)."""
    device = getattr(pair, "device", None)
    return float(pair.host if device is None else device)


__all__ = ["CHUNK_PACKETS", "ChunkedStreamDecoder", "packet_azimuth"]
