"""Readers for sensor files on disk: KITTI .bin, PCD/PLY, depth PNG/TIFF, camera intrinsics."""

from __future__ import annotations

import contextlib
import json
import os
import re
import sys
import xml.etree.ElementTree as ET
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from perception.errors import SensorFileError
from perception.results import Intrinsics

KITTI_COLUMNS = 4  # x, y, z, reflectance (float32 each)


def _existing(path: str | Path) -> Path:
    path = Path(path)
    if not path.is_file():
        raise SensorFileError(f"{path}: no such file")
    return path


def read_kitti_bin(path: str | Path) -> np.ndarray:
    """A KITTI Velodyne scan: `(N, 4)` float32 x, y, z (m, LiDAR frame) and reflectance."""
    path = _existing(path)
    size = path.stat().st_size
    if size % (4 * KITTI_COLUMNS):
        raise SensorFileError(
            f"{path}: {size} bytes is not a whole number of 16-byte KITTI points (truncated?)"
        )
    scan = np.fromfile(path, dtype="<f4").reshape(-1, KITTI_COLUMNS).astype(np.float32, copy=False)
    return scan[np.isfinite(scan).all(axis=1)]  # a NaN/inf point is no measurement


def read_pcd_shape(path: str | Path) -> tuple[int, int]:
    """`(height, width)` from a PCD header; height 1 means unorganized."""
    path = _existing(path)
    with path.open("rb") as handle:
        header = handle.read(4096).decode("latin-1")
    width = re.search(r"^WIDTH\s+(\d+)", header, re.MULTILINE)
    height = re.search(r"^HEIGHT\s+(\d+)", header, re.MULTILINE)
    if width is None or height is None:
        raise SensorFileError(f"{path}: not a PCD file (no WIDTH/HEIGHT in the header)")
    return int(height.group(1)), int(width.group(1))


def read_point_cloud(path: str | Path, *, keep_invalid: bool = False) -> np.ndarray:
    """Points `(N, 3)` float32 from a PCD (ascii, binary, PCL binary_compressed) or PLY file.

    Every file is checked against its header (point counts, sizes): a file holding less than
    its header promises is a `SensorFileError`. Organized clouds lose their non-finite points
    unless `keep_invalid=True`, which keeps one row per pixel in row-major order (pixel
    (u, v) is row v·width + u).
    """
    from perception.pcd import read_pcd
    from perception.ply import read_ply

    path = _existing(path)
    suffix = path.suffix.lower()
    if suffix not in {".pcd", ".ply"}:
        raise SensorFileError(f"{path}: unsupported point-cloud format (use .pcd or .ply)")
    if suffix == ".pcd":
        points, _ = read_pcd(path)
    else:
        ply = read_ply(path)
        points = _open3d_ply(path) if ply is None else ply
    if keep_invalid:
        return points
    return points[np.isfinite(points).all(axis=1)]


def _open3d_ply(path: Path) -> np.ndarray:
    """A PLY layout left to Open3D (faces first, list properties), its stdout kept clean."""
    import open3d as o3d

    from perception.ply import read_ply_header

    expected = read_ply_header(path, path.read_bytes()[: 1 << 16]).vertices
    with _stdout_to_stderr():  # Open3D's C++ warnings would land between JSON lines
        cloud = o3d.t.io.read_point_cloud(
            path, remove_nan_points=False, remove_infinite_points=False
        )
    if "positions" not in cloud.point:
        raise SensorFileError(f"{path}: no x y z points could be read")
    points = cloud.point.positions.numpy().astype(np.float32, copy=False)
    if len(points) != expected:
        raise SensorFileError(
            f"{path}: PLY header promises {expected} vertices, read {len(points)}"
        )
    return points


@contextlib.contextmanager
def _stdout_to_stderr() -> Iterator[None]:
    """File descriptor 1 pointed at 2 for the block (C++ libraries print to it directly)."""
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        os.dup2(2, 1)
        yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)


def read_depth_image(
    path: str | Path,
    *,
    depth_scale: float = 1000.0,
    expected_shape: tuple[int, int] | None = None,
) -> np.ndarray:
    """A depth image `(H, W)` float32 in metres; 0, NaN and inf become NaN (invalid).

    Integer images (16-bit PNG/TIFF) are divided by `depth_scale` (units per metre: 1000 for
    millimetres, 5000 for TUM RGB-D); float images are taken as metres.
    """
    import cv2

    path = _existing(path)
    if not (np.isfinite(depth_scale) and depth_scale > 0.0):
        raise SensorFileError(f"{path}: depth scale {depth_scale} must be a finite number > 0")
    raw: np.ndarray | None = (
        read_pgm16(path) if path.suffix.lower() == ".pgm"
        else cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    )  # fmt: skip
    if raw is None:
        raise SensorFileError(f"{path}: not a readable image")
    if raw.ndim != 2:
        raise SensorFileError(f"{path}: depth must be single-channel, got shape {raw.shape}")
    if expected_shape is not None and raw.shape != tuple(expected_shape):
        raise SensorFileError(
            f"{path}: depth image is {raw.shape[1]}x{raw.shape[0]}, "
            f"expected {expected_shape[1]}x{expected_shape[0]}"
        )
    if raw.dtype in (np.uint8, np.int8):
        raise SensorFileError(
            f"{path}: 8-bit image: depth needs 16-bit integers (mm) or 32-bit floats (m)"
        )
    if np.issubdtype(raw.dtype, np.integer):
        depth = raw.astype(np.float32) * np.float32(1.0 / depth_scale)
    else:
        depth = raw.astype(np.float32, copy=False)
    depth[~np.isfinite(depth) | (depth <= 0.0)] = np.nan
    return depth


_PGM_HEADER = re.compile(
    rb"P5(?:\s+|#[^\n]*\n)+?(\d+)(?:\s+|#[^\n]*\n)+?(\d+)"
    rb"(?:\s+|#[^\n]*\n)+?(\d+)\s"
)


def read_pgm16(path: str | Path) -> np.ndarray:
    """A binary (P5) 16-bit PGM as `(H, W)` uint16; its header is checked against its data.

    16-bit PGM samples are big-endian (Netpbm); maxval must be 256..65535 (an 8-bit PGM has no
    depth resolution) and no sample may exceed it.
    """
    path = _existing(path)
    data = path.read_bytes()
    match = _PGM_HEADER.match(data)
    if match is None:
        raise SensorFileError(f"{path}: not a binary PGM (P5 width height maxval header)")
    width, height, maxval = (int(v) for v in match.groups())
    if not 0 < maxval < 65536:
        raise SensorFileError(f"{path}: PGM maxval {maxval} outside 1..65535")
    if maxval < 256:
        raise SensorFileError(
            f"{path}: 8-bit PGM (maxval {maxval}): depth needs 16 bits (maxval 256..65535)"
        )
    if width <= 0 or height <= 0:
        raise SensorFileError(f"{path}: PGM of {width}x{height} pixels")
    body = data[match.end() :]
    need = width * height * 2
    if len(body) != need:
        raise SensorFileError(
            f"{path}: PGM header says {width}x{height} 16-bit pixels ({need} bytes), the file "
            f"holds {len(body)} (truncated?)"
        )
    image = np.frombuffer(body, dtype=">u2").reshape(height, width).astype(np.uint16)
    if int(image.max(initial=0)) > maxval:
        raise SensorFileError(f"{path}: PGM sample {int(image.max())} exceeds maxval {maxval}")
    return image


def intrinsics_from_values(
    fx: float, fy: float, cx: float, cy: float, *, width: int = 640, height: int = 480
) -> Intrinsics:
    """Intrinsics from fx fy cx cy (pixels) and the image size; all finite, fx fy > 0."""
    if not all(np.isfinite([fx, fy, cx, cy])) or fx <= 0 or fy <= 0:
        raise SensorFileError(
            f"intrinsics fx {fx} fy {fy} cx {cx} cy {cy}: need finite numbers, fx and fy > 0"
        )
    if not (np.isfinite([width, height]).all() and 0 < width <= 1 << 16 and 0 < height <= 1 << 16):
        raise SensorFileError(f"intrinsics image size {width}x{height}: need 1-65536 pixels")
    return Intrinsics(width=int(width), height=int(height), fx=fx, fy=fy, cx=cx, cy=cy)


def read_intrinsics(path: str | Path, *, width: int = 640, height: int = 480) -> Intrinsics:
    """Intrinsics from an Open3D intrinsic JSON, a PCL/OpenNI grabber XML or a text `fx fy cx cy`.

    The text form may add `width height` as fifth and sixth values; otherwise `width`/`height`.
    """
    path = _existing(path)
    text = path.read_text(errors="replace")
    try:
        if path.suffix.lower() == ".json":
            data = json.loads(text)
            k = np.asarray(data["intrinsic_matrix"], dtype=float).reshape(3, 3).T  # column-major
            return _checked(path, float(k[0, 0]), float(k[1, 1]), float(k[0, 2]), float(k[1, 2]),
                            width=float(data.get("width", width)),
                            height=float(data.get("height", height)))  # fmt: skip
        if path.suffix.lower() == ".xml":
            body = re.sub(r"<\?xml[^>]*\?>", "", text)
            root = ET.fromstring(f"<root>{body}</root>")
            node = next((n for n in (root.find("depth"), root.find("rgb")) if n is not None), root)
            keys = ("focal_length_x", "focal_length_y", "principal_point_x", "principal_point_y")
            fx, fy, cx, cy = (float(node.findtext(key)) for key in keys)  # type: ignore[arg-type]
            return _checked(path, fx, fy, cx, cy, width=width, height=height)
        values = [float(v) for v in re.split(r"[\s,]+", text.strip()) if v]
    except SensorFileError:
        raise
    except (KeyError, ValueError, TypeError, ET.ParseError) as exc:
        raise SensorFileError(f"{path}: cannot read intrinsics: {exc}") from None
    if len(values) not in (4, 6):
        raise SensorFileError(f"{path}: expected 'fx fy cx cy [width height]', got {len(values)}")
    if len(values) == 6:
        width, height = values[4], values[5]  # type: ignore[assignment]
    return _checked(path, *values[:4], width=width, height=height)


def _checked(
    path: Path, fx: float, fy: float, cx: float, cy: float, *, width: float, height: float
) -> Intrinsics:
    """`intrinsics_from_values`, its error naming the file; the size whole pixels."""
    try:
        if width != int(width) or height != int(height):
            raise SensorFileError(f"image size {width}x{height} is not whole pixels")
        return intrinsics_from_values(fx, fy, cx, cy, width=int(width), height=int(height))
    except (SensorFileError, OverflowError, ValueError) as exc:
        raise SensorFileError(f"{path}: {exc}") from None


def depth_from_organized(points: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """The z field of an organized optical-frame cloud as an `(H, W)` depth image (NaN invalid)."""
    if len(points) != shape[0] * shape[1]:
        raise SensorFileError(
            f"organized cloud has {len(points)} points, not {shape[0]}×{shape[1]}"
        )
    depth = points[:, 2].reshape(shape).astype(np.float32, copy=True)
    depth[~np.isfinite(depth) | (depth <= 0.0)] = np.nan
    return depth
