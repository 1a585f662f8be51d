"""Obstacle cells above the ground, their connected components and the circles around them."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from perception.circles import (
    bounding_circles,
    chain_circles_points,
    cover_radius,
    fit_compact_groups,
    near_side_bulge,
    sagitta_ratio,
    tile_groups,
)
from perception.config import CircleConfig, ObstacleConfig
from perception.filters import label_cells
from perception.results import HeightGrid

# A cluster (or tile) is compact, one circle, when its visible surface bows toward the sensor
# (a pole's arc, a person's front, an arc clipped by the view: bow ≥ 0.15 of the half-width)
# or is a thick blob (RMS ≥ 0.185 of it off a smooth curve: an open laptop from above, 0.19);
# walls and the insides of L and U shapes are thin surfaces (their tiles: bow ≤ 0.14 and
# thickness ≤ 0.17 on the raycast scenes).
COMPACT_BOW = 0.15
COMPACT_THICKNESS = 0.185


@dataclass(frozen=True)
class ObstacleCells:
    """Obstacle-band points (per point) and cells (count per cell, and the obstacle mask)."""

    band: np.ndarray
    count: np.ndarray
    mask: np.ndarray


@dataclass(frozen=True)
class Clusters:
    """Connected obstacle cells: `labels` per cell (0 none, k ≥ 1 cluster k), and kept ids."""

    labels: np.ndarray
    kept: np.ndarray

    @property
    def kept_cells(self) -> np.ndarray:
        """Boolean `(nx, ny)` mask of cells in kept clusters."""
        keep = np.zeros(int(self.labels.max()) + 1, dtype=bool)
        keep[self.kept] = True
        return keep[self.labels] & (self.labels > 0)


def in_band(height: np.ndarray, config: ObstacleConfig) -> np.ndarray:
    """Points between the obstacle height and the overhang limit above the ground (m)."""
    return (height > np.float32(config.min_height_m)) & (height <= np.float32(config.max_height_m))


def obstacle_cells(
    cells: np.ndarray, height: np.ndarray, shape: tuple[int, int], config: ObstacleConfig
) -> ObstacleCells:
    """Points inside the obstacle height band (m above ground) and cells with enough of them."""
    band = in_band(height, config)
    size = shape[0] * shape[1]
    c = np.where(band, cells, size)  # out-of-band points go to the spare bin
    count = np.bincount(c, minlength=size + 1)[:size]
    mask = (count >= config.min_points_per_cell).reshape(shape)
    return ObstacleCells(band=band, count=count, mask=mask)


def cluster_cells(mask: np.ndarray, config: ObstacleConfig) -> Clusters:
    """8- (or 4-) connected components of obstacle cells; those under min_cluster_cells dropped."""
    labels, n = label_cells(mask, config.connectivity)
    sizes = np.bincount(labels.ravel(), minlength=n + 1)
    kept = np.flatnonzero(sizes >= config.min_cluster_cells)
    kept = kept[kept > 0]
    return Clusters(labels=labels.astype(np.int32), kept=kept.astype(np.int32))


def envelope(
    clusters: Clusters,
    grid: HeightGrid,
    stats: ObstacleCells,
    point_xy: tuple[np.ndarray, np.ndarray],
    point_cell: np.ndarray,
    config: CircleConfig,
    *,
    cover: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray | None] | None = None,
    origin: tuple[float, float] = (0.0, 0.0),
) -> np.ndarray:
    """`(M, 3)` circles x, y, r (m) covering every kept cluster's obstacle points.

    `point_xy` and `point_cell` are the obstacle points of kept clusters and their cells;
    `cover` = (x, y, cell, mask) over all points, `mask` marking those the circles must
    cover (None: every point given; default: the fit points themselves); `origin` is the
    sensor's x, y (m).
    A cluster wider than `max_radius_m` is first cut into tiles along its principal axes.
    Every cluster or tile gets one circle fitted to its per-cell (or sub-cell) point means,
    grown to cover them. It is kept when it is compact by geometry: within `max_radius_m`, and
    its sensor-facing side reaches at most `max_bulge_m` beyond the points, or its visible
    surface bows toward the sensor or is thick (a pole's arc, a person, a chair, a crate's
    corner). The others (walls, fences, L and U shapes, vehicle sides) become chains of
    circles centred on their points, none reaching more than `max_bulge_m` beyond them
    (`chain_circles_points`).
    """
    if len(clusters.kept) == 0:
        return np.zeros((0, 3))
    n_labels = int(clusters.labels.max()) + 1
    nx, ny = grid.shape
    res = grid.resolution
    keep = np.zeros(n_labels, dtype=bool)
    keep[clusters.kept] = True
    flat = clusters.labels.ravel()
    cell_ids = np.flatnonzero(keep[flat] & (flat > 0))
    group = flat[cell_ids]
    centres = np.column_stack(
        [grid.x_min + (cell_ids // ny + 0.5) * res, grid.y_min + (cell_ids % ny + 0.5) * res]
    )
    # Per-cell mean of the obstacle points (the surface the sensor saw), for the arc fit.
    count = stats.count[cell_ids]
    sums = np.column_stack(
        [np.bincount(point_cell, weights=w, minlength=nx * ny)[cell_ids] for w in point_xy]
    )
    means = np.where((count > 0)[:, None], sums / np.maximum(count, 1)[:, None], centres)
    # A cluster wider than max_radius_m is cut into tiles first (two people side by side, a
    # wall's stretches); each tile is then judged like a cluster of its own.
    pad = res * np.sqrt(0.5)  # half a cell diagonal: cell centre to its farthest corner (m)
    box = bounding_circles(means, group, n_labels)
    cells_per = np.bincount(group, minlength=n_labels)
    large = (box[:, 2] + pad > config.max_radius_m) & (cells_per > 1)
    piece = group.astype(np.int64)
    cut = large[group]
    if cut.any():
        piece[cut] = n_labels + tile_groups(
            centres[cut], group[cut], n_labels, config.max_radius_m - pad
        )
    _, owner = np.unique(piece, return_inverse=True)
    owner = owner.reshape(-1)
    n_kept = int(owner.max()) + 1
    if config.subcells > 1:
        fit_xy, fit_cell = _subcell_means(point_xy, point_cell, cell_ids, grid, config.subcells)
        fit_owner = owner[fit_cell]
    else:
        fit_xy, fit_owner = means, owner
    noise = 0.25 * res / config.subcells
    single = fit_compact_groups(fit_xy, fit_owner, n_kept, config, noise_m=noise)
    single[:, 2] = cover_radius(single, fit_owner, fit_xy)
    with np.errstate(invalid="ignore"):
        is_compact = np.isfinite(single).all(axis=1) & (single[:, 2] <= config.max_radius_m)
    # The shape tests run only where they decide something: the bow and thickness on circles
    # within the size limit, the (costlier) near-side bulge on those neither test made compact.
    if is_compact.any():
        xy_s, owner_s, slot = _only(is_compact, fit_xy, fit_owner)
        bow, thick = sagitta_ratio(xy_s, owner_s, len(slot), origin)
        with np.errstate(invalid="ignore"):
            shaped = (bow >= COMPACT_BOW) | (thick >= COMPACT_THICKNESS)
        if not shaped.all():
            undecided = np.zeros(n_kept, dtype=bool)
            undecided[slot[~shaped]] = True
            xy_b, owner_b, slot_b = _only(undecided, fit_xy, fit_owner)
            bulge = near_side_bulge(single[slot_b], xy_b, owner_b, origin)
            shaped[~shaped] = bulge <= config.max_bulge_m
        is_compact[slot] = shaped
    parts = [np.zeros((0, 3))]
    if is_compact.any():
        cslot = np.full(n_kept, -1, dtype=np.int64)
        cslot[is_compact] = np.arange(int(is_compact.sum()))
        circles = single[is_compact]
        owner_c = cslot[owner]
        mine = owner_c >= 0
        # Only points in cells reaching beyond their circle can grow it: check just those.
        cell_owner = np.full(nx * ny, -1, dtype=np.int64)
        cell_owner[cell_ids[mine]] = owner_c[mine]
        near = np.abs(centres[mine] - circles[owner_c[mine], :2]) + res / 2
        outside = np.sqrt((near * near).sum(axis=1)) > circles[owner_c[mine], 2]
        cell_owner[cell_ids[mine][~outside]] = -1
        if cover is None:
            cover_x, cover_y = point_xy
            pts_owner = cell_owner[point_cell]
            check = np.flatnonzero(pts_owner >= 0)
        else:  # index the full arrays only where a point can push a radius out
            cover_x, cover_y, cover_cell, cover_mask = cover
            pts_owner = np.append(cell_owner, -1)[cover_cell]
            inside = pts_owner >= 0
            check = np.flatnonzero(inside if cover_mask is None else inside & cover_mask)
        owner_check = pts_owner[check]
        centre_x = circles[:, 0].astype(np.float32)
        centre_y = circles[:, 1].astype(np.float32)
        dx = cover_x[check] - centre_x[owner_check]
        dy = cover_y[check] - centre_y[owner_check]
        reach = np.sqrt(dx * dx + dy * dy).astype(np.float64) + 1e-6  # float32 rounding (m)
        np.maximum.at(circles[:, 2], owner_check, reach)
        parts.append(circles)
    if not is_compact.all():
        chained = ~is_compact[owner]
        chain_cells = cell_ids[chained]
        rank_of_cell = np.full(nx * ny + 1, -1, dtype=np.int64)
        rank_of_cell[chain_cells] = np.arange(len(chain_cells))
        if cover is None:
            px, py = point_xy
            rank = rank_of_cell[point_cell]
            pick = np.flatnonzero(rank >= 0)
        else:
            px, py, cover_cell, cover_mask = cover
            rank = rank_of_cell[cover_cell]
            pick = np.flatnonzero(rank >= 0 if cover_mask is None else (rank >= 0) & cover_mask)
        parts.append(
            chain_circles_points(
                px[pick], py[pick], rank[pick], chain_cells // ny, chain_cells % ny,
                owner[chained], (grid.x_min, grid.y_min), res, config.max_bulge_m,
            )
        )  # fmt: skip
    result = np.concatenate(parts, axis=0)
    result[:, 2] += config.margin_m
    return result


def _only(
    need: np.ndarray, xy: np.ndarray, owner: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    # The points of the groups marked in `need`, their group renumbered 0 … S−1, and the
    # original id of each of those S groups.
    pick = need[owner]
    renumber = np.cumsum(need) - 1
    return xy[pick], renumber[owner[pick]], np.flatnonzero(need)


def _subcell_means(
    point_xy: tuple[np.ndarray, np.ndarray],
    point_cell: np.ndarray,
    cell_ids: np.ndarray,
    grid: HeightGrid,
    subcells: int,
) -> tuple[np.ndarray, np.ndarray]:
    # Mean x, y (m) of the points in each occupied sub-cell (subcells × subcells per cell),
    # and the index into `cell_ids` of the cell holding it: finer arc samples for a coarse grid.
    _, ny = grid.shape
    compact_id = np.full(grid.shape[0] * ny, -1, dtype=np.intp)
    compact_id[cell_ids] = np.arange(len(cell_ids))
    scale = subcells / grid.resolution
    fx = (point_xy[0] - grid.x_min) * scale
    fy = (point_xy[1] - grid.y_min) * scale
    ix, iy = fx.astype(np.intp), fy.astype(np.intp)
    if subcells & (subcells - 1) == 0:  # a power of two: a bit mask, not an integer division
        ix &= subcells - 1
        iy &= subcells - 1
    else:
        ix %= subcells
        iy %= subcells
    sub = ix * subcells + iy
    key = compact_id[point_cell] * subcells * subcells + sub
    size = len(cell_ids) * subcells * subcells
    count = np.bincount(key, minlength=size)
    filled = np.flatnonzero(count)
    mean = np.column_stack(
        [np.bincount(key, weights=w, minlength=size)[filled] / count[filled] for w in point_xy]
    )
    return mean, filled // (subcells * subcells)
