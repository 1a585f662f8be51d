"""A route over the circle map that hands the optimiser sub-goals when it is caught.

The robot keeps its heading, so its footprint (the envelope circles) is a fixed shape: a grid
cell is free when every robot circle, placed there, keeps `clearance` from every obstacle.
Shortest 8-connected path by Dijkstra (scipy's csgraph), coarse to fine: a coarse grid first;
where it finds nothing, the same grid with every cell counted free that any point of it could
be — if even that has no path, none exists and the fine grid is never searched. The grid path
is then pulled straight (string pulling) wherever the free cells allow, so the route cuts the
corners the footprint allows.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.ndimage import maximum_filter
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

_NEIGHBOURS = np.array([(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)])
_STEP_COST = np.hypot(_NEIGHBOURS[:, 0], _NEIGHBOURS[:, 1])
_AROUND = np.array([(dr, dc) for dr in range(-2, 3) for dc in range(-2, 3)])  # a 5 × 5 window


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
    positions; all discs are rasterised at once, each over a window of the largest disc's size.
    """
    return free_spaces(xs, ys, obstacles, offsets, radii, (clearance,))[0]


def free_spaces(
    xs: NDArray[np.float64],
    ys: NDArray[np.float64],
    obstacles: NDArray[np.float64],
    offsets: NDArray[np.complex128],
    radii: NDArray[np.float64],
    clearances: tuple[float, ...],
) -> list[NDArray[np.bool_]]:
    """`free_space` for several clearances from one pass over the discs."""
    masks = [np.ones((len(ys), len(xs)), dtype=bool) for _ in clearances]
    if len(xs) == 0 or len(ys) == 0 or len(obstacles) == 0:
        return masks
    step_x = float(xs[1] - xs[0]) if len(xs) > 1 else 1.0
    step_y = float(ys[1] - ys[0]) if len(ys) > 1 else 1.0
    # The robot at p puts circle k at p + offset_k: it is blocked within `reach` of o - offset_k.
    cx = (obstacles[None, :, 0] - offsets.real[:, None]).ravel()
    cy = (obstacles[None, :, 1] - offsets.imag[:, None]).ravel()
    base = (obstacles[None, :, 2] + radii[:, None]).ravel()
    widest = base + max(clearances)
    i0 = np.floor((cx - widest - xs[0]) / step_x).astype(np.int64)
    j0 = np.floor((cy - widest - ys[0]) / step_y).astype(np.int64)
    wx = int(np.ceil(2.0 * widest.max() / step_x)) + 2
    wy = int(np.ceil(2.0 * widest.max() / step_y)) + 2
    ii = i0[:, None] + np.arange(wx)[None, :]  # (D, wx) column of every window cell
    jj = j0[:, None] + np.arange(wy)[None, :]  # (D, wy)
    d2 = (ys[0] + jj * step_y - cy[:, None])[:, :, None] ** 2 + (xs[0] + ii * step_x - cx[:, None])[
        :, None, :
    ] ** 2
    inside = ((ii >= 0) & (ii < len(xs)))[:, None, :] & ((jj >= 0) & (jj < len(ys)))[:, :, None]
    for mask, clearance in zip(masks, clearances, strict=True):
        reach = base + clearance
        d, j, i = np.nonzero((d2 <= (reach * reach)[:, None, None]) & inside)
        mask[jj[d, j], ii[d, i]] = False
    return masks


@dataclass(frozen=True)
class RouteField:
    """Shortest distances to the goal over one grid's free cells, and the next cell toward it.

    One Dijkstra from the goal serves every start: while the obstacles stay, a robot that left
    its route (a mover made it step aside) gets a new route without a new search.
    """

    lo: NDArray[np.float64]  # centre of cell (0, 0), map metres
    resolution: float
    shape: tuple[int, int]  # (ny, nx)
    number: NDArray[np.int32]  # flat cell index -> node, -1 where blocked
    nodes: NDArray[np.int64]  # node -> flat cell index
    dist: NDArray[np.float64]  # node -> metres to the goal along the grid (inf: cut off)
    pred: NDArray[np.int32]  # node -> the next node toward the goal
    sight: NDArray[np.bool_]  # cells a pulled-straight line may cross
    goal: NDArray[np.float64]

    def _start(self, p: NDArray[np.float64]) -> tuple[int, float]:
        """The reachable node nearest p (its own cell or one up to two cells away: a robot
        that stepped aside for a mover may stand where the route would not go), and its cost."""
        ny, nx = self.shape
        r0 = int(round((p[1] - self.lo[1]) / self.resolution))
        c0 = int(round((p[0] - self.lo[0]) / self.resolution))
        r = r0 + _AROUND[:, 0]
        c = c0 + _AROUND[:, 1]
        ok = (r >= 0) & (r < ny) & (c >= 0) & (c < nx)
        node = np.where(ok, self.number[np.where(ok, r * nx + c, 0)], -1)
        ok &= node >= 0
        if not ok.any():
            return -1, np.inf
        node, r, c = node[ok], r[ok], c[ok]
        centre = self.lo[None, :] + self.resolution * np.column_stack([c, r])
        cost = self.dist[node] + np.hypot(*(centre - p[None, :2]).T)
        k = int(np.argmin(cost))
        return (int(node[k]), float(cost[k])) if np.isfinite(cost[k]) else (-1, np.inf)

    def length_from(self, p: NDArray[np.float64]) -> float:
        """Grid route length from p to the goal (m); inf when p cannot reach it."""
        return self._start(p)[1]

    def cells_from(self, p: NDArray[np.float64]) -> NDArray[np.int64] | None:
        """The grid path's cells `(N, 2)` (row, col) from near p to the goal, or None."""
        node, _ = self._start(p)
        if node < 0:
            return None
        chain = [node]
        while self.dist[chain[-1]] > 0.0:
            chain.append(int(self.pred[chain[-1]]))
        return np.column_stack(np.divmod(self.nodes[chain], self.shape[1]))

    def route_from(self, p: NDArray[np.float64]) -> NDArray[np.float64] | None:
        """The route from p to the goal, pulled straight, as an `(N, 2)` polyline, or None."""
        cells = self.cells_from(p)
        if cells is None:
            return None
        rows, cols = cells[:, 0], cells[:, 1]
        sight = self.sight.copy()
        sight[rows, cols] = True  # the grid path's own cells may always be crossed
        kept = pull_straight(cells, sight)
        route = self.lo[None, :] + self.resolution * kept[:, ::-1].astype(np.float64)
        # p, then its cell's centre (where the sight checks start: p may stand a few cells
        # off), then the pulled corners, then the goal itself.
        return np.vstack([p[None, :2], route[:-1], self.goal[None, :2]])


def grid_field(
    free: NDArray[np.bool_],
    goal: tuple[int, int],
    roomy: NDArray[np.bool_] | None = None,
) -> tuple[NDArray[np.int32], NDArray[np.int64], NDArray[np.float64], NDArray[np.int32]]:
    """8-connected shortest distances (in cells) from every free cell to `goal` (row, col).

    Returns (number, nodes, dist, pred) as in `RouteField`. With `roomy`, a step touching a
    cell that is not roomy costs `_CROWDED_COST` times more.
    """
    ny, nx = free.shape
    nodes = np.flatnonzero(free)  # the graph has only the free cells: a band costs its size
    k = len(nodes)
    number = np.full(ny * nx, -1, dtype=np.int32)
    number[nodes] = np.arange(k, dtype=np.int32)
    rows, cols = np.divmod(nodes, nx)
    nr = rows[:, None] + _NEIGHBOURS[None, :, 0]
    nc = cols[:, None] + _NEIGHBOURS[None, :, 1]
    inside = (nr >= 0) & (nr < ny) & (nc >= 0) & (nc < nx)
    other = number[np.where(inside, nr * nx + nc, 0)]
    ok = inside & (other >= 0)
    # Every node has eight edge slots; a slot without a free neighbour is a self-loop, so the
    # sparse graph is built without sorting or deduplication.
    self_ = np.arange(k, dtype=np.int32)[:, None]
    indices = np.where(ok, other, self_).ravel()
    weights = np.broadcast_to(_STEP_COST, (k, 8))
    if roomy is not None:
        crowded = ~roomy.ravel()[nodes]
        weights = weights * np.where(crowded[:, None] | crowded[np.maximum(other, 0)],
                                     _CROWDED_COST, 1.0)  # fmt: skip
    indptr = np.arange(0, 8 * k + 1, 8, dtype=np.int32)
    graph = csr_matrix((weights.ravel(), indices, indptr), shape=(k, k))
    source = int(number[goal[0] * nx + goal[1]])
    if source < 0:
        return number, nodes, np.full(k, np.inf), np.full(k, -1, dtype=np.int32)
    dist, pred = dijkstra(graph, indices=source, return_predecessors=True)
    return number, nodes, dist, pred.astype(np.int32)


def pull_straight(cells: NDArray[np.int64], free: NDArray[np.bool_]) -> NDArray[np.int64]:
    """String pulling: from each kept cell, straight to the farthest later cell in free sight.

    A straight line is in sight when every cell it passes (sampled at a third of a cell) is
    free. `cells` is `(N, 2)` row, col, a chain of neighbours; the result keeps its ends.
    """
    if len(cells) <= 2:
        return cells
    # Only the grid path's turns (and its ends) can be corners of the pulled path.
    step = np.diff(cells, axis=0)
    turns = np.nonzero(np.any(step[1:] != step[:-1], axis=1))[0] + 1
    cells = cells[np.concatenate([[0], turns, [len(cells) - 1]])]
    n = len(cells)
    # Sight between every pair of corners at once: (n, n) samples along each line.
    span = cells[None, :, :] - cells[:, None, :]
    u = np.linspace(0.0, 1.0, int(np.ceil(3.0 * np.abs(span).max())) + 1)
    r = np.rint(cells[:, None, None, 0] + u * span[:, :, None, 0]).astype(np.int64)
    c = np.rint(cells[:, None, None, 1] + u * span[:, :, None, 1]).astype(np.int64)
    sight: NDArray[np.bool_] = np.asarray(free[r, c].all(axis=2))
    sight[np.arange(n - 1), np.arange(1, n)] = True  # neighbours along the grid path
    out = [0]
    i = 0
    while i < n - 1:
        # The farthest corner of the first unbroken run of sight (the grid path's own order).
        blocked = np.nonzero(~sight[i, i + 1 :])[0]
        i = i + (int(blocked[0]) if len(blocked) else n - 1 - i)
        out.append(i)
    return cells[out]


def route_field(
    start: NDArray[np.float64],
    goal: NDArray[np.float64],
    obstacles: NDArray[np.float64],
    offsets: NDArray[np.complex128],
    radii: NDArray[np.float64],
    *,
    clearance: float,
    resolution: float,
    margin: float = 2.0,
    max_cells: int = 400,
    widen: bool = True,
    coarse: float = 0.2,
    prefer: float = 0.0,
) -> RouteField | None:
    """The route field toward `goal` (map metres) that `start` can reach, or None if no route
    exists.

    The route keeps `clearance`; cells with less than `clearance + prefer` cost more (a step
    there counts `_CROWDED_COST` times), so it keeps the extra room wherever a detour is short.

    First searched in the box around start and goal, widened by `margin` on every side; if no
    route lies in it and `widen`, in the box around every obstacle too (at once, when that is
    hardly larger; after the first box, with half the cells along a side: a 30 m LiDAR view
    must not cost a plan cycle). Each box is searched on
    a `coarse` grid, then (only where a route may exist that the coarse grid missed) on the
    `resolution` grid. Only obstacles reaching into the area count, and no grid has more than
    `max_cells` cells along a side.
    """
    body = float(np.max(np.abs(offsets)) + np.max(radii))
    lo = np.minimum(start[:2], goal[:2]) - margin - body
    hi = np.maximum(start[:2], goal[:2]) + margin + body
    areas = [(lo, hi)]
    if widen and len(obstacles):
        wide_lo = np.minimum(lo, obstacles[:, :2].min(axis=0) - margin - body)
        wide_hi = np.maximum(hi, obstacles[:, :2].max(axis=0) + margin + body)
        if np.prod(wide_hi - wide_lo) <= _WIDE_ONLY * np.prod(hi - lo):
            areas = [(wide_lo, wide_hi)]  # hardly larger: one search instead of two
        elif np.any(wide_lo < lo) or np.any(wide_hi > hi):
            areas.append((wide_lo, wide_hi))
    for n, (a_lo, a_hi) in enumerate(areas):
        field = _route_in_area(
            start, goal, obstacles, offsets, radii, clearance, max(coarse, resolution),
            resolution, max_cells if n == 0 else max_cells // 2, a_lo, a_hi,
            thorough=n == len(areas) - 1, prefer=prefer,
        )  # fmt: skip
        if field is not None:
            return field
    return None


def plan_route(
    start: NDArray[np.float64],
    goal: NDArray[np.float64],
    obstacles: NDArray[np.float64],
    offsets: NDArray[np.complex128],
    radii: NDArray[np.float64],
    **options: float | int | bool,
) -> NDArray[np.float64] | None:
    """Route from `start` to `goal` as an `(N, 2)` polyline, or None (`route_field`'s options)."""
    field = route_field(start, goal, obstacles, offsets, radii, **options)  # type: ignore[arg-type]
    return None if field is None else field.route_from(np.asarray(start, dtype=np.float64))


def _route_in_area(
    start: NDArray[np.float64],
    goal: NDArray[np.float64],
    obstacles: NDArray[np.float64],
    offsets: NDArray[np.complex128],
    radii: NDArray[np.float64],
    clearance: float,
    coarse: float,
    fine: float,
    max_cells: int,
    lo: NDArray[np.float64],
    hi: NDArray[np.float64],
    *,
    thorough: bool = True,
    prefer: float = 0.0,
) -> RouteField | None:
    """The route field inside the box lo..hi (its edge counts as blocked), if start reaches it.

    Not `thorough`: when the band around the optimistic path holds no finer route, give up
    instead of searching the whole box finely (a later, wider search will).
    """
    body = float(np.max(np.abs(offsets)) + np.max(radii))
    floor = float((hi - lo).max()) / max_cells
    coarse, fine = max(coarse, floor), max(fine, floor)
    if len(obstacles):
        reach = obstacles[:, 2] + body + clearance + coarse
        inside = np.all(
            (obstacles[:, :2] > lo - reach[:, None]) & (obstacles[:, :2] < hi + reach[:, None]),
            axis=1,
        )
        obstacles = obstacles[inside]

    # Coarse to fine: at each level an exact search (in the band the previous level's
    # optimistic path marks; the whole box only at the first level, and at the last when
    # `thorough`); where it finds nothing, an optimistic one: a cell counts free if any point
    # within half a diagonal of its centre may be. No path even then means no path at all,
    # at any resolution: stop.
    def search(
        level: float, room: float, band: tuple[NDArray[np.int64], float] | None = None
    ) -> RouteField | None:
        return _grid_field(start, goal, obstacles, offsets, radii, clearance - room, level, lo,
                           hi, band=band, prefer=prefer if room == 0.0 else 0.0)  # fmt: skip

    band = None
    levels = [coarse, *(r for r in (fine, fine / 2.0) if floor <= r < coarse)]
    for level in levels:
        last = level == levels[-1]
        field = None if band is None else search(level, 0.0, band)
        if field is None and (band is None or (thorough and last)):
            field = search(level, 0.0)
        if field is not None or last:
            return field
        hint = search(level, level / np.sqrt(2.0))
        cells = None if hint is None else hint.cells_from(start)
        if cells is None:
            return None
        band = (cells, level)
    return None


_BAND_M = 0.6  # half-width of the fine search's band around the optimistic coarse path
_WIDE_ONLY = 2.5  # the wide area alone is searched when it is at most this many times larger
_CROWDED_COST = 1.5  # a step between cells without the preferred room counts this many times


def _grid_field(
    start: NDArray[np.float64],
    goal: NDArray[np.float64],
    obstacles: NDArray[np.float64],
    offsets: NDArray[np.complex128],
    radii: NDArray[np.float64],
    clearance: float,
    resolution: float,
    lo: NDArray[np.float64],
    hi: NDArray[np.float64],
    band: tuple[NDArray[np.int64], float] | None = None,
    prefer: float = 0.0,
) -> RouteField | None:
    """Dijkstra from the goal on one grid over lo..hi; None when start cannot reach it.

    `band`: another grid's path cells and spacing (same origin); only cells within `_BAND_M`
    of them are searched.
    """
    xs = np.arange(lo[0], hi[0] + resolution, resolution)
    ys = np.arange(lo[1], hi[1] + resolution, resolution)
    free, roomy = free_spaces(xs, ys, obstacles, offsets, radii, (clearance, clearance + prefer))
    free[0, :] = free[-1, :] = free[:, 0] = free[:, -1] = False  # the box edge is a wall
    if band is not None:
        path, spacing = band
        near = np.zeros_like(free)
        r = np.clip(np.rint(path[:, 0] * spacing / resolution).astype(np.int64), 0, len(ys) - 1)
        c = np.clip(np.rint(path[:, 1] * spacing / resolution).astype(np.int64), 0, len(xs) - 1)
        near[r, c] = True
        free &= maximum_filter(near, size=2 * int(np.ceil(_BAND_M / resolution)) + 1)

    def cell(p: NDArray[np.float64]) -> tuple[int, int]:
        r = int(np.clip(round((p[1] - lo[1]) / resolution), 0, len(ys) - 1))
        return r, int(np.clip(round((p[0] - lo[0]) / resolution), 0, len(xs) - 1))

    s, g = cell(start), cell(goal)
    # The robot stands where it stands, and the goal is asked for: both count as free.
    free[s] = True
    free[g] = True
    number, nodes, dist, pred = grid_field(free, g, roomy if prefer else None)
    if not np.isfinite(dist[number[s[0] * len(xs) + s[1]]]):
        return None
    # Pulled straight only across cells with the room where room was asked for.
    sight = roomy & free if prefer else free
    end = np.asarray(goal[:2], dtype=np.float64)
    return RouteField(lo.astype(np.float64), resolution, (len(ys), len(xs)), number, nodes,
                      dist * resolution, pred, sight, end)  # fmt: skip


def point_along(route: NDArray[np.float64], distance: float) -> NDArray[np.float64]:
    """The point `distance` metres along a polyline (its end if shorter)."""
    seg = np.hypot(*np.diff(route, axis=0).T)
    run = np.concatenate([[0.0], np.cumsum(seg)])
    if distance >= run[-1]:
        return route[-1].copy()
    return np.array([np.interp(distance, run, route[:, 0]), np.interp(distance, run, route[:, 1])])


def resample(route: NDArray[np.float64], spacing: float) -> NDArray[np.float64]:
    """Points every `spacing` metres along a polyline, its vertices and its end included."""
    seg = np.hypot(*np.diff(route, axis=0).T)
    run = np.concatenate([[0.0], np.cumsum(seg)])
    at = np.union1d(np.arange(0.0, run[-1], spacing), run)
    return np.column_stack([np.interp(at, run, route[:, 0]), np.interp(at, run, route[:, 1])])
