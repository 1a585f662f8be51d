"""A route over the circle map that hands the optimiser sub-goals when it is caught.

The robot keeps its heading, so its footprint (the envelope circles) is a fixed shape: a grid
cell is free when every robot circle, placed there, keeps `clearance` from every obstacle.
Shortest 8-connected path by Dijkstra (scipy's csgraph).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

_NEIGHBOURS = [(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)]


def free_space(
    xs: NDArray[np.float64],
    ys: NDArray[np.float64],
    obstacles: NDArray[np.float64],
    offsets: NDArray[np.complex128],
    radii: NDArray[np.float64],
    clearance: float,
) -> NDArray[np.bool_]:
    """`(ny, nx)` mask of robot positions keeping `clearance` (eq. 1) from all obstacles.

    `xs`, `ys` are evenly spaced cell centres. Each robot circle and obstacle blocks a disc of
    positions; only the cells of the disc's bounding window are visited.
    """
    free = np.ones((len(ys), len(xs)), dtype=bool)
    if len(xs) == 0 or len(ys) == 0:
        return free
    step_x = float(xs[1] - xs[0]) if len(xs) > 1 else 1.0
    step_y = float(ys[1] - ys[0]) if len(ys) > 1 else 1.0
    for offset, radius in zip(offsets, radii, strict=True):
        # The robot at p puts this circle at p + offset: it is blocked within `reach` of o - offset.
        centres = obstacles[:, 0] - offset.real, obstacles[:, 1] - offset.imag
        reach = obstacles[:, 2] + radius + clearance
        for cx, cy, rc in zip(*centres, reach, strict=True):
            i0 = max(0, int(np.floor((cx - rc - xs[0]) / step_x)))
            i1 = min(len(xs), int(np.ceil((cx + rc - xs[0]) / step_x)) + 1)
            j0 = max(0, int(np.floor((cy - rc - ys[0]) / step_y)))
            j1 = min(len(ys), int(np.ceil((cy + rc - ys[0]) / step_y)) + 1)
            if i0 >= i1 or j0 >= j1:
                continue
            dx = xs[i0:i1] - cx
            dy = ys[j0:j1] - cy
            free[j0:j1, i0:i1] &= dy[:, None] ** 2 + dx[None, :] ** 2 > rc * rc
    return free


def shortest_grid_path(
    free: NDArray[np.bool_], start: tuple[int, int], goal: tuple[int, int]
) -> list[tuple[int, int]] | None:
    """8-connected shortest path between two free cells (row, col), or None."""
    ny, nx = free.shape
    index = np.arange(ny * nx).reshape(ny, nx)
    rows, cols, weights = [], [], []
    for dr, dc in _NEIGHBOURS:
        src = free[max(0, -dr) : ny - max(0, dr), max(0, -dc) : nx - max(0, dc)]
        dst = free[max(0, dr) : ny + min(0, dr) or None, max(0, dc) : nx + min(0, dc) or None]
        both = src & dst
        a = index[max(0, -dr) : ny - max(0, dr), max(0, -dc) : nx - max(0, dc)][both]
        b = index[max(0, dr) : ny + min(0, dr) or None, max(0, dc) : nx + min(0, dc) or None][both]
        rows.append(a)
        cols.append(b)
        weights.append(np.full(len(a), np.hypot(dr, dc)))
    graph = coo_matrix(
        (np.concatenate(weights), (np.concatenate(rows), np.concatenate(cols))),
        shape=(ny * nx, ny * nx),
    ).tocsr()
    source = index[start]
    dist, pred = dijkstra(graph, indices=source, return_predecessors=True)
    target = index[goal]
    if not np.isfinite(dist[target]):
        return None
    path = [int(target)]
    while path[-1] != source:
        path.append(int(pred[path[-1]]))
    return [divmod(i, nx) for i in reversed(path)]


def plan_route(
    start: NDArray[np.float64],
    goal: NDArray[np.float64],
    obstacles: NDArray[np.float64],
    offsets: NDArray[np.complex128],
    radii: NDArray[np.float64],
    *,
    clearance: float,
    resolution: float,
    margin: float = 2.5,
    max_cells: int = 400,
    widen: bool = True,
) -> NDArray[np.float64] | None:
    """Route from `start` to `goal` (map metres) as an `(N, 2)` polyline, or None if none exists.

    First searched in the box around start and goal, widened by `margin` (or half their
    distance, if more) on every side; if no route lies in it and `widen`, in the box around
    every obstacle too. Only obstacles reaching into the area count, and the grid is coarsened so
    that an area never has more than `max_cells` cells along a side (a 30 m LiDAR view must
    not cost seconds).
    """
    body = float(np.max(np.abs(offsets)) + np.max(radii))
    spread = max(margin, 0.5 * float(np.hypot(*(goal[:2] - start[:2]))))
    lo = np.minimum(start[:2], goal[:2]) - spread - body
    hi = np.maximum(start[:2], goal[:2]) + spread + body
    route = _route_in_area(
        start, goal, obstacles, offsets, radii, clearance, resolution, max_cells, lo, hi
    )
    if route is None and widen and len(obstacles):
        wide_lo = np.minimum(lo, obstacles[:, :2].min(axis=0) - margin - body)
        wide_hi = np.maximum(hi, obstacles[:, :2].max(axis=0) + margin + body)
        if np.any(wide_lo < lo) or np.any(wide_hi > hi):
            # A detour this wide only needs a coarse grid: half the cells along a side.
            route = _route_in_area(
                start, goal, obstacles, offsets, radii, clearance, resolution, max_cells // 2,
                wide_lo, wide_hi,
            )  # fmt: skip
    return route


def _route_in_area(
    start: NDArray[np.float64],
    goal: NDArray[np.float64],
    obstacles: NDArray[np.float64],
    offsets: NDArray[np.complex128],
    radii: NDArray[np.float64],
    clearance: float,
    resolution: float,
    max_cells: int,
    lo: NDArray[np.float64],
    hi: NDArray[np.float64],
) -> NDArray[np.float64] | None:
    """The shortest grid route inside the box lo..hi (its edge counts as blocked)."""
    body = float(np.max(np.abs(offsets)) + np.max(radii))
    resolution = max(resolution, float((hi - lo).max()) / max_cells)
    if len(obstacles):
        reach = obstacles[:, 2] + body + clearance
        inside = np.all(
            (obstacles[:, :2] > lo - reach[:, None]) & (obstacles[:, :2] < hi + reach[:, None]),
            axis=1,
        )
        obstacles = obstacles[inside]
    xs = np.arange(lo[0], hi[0] + resolution, resolution)
    ys = np.arange(lo[1], hi[1] + resolution, resolution)
    free = (
        free_space(xs, ys, obstacles, offsets, radii, clearance)
        if len(obstacles)
        else np.ones((len(ys), len(xs)), bool)
    )

    def cell(p: NDArray[np.float64]) -> tuple[int, int]:
        return int(round((p[1] - lo[1]) / resolution)), int(round((p[0] - lo[0]) / resolution))

    s, g = cell(start), cell(goal)
    # The robot stands where it stands, and the goal is asked for: both count as free.
    free[s] = True
    free[g] = True
    cells = shortest_grid_path(free, s, g)
    if cells is None:
        return None
    route = np.array([[xs[c], ys[r]] for r, c in cells])
    route[0], route[-1] = start[:2], goal[:2]
    return route


def point_along(route: NDArray[np.float64], distance: float) -> NDArray[np.float64]:
    """The point `distance` metres along a polyline (its end if shorter)."""
    seg = np.hypot(*np.diff(route, axis=0).T)
    run = np.concatenate([[0.0], np.cumsum(seg)])
    if distance >= run[-1]:
        return route[-1].copy()
    return np.array([np.interp(distance, run, route[:, 0]), np.interp(distance, run, route[:, 1])])
