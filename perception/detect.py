"""`detect`: depth image or LiDAR scan → ground plane, obstacle circles and per-point labels."""

from __future__ import annotations

import time

import numpy as np

from perception.config import PerceptionConfig
from perception.errors import PerceptionError
from perception.grid import build_grid, cell_index
from perception.ground import fit_ground_plane, grid_candidates, ground_height_map
from perception.obstacles import cluster_cells, envelope, obstacle_cells
from perception.points import check_extrinsic, pixel_rays
from perception.results import (
    LABEL_GROUND,
    LABEL_OBSTACLE,
    Detection,
    GroundPlane,
    HeightGrid,
    Intrinsics,
)


def _depth_points(
    depth: np.ndarray, intrinsics: Intrinsics | None, matrix: np.ndarray, config: PerceptionConfig
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, int]:
    # Valid in-range pixels → x, y, z (base_link, float32) and their flat pixel index.
    if intrinsics is None:
        raise PerceptionError("a depth image needs intrinsics (fx, fy, cx, cy)")
    if depth.shape != (intrinsics.height, intrinsics.width):
        raise PerceptionError(
            f"depth image is {depth.shape[1]}x{depth.shape[0]}, "
            f"intrinsics say {intrinsics.width}x{intrinsics.height}"
        )
    flat = depth.reshape(-1)
    if flat.dtype != np.float32:
        flat = flat.astype(np.float32)
    with np.errstate(invalid="ignore"):
        valid = (flat >= config.range.min_m) & (flat <= config.range.max_m)  # NaN/inf fail
    index = np.flatnonzero(valid)
    d = flat[index]
    rays = pixel_rays(intrinsics, matrix[:3, :3])
    t = matrix[:3, 3].astype(np.float32)
    x = rays[0, index] * d + t[0]
    y = rays[1, index] * d + t[1]
    z = rays[2, index] * d + t[2]
    return x, y, z, index, flat.size


def _cloud_points(
    points: np.ndarray, matrix: np.ndarray, config: PerceptionConfig
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, int]:
    # Finite in-range points (range measured in the sensor frame) → base_link x, y, z.
    if points.ndim != 2 or points.shape[1] < 3:
        raise PerceptionError(f"a point cloud must be (N, 3+), got shape {points.shape}")
    p = points[:, :3]
    if p.dtype != np.float32:
        p = p.astype(np.float32)
    r2 = np.einsum("ij,ij->i", p, p)
    with np.errstate(invalid="ignore"):
        valid = (r2 >= config.range.min_m**2) & (r2 <= config.range.max_m**2)
    index = np.flatnonzero(valid)
    q = p[index]
    rot = matrix[:3, :3].astype(np.float32)
    t = matrix[:3, 3].astype(np.float32)
    x = q @ rot[0] + t[0]
    y = q @ rot[1] + t[1]
    z = q @ rot[2] + t[2]
    return x, y, z, index, len(points)


def detect(
    data: np.ndarray,
    config: PerceptionConfig,
    *,
    intrinsics: Intrinsics | None = None,
    extrinsic: np.ndarray | None = None,
) -> Detection:
    """Ground plane, obstacle circles `(M, 3)` and per-point labels for one frame.

    `data` is an `(N, 3+)` point array in the sensor frame or an `(H, W)` depth image in
    metres (with `intrinsics`). `extrinsic` (4×4 base_link ← sensor) overrides the config's
    mount. No usable point gives status "empty", no ground plane "no_ground"; neither raises.
    """
    clock = time.perf_counter
    start = clock()
    timing: dict[str, float] = {}
    data = np.asarray(data)
    if not np.issubdtype(data.dtype, np.number):
        raise PerceptionError(f"data must be numeric, got dtype {data.dtype}")
    matrix = config.extrinsic if extrinsic is None else check_extrinsic(extrinsic)
    if data.ndim == 2 and data.shape[1] in (3, 4, 5, 6) and intrinsics is None:
        x, y, z, index, n_input = _cloud_points(data, matrix, config)
    elif data.ndim == 2:
        x, y, z, index, n_input = _depth_points(data, intrinsics, matrix, config)
    else:
        raise PerceptionError(
            f"data must be (N, 3+) points or an (H, W) depth image, got {data.shape}"
        )
    labels = np.zeros(n_input, dtype=np.uint8)
    mark = clock()
    timing["points"] = (mark - start) * 1e3

    cells = cell_index(x, y, config.grid)
    inside = cells >= 0
    if not inside.all():  # points off the grid are "other" (label 0) from here on
        keep_in = np.flatnonzero(inside)
        x, y, z, index, cells = x[keep_in], y[keep_in], z[keep_in], index[keep_in], cells[keep_in]
    grid = build_grid(z, cells, config.grid)
    timing["grid"] = (clock() - mark) * 1e3
    mark = clock()

    def finish(status: str, circles: np.ndarray, ground: GroundPlane | None, msg: str) -> Detection:
        timing["total"] = (clock() - start) * 1e3
        return Detection(circles, ground, status, labels, grid, timing, msg)

    no_circles = np.zeros((0, 3))
    if len(cells) == 0:
        return finish("empty", no_circles, None, "no valid point inside the range and grid")
    ground = fit_ground_plane(grid_candidates(grid), config.ground)
    timing["ground"] = (clock() - mark) * 1e3
    mark = clock()
    if ground is None:
        return finish("no_ground", no_circles, None, "no plane within the tilt/height limits")

    # Height above the local ground (m): the cell's ground z, tilted with the plane inside it,
    # folded into one per-cell offset so the per-point work is three multiply-adds.
    a, b, c = ground.normal
    gx, gy = -a / c, -b / c  # ground slope dz/dx, dz/dy
    xs, ys = grid.cell_centres()
    surface = ground_height_map(grid, ground, config.ground)
    offset = (surface - gx * xs - gy * ys).astype(np.float32).ravel()
    height = z - offset[cells] - np.float32(gx) * x - np.float32(gy) * y
    is_ground = np.abs(height) <= np.float32(config.ground.distance_threshold_m)
    stats = obstacle_cells(cells, height, x, y, grid.shape, config.obstacles)
    clusters = cluster_cells(stats.mask, config.obstacles)
    kept_cells = clusters.kept_cells
    obs = np.flatnonzero(stats.band & kept_cells.ravel()[cells])
    obs_cells = cells[obs]
    timing["obstacles"] = (clock() - mark) * 1e3
    mark = clock()

    circles = envelope(clusters, grid, stats, (x[obs], y[obs]), obs_cells, config.circles)
    timing["circles"] = (clock() - mark) * 1e3
    labels[index[is_ground]] = LABEL_GROUND
    labels[index[obs]] = LABEL_OBSTACLE
    obstacle_grid = HeightGrid(
        resolution=grid.resolution,
        x_min=grid.x_min,
        y_min=grid.y_min,
        mean=grid.mean,
        min=grid.min,
        max=grid.max,
        count=grid.count,
        obstacle=kept_cells,
    )
    grid = obstacle_grid
    return finish("ok", circles, ground, "")
