"""Obstacle MarkerArrays serialised fast: rosbags-made byte templates patched per circle."""

from __future__ import annotations

import struct
from dataclasses import dataclass
from typing import Any

import numpy as np

MARKER_ARRAY = "visualization_msgs/msg/MarkerArray"
SENTINEL_X, SENTINEL_Y, SENTINEL_D = 1111.125, 2222.25, 3333.5
SENTINEL_TIME = 1212121212.34375  # s; no real marker carries it


def _sec_nsec(stamp: float) -> tuple[int, int]:
    """As `msgtypes.stamp_msg` splits float seconds."""
    ns = int(round(stamp * 1e9))
    return ns // 1_000_000_000, ns % 1_000_000_000


SENTINEL_STAMP = struct.pack("<iI", *_sec_nsec(SENTINEL_TIME))


@dataclass(frozen=True)
class _Chunk:
    """One cylinder marker's bytes (with the padding before it) and where to patch them."""

    data: bytes
    stamp: tuple[int, ...]
    xy: tuple[int, ...]
    diameter: tuple[int, ...]
    ident: int


def _find(data: bytes, value: bytes) -> tuple[int, ...]:
    found, start = [], data.find(value)
    while start >= 0:
        found.append(start)
        start = data.find(value, start + 1)
    return tuple(found)


class MarkerSerializer:
    """`marker_array_msg(...)` serialised (ROS1 or CDR) at a fraction of rosbags' cost.

    A cylinder's bytes differ between circles only in stamp, id, x, y and diameter, and in
    CDR by the alignment phase its start falls on. Templates per phase are cut from rosbags'
    own serialisations of sentinel arrays and checked against rosbags at construction; if
    they disagree, `serialize` uses rosbags.
    """

    def __init__(self, store: Any, *, ros1: bool, frame_id: str, height: float = 0.5) -> None:
        self.store, self.ros1, self.frame_id, self.height = store, ros1, frame_id, height
        self.base = 0 if ros1 else 4  # CDR aligns after the 4-byte encapsulation header
        stamp = SENTINEL_TIME
        sentinel = [SENTINEL_X, SENTINEL_Y, SENTINEL_D / 2]
        arrays = [self.slow(stamp, np.tile(sentinel, (n, 1))) for n in range(11)]
        self.head = arrays[0]
        self.head_stamps = _find(self.head, SENTINEL_STAMP)
        raw: dict[int, list[bytes]] = {}
        for prev, cur in zip(arrays, arrays[1:], strict=False):
            raw.setdefault(self._phase(len(prev)), []).append(cur[len(prev) :])
        self.chunks = {phase: self._chunk(found) for phase, found in raw.items()}
        rng = np.random.default_rng(0)
        probes = [np.c_[rng.uniform(-9, 9, (n, 2)), rng.uniform(0.01, 2, n)] for n in (0, 1, 2, 5)]
        self.ok = all(self.serialize(12.5, p) == self.slow(12.5, p) for p in probes)

    def _phase(self, length: int) -> int:
        return 0 if self.ros1 else (length - self.base) % 8

    def _chunk(self, found: list[bytes]) -> _Chunk:
        first, second = found[0], found[1]  # same phase, ids differ (k and k + period)
        differ = [i for i, (a, b) in enumerate(zip(first, second, strict=True)) if a != b]
        xy = _find(first, struct.pack("<dd", SENTINEL_X, SENTINEL_Y))
        diameter = _find(first, struct.pack("<dd", SENTINEL_D, SENTINEL_D))
        return _Chunk(first, _find(first, SENTINEL_STAMP), xy, diameter, differ[0])

    def slow(self, stamp: float, circles: np.ndarray) -> bytes:
        """rosbags' serialisation of the same message."""
        from octonav.sinks.bagio import marker_array_msg

        msg = marker_array_msg(self.store, stamp, circles, frame_id=self.frame_id,
                               height=self.height)  # fmt: skip
        if self.ros1:
            return bytes(self.store.serialize_ros1(msg, MARKER_ARRAY))
        return bytes(self.store.serialize_cdr(msg, MARKER_ARRAY))

    def serialize(self, stamp: float, circles: np.ndarray) -> bytes:
        """Bytes of the MarkerArray: a DELETEALL, then one cylinder per circle `(x, y, r)`."""
        rows = np.asarray(circles, dtype=float).reshape(-1, np.shape(circles)[-1] or 3)[:, :3]
        if not getattr(self, "ok", True):
            return self.slow(stamp, rows)
        sec, nsec = _sec_nsec(stamp)
        out = bytearray(self.head)
        struct.pack_into("<I", out, self.base, len(rows) + 1)
        for at in self.head_stamps:
            struct.pack_into("<iI", out, at, sec, nsec)
        chunk = self.chunks.get(self._phase(len(out)))
        if chunk is None or self._phase(len(out) + len(chunk.data)) != self._phase(len(out)):
            return self.slow(stamp, rows)  # not one repeating layout: never seen, but be safe
        n = len(rows)
        if n == 0:
            return bytes(out)
        body = np.tile(np.frombuffer(chunk.data, np.uint8), (n, 1))

        def put(offset: int, values: np.ndarray) -> None:
            raw = np.ascontiguousarray(values).view(np.uint8).reshape(n, -1)
            body[:, offset : offset + raw.shape[1]] = raw

        stamps = np.tile(np.array([sec, nsec], dtype="<u4").view(np.uint8), (n, 1))
        for offset in chunk.stamp:
            body[:, offset : offset + 8] = stamps
        for offset in chunk.xy:
            put(offset, rows[:, :2].astype("<f8"))
        for offset in chunk.diameter:
            put(offset, np.repeat(2 * rows[:, 2:3], 2, axis=1).astype("<f8"))
        put(chunk.ident, np.arange(n, dtype="<i4")[:, None])
        return bytes(out) + body.tobytes()
