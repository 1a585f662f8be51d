"""Ground: vectorised RANSAC plane over the grid's lowest points, optional terrain following."""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from perception.config import GroundConfig
from perception.results import GroundPlane, HeightGrid


def _plane_from_triples(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, ...]:
    # Unit normals (flipped to point up) and offsets of the planes through H point triples.
    normal = np.cross(b - a, c - a)
    length = np.linalg.norm(normal, axis=1)
    valid = length > 1e-9
    normal = normal / np.where(valid, length, 1.0)[:, None]
    normal *= np.where(normal[:, 2] < 0, -1.0, 1.0)[:, None]
    offset = -np.einsum("ij,ij->i", normal, a)
    return normal, offset, valid


def _acceptable(normal: np.ndarray, offset: np.ndarray, config: GroundConfig) -> np.ndarray:
    # Normal within max_tilt of +z; plane height at the origin near the expected ground height.
    ok = normal[:, 2] >= np.cos(np.radians(config.max_tilt_deg))
    if config.expected_height_m is not None and config.height_tolerance_m is not None:
        z0 = -offset / np.maximum(normal[:, 2], 1e-9)
        ok &= np.abs(z0 - config.expected_height_m) <= config.height_tolerance_m
    return ok


def _least_squares_plane(points: np.ndarray) -> tuple[np.ndarray, float]:
    # Total least squares: the normal is the smallest principal axis of the centred inliers.
    centre = points.mean(axis=0)
    _, _, vt = np.linalg.svd(points - centre, full_matrices=False)
    normal = vt[2] if vt[2, 2] >= 0 else -vt[2]
    return normal, float(-normal @ centre)


def fit_ground_plane(candidates: np.ndarray, config: GroundConfig) -> GroundPlane | None:
    """RANSAC plane through `(K, 3)` candidate points (m); None when no acceptable plane exists.

    All hypotheses are drawn and scored at once against a random sample of the candidates;
    the best is refined by least squares on its inliers. The plane's normal must stay within
    `max_tilt_deg` of +z, so a wall, however large, is never the ground.
    """
    candidates = np.asarray(candidates, dtype=np.float64)
    if len(candidates) < 3:
        return None
    rng = np.random.default_rng(config.seed)
    sample = candidates
    if len(candidates) > config.sample_points:
        sample = candidates[rng.choice(len(candidates), config.sample_points, replace=False)]
    picks = rng.integers(0, len(sample), size=(config.hypotheses, 3))
    normal, offset, valid = _plane_from_triples(
        sample[picks[:, 0]], sample[picks[:, 1]], sample[picks[:, 2]]
    )
    valid &= _acceptable(normal, offset, config)
    if not valid.any():
        return None
    normal, offset = normal[valid], offset[valid]
    residual = np.abs(sample @ normal.T + offset)  # (S, H) point-to-plane distances (m)
    score = (residual < config.distance_threshold_m).sum(axis=0)
    best = int(np.argmax(score))
    n_best, d_best = normal[best], float(offset[best])
    for _ in range(config.refine_iterations):
        inliers = np.abs(candidates @ n_best + d_best) < config.distance_threshold_m
        if inliers.sum() < 3:
            break
        n_new, d_new = _least_squares_plane(candidates[inliers])
        if not _acceptable(n_new[None], np.array([d_new]), config)[0]:
            break
        n_best, d_best = n_new, d_new
    inliers = np.abs(candidates @ n_best + d_best) < config.distance_threshold_m
    fraction = float(inliers.mean())
    if fraction < config.min_inlier_fraction or inliers.sum() < 3:
        return None
    return GroundPlane(normal=n_best, offset=d_best, inlier_fraction=fraction)


def grid_candidates(grid: HeightGrid) -> np.ndarray:
    """`(K, 3)` cell centre x, y and lowest z of every non-empty cell (the lower envelope)."""
    xs, ys = grid.cell_centres()
    filled = grid.count > 0
    return np.column_stack([xs[filled], ys[filled], grid.min[filled]])


def plane_height(plane: GroundPlane, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """z (m) of the plane above the points (x, y)."""
    a, b, c = plane.normal
    return -(plane.offset + a * x + b * y) / c


def ground_height_map(grid: HeightGrid, plane: GroundPlane, config: GroundConfig) -> np.ndarray:
    """Ground z (m) per cell: the plane, or with `local_window_m > 0` a terrain-following surface.

    Terrain following averages the lowest points of ground-like cells over a window, twice,
    keeping cells whose lowest point lies within the slope allowance of the current estimate;
    cells without ground-like neighbours keep the plane.
    """
    xs, ys = grid.cell_centres()
    base = plane_height(plane, xs, ys).astype(np.float32)
    if config.local_window_m <= 0:
        return base
    size = max(3, int(round(config.local_window_m / grid.resolution)) | 1)
    slope = np.tan(np.radians(config.max_slope_deg)) * config.local_window_m / 2
    band = config.distance_threshold_m + slope
    # Only flat cells inform the surface: a wall's lowest visible point may float above ground.
    flat_m = 2 * config.distance_threshold_m + grid.resolution * np.tan(
        np.radians(config.max_slope_deg)
    )
    filled = (grid.count > 0) & ((grid.max - grid.min) < flat_m)
    lowest = np.where(grid.count > 0, grid.min, 0.0).astype(np.float32)
    # Nor do cells standing above their neighbourhood's lowest point (a wall's far slice).
    floor = ndimage.minimum_filter(
        np.where(grid.count > 0, grid.min, np.inf).astype(np.float32), size=size, mode="nearest"
    )
    filled &= lowest - floor < band
    estimate = base
    for scale in (3.0, 1.0)[-config.terrain_passes :]:  # a wide first pass, then the band
        ground_like = filled & (np.abs(lowest - estimate) < band * scale)
        weight = ndimage.uniform_filter(ground_like.astype(np.float32), size=size, mode="constant")
        total = ndimage.uniform_filter(
            np.where(ground_like, lowest - base, 0.0).astype(np.float32), size=size, mode="constant"
        )
        with np.errstate(invalid="ignore", divide="ignore"):
            local = base + total / weight
        estimate = np.where(weight > 0, local, base).astype(np.float32)
    if config.follow_cell_minimum:
        # A cell whose lowest point sits on the smoothed surface is ground at that height:
        # kerbs and sidewalk edges stay sharp instead of being averaged away.
        own = filled & (np.abs(lowest - estimate) < config.distance_threshold_m)
        estimate = np.where(own, lowest, estimate).astype(np.float32)
    return estimate
