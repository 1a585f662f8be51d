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
    """Flat cell index `ix·ny + iy` per point (intp); `nx·ny` (a spare bin) off the grid or NaN."""
    nx, ny = grid_shape(config)
    inv = np.float32(1.0 / config.resolution_m)
    fx = (x - np.float32(config.x_range_m[0])) * inv  # cell coordinates (cells, float32)
    fy = (y - np.float32(config.y_range_m[0])) * inv
    with np.errstate(invalid="ignore"):
        inside = (fx >= 0) & (fx < nx) & (fy >= 0) & (fy < ny)  # NaN is outside
        flat = np.floor(fx) * np.float32(ny) + np.floor(fy)  # exact below 2**24 cells
    np.copyto(flat, np.float32(nx * ny), where=~inside)
    flat = flat.astype(np.intp)
    return flat


def build_grid(z: np.ndarray, cells: np.ndarray, config: GridConfig) -> HeightGrid:
    """Per-cell count, mean, min and max of z (m); cells from `cell_index`; empty cells NaN."""
    nx, ny = grid_shape(config)
    size = nx * ny
    count = np.bincount(cells, minlength=size + 1)[:size]
    total = np.bincount(cells, weights=z, minlength=size + 1)[:size]
    lo = np.full(size + 1, np.inf, dtype=np.float32)
    hi = np.full(size + 1, -np.inf, dtype=np.float32)
    with np.errstate(invalid="ignore"):  # NaN points all fall in the spare bin
        np.minimum.at(lo, cells, z)
        np.maximum.at(hi, cells, z)
    lo, hi = lo[:size], hi[:size]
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
