"""`detect`: depth image or LiDAR scan → ground plane, obstacle circles and per-point labels."""

from __future__ import annotations

import time
from dataclasses import replace
from functools import lru_cache

import numpy as np

from perception.config import PerceptionConfig
from perception.errors import PerceptionError
from perception.grid import build_grid, cell_index
from perception.ground import grid_candidates, ground_height_map, search_ground
from perception.obstacles import cluster_cells, envelope, in_band, obstacle_cells
from perception.points import check_extrinsic, pixel_rays
from perception.results import LABEL_GROUND, LABEL_OBSTACLE, Detection, GroundPlane, Intrinsics
from perception.terrain import local_plane_heights

assert LABEL_GROUND == 1  # labels reuse the boolean ground mask's bytes

Xyz = tuple[np.ndarray, np.ndarray, np.ndarray]


def _depth_points(
    depth: np.ndarray, intrinsics: Intrinsics | None, matrix: np.ndarray, config: PerceptionConfig
) -> Xyz:
    # One base_link point per pixel (float32, NaN where the depth is invalid or out of range).
    if intrinsics is None:
        raise PerceptionError("a depth image needs intrinsics (fx, fy, cx, cy)")
    if depth.shape != (intrinsics.height, intrinsics.width):
        raise PerceptionError(
            f"depth image is {depth.shape[1]}x{depth.shape[0]}, "
            f"intrinsics say {intrinsics.width}x{intrinsics.height}"
        )
    d = depth.reshape(-1)
    if np.issubdtype(d.dtype, np.integer):  # raw sensor units (Kinect mm, TUM 1/5000 m)
        d = d.astype(np.float32) * np.float32(1.0 / config.depth.depth_scale)
    d = d.astype(np.float32, copy=False)
    with np.errstate(invalid="ignore"):
        valid = (d > 0) & (d >= config.range.min_m) & (d <= config.range.max_m)  # NaN/inf fail
    d = np.where(valid, d, np.float32(np.nan))
    rays = pixel_rays(intrinsics, matrix[:3, :3])
    t = matrix[:3, 3].astype(np.float32)
    return rays[0] * d + t[0], rays[1] * d + t[1], rays[2] * d + t[2]


def _cloud_points(points: np.ndarray, matrix: np.ndarray, config: PerceptionConfig) -> Xyz:
    # One base_link point per input point; range (m) is measured in the sensor frame.
    if points.shape[1] < 3:
        raise PerceptionError(f"a point cloud must be (N, 3+), got shape {points.shape}")
    p = points[:, :3].astype(np.float32, copy=False)
    px, py, pz = p[:, 0], p[:, 1], p[:, 2]
    r2 = px * px + py * py + pz * pz
    with np.errstate(invalid="ignore"):
        valid = (r2 >= np.float32(config.range.min_m**2)) & (
            r2 <= np.float32(config.range.max_m**2)
        )
    rot = matrix[:3, :3].astype(np.float32)
    t = matrix[:3, 3].astype(np.float32)
    invalid = ~valid
    out = []
    for k in range(3):
        # Only the rotation's non-zero terms: a level mount (most LiDARs) is one add per row.
        terms = [(rot[k, j], p_) for j, p_ in enumerate((px, py, pz)) if rot[k, j] != 0]
        row = px * np.float32(0) if not terms else terms[0][1] * terms[0][0]
        for weight, values in terms[1:]:
            row += weight * values
        row += t[k]
        np.copyto(row, np.float32(np.nan), where=invalid)
        out.append(row)
    return out[0], out[1], out[2]


def _points(
    data: np.ndarray, intrinsics: Intrinsics | None, matrix: np.ndarray, config: PerceptionConfig
) -> Xyz:
    if data.size == 0:
        return tuple(np.zeros(0, np.float32) for _ in range(3))  # type: ignore[return-value]
    if data.ndim == 2 and intrinsics is None and 3 <= data.shape[1] <= 16:
        return _cloud_points(data, matrix, config)
    if data.ndim == 2:
        return _depth_points(data, intrinsics, matrix, config)
    raise PerceptionError(f"data must be (N, 3+) points or an (H, W) depth image, got {data.shape}")


@lru_cache(maxsize=8)
def _lattice(shape: tuple[int, ...], stride: int) -> np.ndarray | None:
    # Flat indices of every stride-th pixel in both directions (None for stride 1).
    if stride <= 1:
        return None
    return np.arange(shape[0] * shape[1]).reshape(shape)[::stride, ::stride].ravel()


def _ground_band(
    mask: np.ndarray, cells: np.ndarray, config: PerceptionConfig
) -> np.ndarray | np.float32:
    # Ground band (m) per point: tighter in obstacle cells, where a wall's base would pass.
    band = np.float32(config.ground.distance_threshold_m)
    tight = config.ground.obstacle_cell_threshold_m
    if tight is None or tight >= band:
        return band
    per_cell = np.where(mask.ravel(), np.float32(tight), band).astype(np.float32)
    return np.append(per_cell, band)[cells]


def detect(
    data: np.ndarray,
    config: PerceptionConfig,
    *,
    intrinsics: Intrinsics | None = None,
    extrinsic: np.ndarray | None = None,
) -> Detection:
    """Ground plane, obstacle circles `(M, 3)` and per-point labels for one frame.

    `data` is an `(N, 3+)` point array in the sensor frame or an `(H, W)` depth image (with
    `intrinsics`): float in metres, or integer raw units divided by `config.depth.depth_scale`.
    `extrinsic` (4×4 base_link ← sensor) overrides the config's mount. No usable point gives
    status "empty", no ground plane "no_ground" (also a plane outside the ground's limits: the
    message names its tilt and height); neither raises.
    Every array below has one entry per input point (pixel), invalid ones NaN: no gathers.
    """
    clock = time.perf_counter
    start = clock()
    timing: dict[str, float] = {}
    data = np.asarray(data)
    if not np.issubdtype(data.dtype, np.number):
        raise PerceptionError(f"data must be numeric, got dtype {data.dtype}")
    matrix = config.extrinsic if extrinsic is None else check_extrinsic(extrinsic)
    x, y, z = _points(data, intrinsics, matrix, config)
    labels = np.zeros(len(x), dtype=np.uint8)
    mark = clock()
    timing["points"] = (mark - start) * 1e3

    cells = cell_index(x, y, config.grid)
    # Grid, ground and obstacle cells from every stride-th pixel of a depth image (labels and
    # the circles' cover still use every pixel).
    is_depth = data.ndim == 2 and x.size == data.size  # an (H, W) image: one point per pixel
    lattice = _lattice(data.shape, config.depth.stride) if is_depth else None
    if lattice is None:
        xs_, ys_, zs_, cs_ = x, y, z, cells
    else:
        xs_, ys_, zs_, cs_ = x[lattice], y[lattice], z[lattice], cells[lattice]
    grid = build_grid(zs_, cs_, config.grid)
    timing["grid"] = (clock() - mark) * 1e3
    mark = clock()

    def finish(status: str, circles: np.ndarray, ground: GroundPlane | None, msg: str) -> Detection:
        timing["total"] = (clock() - start) * 1e3
        return Detection(circles, ground, status, labels, grid, timing, msg)

    no_circles = np.zeros((0, 3))
    if not grid.count.any():
        return finish("empty", no_circles, None, "no valid point inside the range and grid")
    search = search_ground(grid_candidates(grid), config.ground)
    ground = search.plane
    timing["ground"] = (clock() - mark) * 1e3
    mark = clock()
    status, message, assumed = "ok", "", False
    if ground is None:
        status, message = "no_ground", search.message
        expected = config.ground.expected_height_m
        if not config.ground.fallback_to_expected or expected is None:
            return finish(status, no_circles, None, message)
        # Obstacles still matter without usable ground (a wall ahead, clutter all round):
        # measure them from the mount's floor; the message says they rest on that assumption.
        message += "; obstacles measured from the expected ground height"
        ground = GroundPlane(np.array([0.0, 0.0, 1.0]), -expected, 0.0)
        assumed = True

    # Height above the local ground (m): the cell's ground z, tilted with the plane inside it,
    # folded into one per-cell offset so the per-point work is three multiply-adds.
    a, b, c = ground.normal
    gx, gy = -a / c, -b / c  # ground slope dz/dx, dz/dy
    xs, ys = grid.cell_centres()
    terrain = (
        config.ground if not assumed else config.ground.model_copy(update={"local_window_m": 0.0})
    )
    surface = ground_height_map(grid, ground, terrain)
    offset = np.append((surface - gx * xs - gy * ys).ravel(), np.nan).astype(np.float32)
    height = offset[cells]
    np.subtract(z, height, out=height)
    height -= np.float32(gx) * x
    height -= np.float32(gy) * y
    if config.ground.local_planes and not assumed:
        height = local_plane_heights(x, y, height, cells, grid, band_m=config.ground.fit_band_m)
    height_s = height if lattice is None else height[lattice]
    with np.errstate(invalid="ignore"):
        stats = obstacle_cells(cs_, height_s, grid.shape, config.obstacles)
        is_ground = np.abs(height) <= _ground_band(stats.mask, cells, config)
        band = stats.band if lattice is None else in_band(height, config.obstacles)
    clusters = cluster_cells(stats.mask, config.obstacles)
    kept_cells = clusters.kept_cells
    kept_flat = np.append(kept_cells.ravel(), False)
    is_obstacle = band & kept_flat[cells]
    obstacle_at = np.flatnonzero(is_obstacle)
    fit = obstacle_at if lattice is None else np.flatnonzero(stats.band & kept_flat[cs_])
    timing["obstacles"] = (clock() - mark) * 1e3
    mark = clock()

    circles = envelope(
        clusters,
        grid,
        stats,
        (xs_[fit], ys_[fit]),
        cs_[fit],
        config.circles,
        # Every full-resolution obstacle pixel, gathered once (a fraction of the image).
        cover=None
        if lattice is None
        else (x[obstacle_at], y[obstacle_at], cells[obstacle_at], None),
        origin=(float(matrix[0, 3]), float(matrix[1, 3])),
    )
    timing["circles"] = (clock() - mark) * 1e3
    labels = is_ground.view(np.uint8)  # True → 1 = LABEL_GROUND, without a copy
    labels[obstacle_at] = LABEL_OBSTACLE
    grid = replace(grid, obstacle=kept_cells)
    return finish(status, circles, None if assumed else ground, message)
