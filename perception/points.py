"""Points in base_link: pinhole back-projection of depth images and rigid transforms of clouds."""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from perception.errors import PerceptionError
from perception.results import Intrinsics


def check_extrinsic(extrinsic: np.ndarray) -> np.ndarray:
    """A validated 4×4 float64 rigid transform."""
    matrix = np.asarray(extrinsic, dtype=np.float64)
    if matrix.shape != (4, 4) or not np.isfinite(matrix).all():
        raise PerceptionError(f"extrinsic must be a finite 4x4 matrix, got shape {matrix.shape}")
    rotation = matrix[:3, :3]
    if not np.allclose(rotation @ rotation.T, np.eye(3), atol=1e-6):
        raise PerceptionError("extrinsic rotation is not orthonormal")
    return matrix


@lru_cache(maxsize=16)
def _pixel_rays(intrinsics: Intrinsics, rotation_bytes: bytes) -> np.ndarray:
    # rays[k] (base_link axes) so that point = depth_z · rays[k] + t, for pixel k = v·W + u.
    rotation = np.frombuffer(rotation_bytes, dtype=np.float64).reshape(3, 3)
    u = (np.arange(intrinsics.width) - intrinsics.cx) / intrinsics.fx
    v = (np.arange(intrinsics.height) - intrinsics.cy) / intrinsics.fy
    uu, vv = np.meshgrid(u, v)
    optical = np.stack([uu.ravel(), vv.ravel(), np.ones(uu.size)])  # (3, H·W), z-depth = 1
    rays = (rotation @ optical).astype(np.float32)
    rays.setflags(write=False)
    return rays


def pixel_rays(intrinsics: Intrinsics, rotation: np.ndarray | None = None) -> np.ndarray:
    """`(3, H·W)` float32 ray per pixel (row-major), unit z-depth, rotated into base_link."""
    rot = np.eye(3) if rotation is None else np.ascontiguousarray(rotation, dtype=np.float64)
    return _pixel_rays(intrinsics, rot.tobytes())


def depth_to_points(
    depth: np.ndarray, intrinsics: Intrinsics, *, extrinsic: np.ndarray | None = None
) -> np.ndarray:
    """`(H·W, 3)` float32 points (one per pixel, NaN where the depth is invalid).

    Without `extrinsic` the points are in the camera optical frame (x right, y down, z forward).
    """
    depth = np.asarray(depth, dtype=np.float32)
    if depth.shape != (intrinsics.height, intrinsics.width):
        raise PerceptionError(
            f"depth image is {depth.shape[1]}x{depth.shape[0]}, "
            f"intrinsics say {intrinsics.width}x{intrinsics.height}"
        )
    matrix = np.eye(4) if extrinsic is None else check_extrinsic(extrinsic)
    rays = pixel_rays(intrinsics, matrix[:3, :3])
    d = np.where(np.isfinite(depth) & (depth > 0), depth, np.nan).ravel()
    out = (rays * d).T + matrix[:3, 3].astype(np.float32)
    return np.ascontiguousarray(out, dtype=np.float32)


def transform_points(points: np.ndarray, extrinsic: np.ndarray) -> np.ndarray:
    """`(N, 3)` float32 points `extrinsic · p` (only the first three columns are used)."""
    matrix = check_extrinsic(extrinsic).astype(np.float32)
    return points[:, :3].astype(np.float32, copy=False) @ matrix[:3, :3].T + matrix[:3, 3]
