"""Obstacle cells above the ground, their connected components and the circles around them."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from perception.circles import chain_circles, cover_radius, enclosing_circle, fit_compact
from perception.config import CircleConfig, ObstacleConfig
from perception.results import HeightGrid

_STRUCTURE = {4: ndimage.generate_binary_structure(2, 1), 8: np.ones((3, 3), dtype=bool)}


@dataclass(frozen=True)
class Clusters:
    """Connected obstacle cells: `labels` per cell (0 none, k ≥ 1 cluster k), and kept ids."""

    labels: np.ndarray
    kept: np.ndarray


def obstacle_cells(
    cells: np.ndarray, height: np.ndarray, shape: tuple[int, int], config: ObstacleConfig
) -> tuple[np.ndarray, np.ndarray]:
    """Per point: inside the obstacle height band; per cell `(nx, ny)`: enough such points."""
    band = (height > config.min_height_m) & (height <= config.max_height_m) & (cells >= 0)
    count = np.bincount(cells[band], minlength=shape[0] * shape[1])
    return band, (count >= config.min_points_per_cell).reshape(shape)


def cluster_cells(mask: np.ndarray, config: ObstacleConfig) -> Clusters:
    """8- (or 4-) connected components of obstacle cells; those under min_cluster_cells dropped."""
    labels, n = ndimage.label(mask, structure=_STRUCTURE[config.connectivity])
    sizes = np.bincount(labels.ravel(), minlength=n + 1)
    kept = np.flatnonzero(sizes >= config.min_cluster_cells)
    kept = kept[kept > 0]
    return Clusters(labels=labels.astype(np.int32), kept=kept.astype(np.int32))


def envelope(
    clusters: Clusters,
    grid: HeightGrid,
    point_xy: np.ndarray,
    point_cell: np.ndarray,
    point_cluster: np.ndarray,
    config: CircleConfig,
) -> np.ndarray:
    """`(M, 3)` circles x, y, r (m) covering every cluster's obstacle points in the ground plane.

    `point_xy` are the obstacle-band points of kept clusters, `point_cell` their flat cell
    index and `point_cluster` their cluster id.
    A cluster that fits within `max_radius_m` gets one circle fitted to its per-cell point
    means; a larger one a chain of circles over its cell centres.
    """
    n_labels = int(clusters.labels.max()) + 1
    if len(clusters.kept) == 0:
        return np.zeros((0, 3))
    flat = clusters.labels.ravel()
    cell_ids = np.flatnonzero(flat)
    nx, ny = grid.shape
    res = grid.resolution
    cell_x = grid.x_min + (cell_ids // ny + 0.5) * res
    cell_y = grid.y_min + (cell_ids % ny + 0.5) * res
    # Per-cell mean of the obstacle points (the surface the sensor saw), for the arc fit.
    cell_of_point = point_cell
    size = nx * ny
    count = np.bincount(cell_of_point, minlength=size)[cell_ids]
    mean_x = np.bincount(cell_of_point, weights=point_xy[:, 0], minlength=size)[cell_ids]
    mean_y = np.bincount(cell_of_point, weights=point_xy[:, 1], minlength=size)[cell_ids]
    has = count > 0
    mean_x = np.where(has, mean_x / np.maximum(count, 1), cell_x)
    mean_y = np.where(has, mean_y / np.maximum(count, 1), cell_y)
    order = np.argsort(flat[cell_ids], kind="stable")
    ids_sorted = flat[cell_ids][order]
    starts = np.searchsorted(ids_sorted, clusters.kept)
    ends = np.searchsorted(ids_sorted, clusters.kept, side="right")
    pad = res * np.sqrt(0.5)  # half a cell diagonal: cell centre to its farthest corner (m)
    compact: list[tuple[float, float, float]] = []
    compact_ids: list[int] = []
    chains: list[np.ndarray] = []
    for cid, lo, hi in zip(clusters.kept, starts, ends, strict=True):
        sel = order[lo:hi]
        means = np.column_stack([mean_x[sel], mean_y[sel]])
        _, _, r_enc = enclosing_circle(means, iterations=16)
        if r_enc + pad > config.max_radius_m and len(sel) > 1:
            centres = np.column_stack([cell_x[sel], cell_y[sel]])
            chains.append(chain_circles(centres, pad, config))
        else:
            compact.append(fit_compact(means, config))
            compact_ids.append(int(cid))
    out = [np.asarray(compact, dtype=np.float64).reshape(-1, 3)]
    if compact:
        circles = out[0]
        slot = np.full(n_labels, -1, dtype=np.int64)
        slot[np.asarray(compact_ids)] = np.arange(len(compact_ids))
        owner = slot[point_cluster]
        mine = owner >= 0
        circles[:, 2] = cover_radius(circles, owner[mine], point_xy[mine])
    out.extend(chains)
    result = np.concatenate(out, axis=0)
    result[:, 2] += config.margin_m
    return result
