"""The robot-centred 2.5D height grid: one bincount-style pass over the points."""

from __future__ import annotations

import numpy as np

from perception.config import GridConfig
from perception.results import HeightGrid


def grid_shape(config: GridConfig) -> tuple[int, int]:
    """Cells along x and y for a grid configuration."""
    nx = int(np.ceil((config.x_range_m[1] - config.x_range_m[0]) / config.resolution_m - 1e-9))
    ny = int(np.ceil((config.y_range_m[1] - config.y_range_m[0]) / config.resolution_m - 1e-9))
    return nx, ny


def cell_index(x: np.ndarray, y: np.ndarray, config: GridConfig) -> np.ndarray:
    """Flat cell index `ix·ny + iy` per point (int32), −1 outside the grid."""
    nx, ny = grid_shape(config)
    inv = np.float32(1.0 / config.resolution_m)
    fx = (x - np.float32(config.x_range_m[0])) * inv
    fy = (y - np.float32(config.y_range_m[0])) * inv
    inside = (fx >= 0) & (fx < nx) & (fy >= 0) & (fy < ny)  # NaN is outside
    flat = fx.astype(np.int32) * np.int32(ny) + fy.astype(np.int32)
    flat[~inside] = -1
    return flat


def build_grid(z: np.ndarray, cells: np.ndarray, config: GridConfig) -> HeightGrid:
    """Per-cell count, mean, min and max of z (m) for points with `cells >= 0`; empty cells NaN."""
    nx, ny = grid_shape(config)
    size = nx * ny
    keep = cells >= 0
    c, zk = (cells, z) if keep.all() else (cells[keep], z[keep])
    count = np.bincount(c, minlength=size)
    total = np.bincount(c, weights=zk, minlength=size)
    lo = np.full(size, np.inf, dtype=np.float32)
    hi = np.full(size, -np.inf, dtype=np.float32)
    np.minimum.at(lo, c, zk)
    np.maximum.at(hi, c, zk)
    empty = count == 0
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = (total / count).astype(np.float32)
    mean[empty] = np.nan
    lo[empty] = np.nan
    hi[empty] = np.nan
    return HeightGrid(
        resolution=config.resolution_m,
        x_min=config.x_range_m[0],
        y_min=config.y_range_m[0],
        mean=mean.reshape(nx, ny),
        min=lo.reshape(nx, ny),
        max=hi.reshape(nx, ny),
        count=count.astype(np.int32).reshape(nx, ny),
        obstacle=np.zeros((nx, ny), dtype=bool),
    )
