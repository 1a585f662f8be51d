"""Small valid sensor files of every format the readers take, as bytes (header and fuzz tests)."""

from __future__ import annotations

import struct

import numpy as np

FIELDS = "FIELDS x y z intensity\nSIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 1\n"


def cloud(n: int = 50, seed: int = 0) -> np.ndarray:
    """`(n, 4)` float32 x y z intensity, a few metres around the sensor."""
    return np.random.default_rng(seed).uniform(-5, 5, (n, 4)).astype(np.float32)


def pcd(points: np.ndarray, data: str = "binary", *, promise: int | None = None) -> bytes:
    """A PCD of `points` (N, 4); `promise` overrides the header's point count."""
    n = len(points) if promise is None else promise
    head = (f"# .PCD v0.7\nVERSION 0.7\n{FIELDS}WIDTH {n}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\n"
            f"POINTS {n}\nDATA {data}\n").encode()  # fmt: skip
    if data == "ascii":
        return head + "".join(" ".join(f"{v:.6f}" for v in p) + "\n" for p in points).encode()
    if data == "binary":
        return head + points.astype("<f4").tobytes()
    import lzf

    columns = np.ascontiguousarray(points.astype("<f4").T).tobytes()  # field after field
    packed = lzf.compress(columns, 2 * len(columns) + 64) or b""  # random data grows
    return head + struct.pack("<II", len(packed), len(columns)) + packed


def ply(
    points: np.ndarray, fmt: str = "binary_little_endian", *, promise: int | None = None
) -> bytes:
    """A PLY of the points' x y z (float) and intensity."""
    n = len(points) if promise is None else promise
    head = (f"ply\nformat {fmt} 1.0\nelement vertex {n}\nproperty float x\nproperty float y\n"
            "property float z\nproperty float intensity\nend_header\n").encode()  # fmt: skip
    if fmt == "ascii":
        return head + "".join(" ".join(f"{v:.6f}" for v in p) + "\n" for p in points).encode()
    order = "<" if fmt == "binary_little_endian" else ">"
    return head + points.astype(f"{order}f4").tobytes()


def kitti(points: np.ndarray) -> bytes:
    """A KITTI .bin: float32 x y z reflectance per point."""
    return points.astype("<f4").tobytes()


def depth_png(shape: tuple[int, int] = (48, 64), suffix: str = ".png") -> bytes:
    """A 16-bit depth image in millimetres."""
    import cv2

    depth = np.random.default_rng(0).integers(0, 4000, shape).astype(np.uint16)
    ok, buf = cv2.imencode(suffix, depth)
    assert ok
    return buf.tobytes()
