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

from collections.abc import Generator
from dataclasses import dataclass, replace
from dataclasses import field as dc_field
from typing import TypeVar, cast

import numpy as np
from numpy.typing import NDArray
from scipy.ndimage import label
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from planning.blocks import block_chain_stages
from planning.freespace import free_spaces
from planning.gates import blocked_discs, find_gates, free_links

_NEIGHBOURS = np.array([(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)])
_STEP_COST = np.hypot(_NEIGHBOURS[:, 0], _NEIGHBOURS[:, 1])
_AROUND = np.array([(dr, dc) for dr in range(-2, 3) for dc in range(-2, 3)])  # a 5 × 5 window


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
    # Nodes beyond the cells' (gates: `planning.gates`), as (row, col) in cells, not on cells.
    extra: NDArray[np.float64] = dc_field(default_factory=lambda: np.zeros((0, 2)))
    # The gates in map metres (x, y): worked out once, asked for at every start.
    extra_xy: NDArray[np.float64] = dc_field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "extra_xy", self.lo[None, :] + self.resolution * self.extra[:, ::-1]
        )

    def _start(self, p: NDArray[np.float64]) -> tuple[int, float]:
        """The reachable node nearest p (its own cell or one up to two cells away, or a gate as
        near: a robot that stepped aside for a mover, or walks a narrow gap, may stand where
        the route's cells do not go), and its cost."""
        ny, nx = self.shape
        r0 = int(round((p[1] - self.lo[1]) / self.resolution))
        c0 = int(round((p[0] - self.lo[0]) / self.resolution))
        r = r0 + _AROUND[:, 0]
        c = c0 + _AROUND[:, 1]
        ok = (r >= 0) & (r < ny) & (c >= 0) & (c < nx)
        node = np.where(ok, self.number[np.where(ok, r * nx + c, 0)], -1)
        ok &= node >= 0
        node, r, c = node[ok], r[ok], c[ok]
        centre = self.lo[None, :] + self.resolution * np.column_stack([c, r])
        if len(self.extra):
            at = self.extra_xy
            near = np.nonzero(np.abs(at - p[None, :2]).max(axis=1) <= 2.0 * self.resolution)[0]
            node = np.concatenate([node, len(self.nodes) + near])
            centre = np.vstack([centre, at[near]])
        if len(node) == 0:
            return -1, np.inf
        cost = self.dist[node] + np.hypot(*(centre - p[None, :2]).T)
        k = int(np.argmin(cost))
        return (int(node[k]), float(cost[k])) if np.isfinite(cost[k]) else (-1, np.inf)

    def length_from(self, p: NDArray[np.float64]) -> float:
        """Grid route length from p to the goal (m); inf when p cannot reach it."""
        return self._start(p)[1]

    def cells_from(self, p: NDArray[np.float64]) -> NDArray[np.float64] | None:
        """The grid path `(N, 2)` (row, col, in cells; gates between cells) from near p to the
        goal, or None."""
        node, _ = self._start(p)
        if node < 0:
            return None
        chain = [node]
        while self.dist[chain[-1]] > 0.0:
            chain.append(int(self.pred[chain[-1]]))
        at = np.asarray(chain)
        k = len(self.nodes)
        cells = np.column_stack(np.divmod(self.nodes[np.minimum(at, k - 1)], self.shape[1]))
        out = cells.astype(np.float64)
        if len(self.extra):
            out[at >= k] = self.extra[at[at >= k] - k]
        return out

    def route_from(self, p: NDArray[np.float64]) -> NDArray[np.float64] | None:
        """The route from p to the goal, pulled straight, as an `(N, 2)` polyline, or None."""
        cells = self.cells_from(p)
        if cells is None:
            return None
        on_cells = np.all(cells == np.round(cells), axis=1)  # not the gates
        rows, cols = cells[on_cells, 0].astype(np.int64), cells[on_cells, 1].astype(np.int64)
        sight = self.sight.copy()
        sight[rows, cols] = True  # the grid path's own cells may always be crossed ...
        tight = np.zeros_like(sight)
        tight[rows, cols] = ~self.sight[rows, cols]  # ... near their centres where not roomy
        kept = pull_straight(cells, sight, tight)
        route = self.lo[None, :] + self.resolution * kept[:, ::-1]
        # p, then its cell's centre (where the sight checks start: p may stand a few cells
        # off), then the pulled corners, then the goal itself.
        return np.vstack([p[None, :2], route[:-1], self.goal[None, :2]])


def grid_field(
    free: NDArray[np.bool_],
    goal: tuple[int, int],
    roomy: NDArray[np.bool_] | None = None,
    links: tuple[int, NDArray[np.int64], NDArray[np.int64], NDArray[np.float64]] | None = None,
) -> tuple[NDArray[np.int32], NDArray[np.int64], NDArray[np.float64], NDArray[np.int32]]:
    """8-connected shortest distances (in cells) from every free cell to `goal` (row, col).

    Returns (number, nodes, dist, pred) as in `RouteField`. With `roomy`, a step touching a
    cell that is not roomy costs `_CROWDED_COST` times more. `links`: (n, a, b, w) — n extra
    nodes numbered after the cells' and undirected edges a–b of length w (cells) between any
    nodes, cells given by their flat index (≥ 0) and extra nodes by −1 − their number.
    """
    number, nodes, graph = grid_graph(free, roomy, links)
    nx = free.shape[1]
    return search_graph(number, nodes, graph, int(number[goal[0] * nx + goal[1]]))


def search_graph(
    number: NDArray[np.int32], nodes: NDArray[np.int64], graph: csr_matrix, source: int
) -> tuple[NDArray[np.int32], NDArray[np.int64], NDArray[np.float64], NDArray[np.int32]]:
    """Dijkstra over `grid_graph`'s graph from node `source` (no node: nothing reached)."""
    if source < 0:
        n = graph.shape[0]
        return number, nodes, np.full(n, np.inf), np.full(n, -1, dtype=np.int32)
    dist, pred = dijkstra(graph, indices=source, return_predecessors=True)
    return number, nodes, dist, pred.astype(np.int32)


def grid_graph(
    free: NDArray[np.bool_],
    roomy: NDArray[np.bool_] | None = None,
    links: tuple[int, NDArray[np.int64], NDArray[np.int64], NDArray[np.float64]] | None = None,
) -> tuple[NDArray[np.int32], NDArray[np.int64], csr_matrix]:
    """The 8-connected graph of the free cells (and `links`) that `grid_field` searches:
    (number, nodes, graph)."""
    ny, nx = free.shape
    nodes = np.flatnonzero(free)  # the graph has only the free cells: a band costs its size
    k = len(nodes)
    number = np.full(ny * nx, -1, dtype=np.int32)
    number[nodes] = np.arange(k, dtype=np.int32)
    # Neighbours by flat offsets in a copy padded with one blocked cell all round: no bounds
    # checks (and no row/column arithmetic) per edge.
    wide = nx + 2
    padded = np.full((ny + 2) * wide, -1, dtype=np.int32)
    padded.reshape(ny + 2, wide)[1:-1, 1:-1] = number.reshape(ny, nx)
    at = nodes + wide + 1 + 2 * (nodes // nx)  # each node's index in the padded copy
    other = padded[at[:, None] + (_NEIGHBOURS[:, 0] * wide + _NEIGHBOURS[:, 1])[None, :]]
    # Every node has eight edge slots; a slot without a free neighbour is a self-loop, so the
    # sparse graph is built without sorting or deduplication.
    self_ = np.arange(k, dtype=np.int32)[:, None]
    indices = np.where(other >= 0, other, self_).ravel()
    if roomy is not None:
        crowded = ~roomy.ravel()[nodes]
        weights = _STEP_COST[None, :] * np.where(
            crowded[:, None] | crowded[np.maximum(other, 0)], _CROWDED_COST, 1.0
        )
    else:
        weights = np.broadcast_to(_STEP_COST, (k, 8))
    extra = 0 if links is None else links[0]
    indptr = np.concatenate([np.arange(0, 8 * k + 1, 8), np.full(extra, 8 * k)]).astype(np.int32)
    graph = csr_matrix((weights.ravel(), indices, indptr), shape=(k + extra, k + extra))
    if links is not None and extra:
        _, a, b, w = links
        a = np.where(a >= 0, number[np.maximum(a, 0)], k - 1 - a)
        b = np.where(b >= 0, number[np.maximum(b, 0)], k - 1 - b)
        ok = (a >= 0) & (b >= 0)  # a link to a blocked cell is no link
        a, b, w = a[ok], b[ok], w[ok]
        # A few links, added as a second sparse matrix (a linear merge, no sort of the grid).
        graph = graph + csr_matrix((np.concatenate([w, w]), (np.concatenate([a, b]),
                                    np.concatenate([b, a]))), shape=graph.shape)  # fmt: skip
    return number, nodes, graph


def pull_straight(
    cells: NDArray[np.float64],
    free: NDArray[np.bool_],
    tight: NDArray[np.bool_] | None = None,
) -> NDArray[np.float64]:
    """String pulling: from each kept cell, straight to the farthest later cell in free sight.

    A straight line is in sight when every cell it passes (sampled at a third of a cell) is
    free; in a `tight` cell (free at its centre, with no room to spare) only within
    `TIGHT_REACH` cells of the centre. Clearance changes no faster than distance, so a line
    through a narrow door then stays clear of its posts: its samples are within 0.3 cells of
    a free centre and the line within 1/6 cell of a sample. `cells` is `(N, 2)` row, col (in
    cells: gates lie between them), a chain of neighbours (a gate and its linked cells count
    as neighbours); the result keeps its ends.
    """
    if len(cells) <= 2:
        return cells
    # Only the grid path's turns (and its ends) can be corners of the pulled path.
    step = np.diff(cells, axis=0)
    turns = np.nonzero(np.any(step[1:] != step[:-1], axis=1))[0] + 1
    cells = cells[np.concatenate([[0], turns, [len(cells) - 1]])]
    n = len(cells)
    out = [0]
    i = 0
    while i < n - 1:
        # Sight from corner i to the later ones (samples along each line, as many on each as
        # the farthest needs); the farthest corner of the first unbroken run of sight (the grid
        # path's own order). Checked a few corners at a time, more each time: the run usually
        # breaks within the first few.
        span = cells[i + 1 :] - cells[i]
        u = fractions(int(np.ceil(3.0 * np.abs(span).max())) + 1)
        first, size, chunk = 0, len(span), _SIGHT_AT_ONCE
        seen: int = n - 1
        while first < size:
            part = span[first : first + chunk]
            rf = cells[i, 0] + u[None, :] * part[:, None, 0]
            cf = cells[i, 1] + u[None, :] * part[:, None, 1]
            r, c = np.rint(rf).astype(np.int64), np.rint(cf).astype(np.int64)
            ok = free[r, c]
            if tight is not None:
                crowded = tight[r, c]
                if crowded.any():  # most lines cross no tight cell
                    near = (rf - r) ** 2 + (cf - c) ** 2 <= TIGHT_REACH**2
                    ok &= near | ~crowded
            sight = ok.all(axis=1)
            if first == 0:
                sight[0] = True  # the next corner along the grid path
            blocked = np.nonzero(~sight)[0]
            if len(blocked):
                seen = i + first + int(blocked[0])
                break
            first, chunk = first + chunk, 2 * chunk
        i = seen
        out.append(i)
    return cells[out]


_SIGHT_AT_ONCE = 4  # corners first checked for sight in `pull_straight` (then twice as many)


def fractions(n: int) -> NDArray[np.float64]:
    """`np.linspace(0, 1, n)` (n ≥ 2), kept: `pull_straight` asks for it at every corner."""
    known = _FRACTIONS.get(n)
    if known is None:
        known = np.linspace(0.0, 1.0, n)
        known.flags.writeable = False
        if len(_FRACTIONS) < 4096:
            _FRACTIONS[n] = known
    return known


_FRACTIONS: dict[int, NDArray[np.float64]] = {}
TIGHT_REACH = 0.3  # cells: how far from a tight cell's centre a pulled line may pass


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
    `max_cells` cells along a side. The whole search at once: `route_search` is the same search
    in stages.
    """
    return run_search(
        route_search(start, goal, obstacles, offsets, radii, clearance=clearance,
                     resolution=resolution, margin=margin, max_cells=max_cells, widen=widen,
                     coarse=coarse, prefer=prefer)
    )  # fmt: skip


# A search in stages: before each stage it yields that stage's estimated work (`work units`,
# about a microsecond of this code's own time each on a quiet machine); it returns the field.
Search = Generator[float, None, "RouteField | None"]
_T = TypeVar("_T")


def run_search(search: Generator[float, None, _T]) -> _T:
    """Every stage of a search at once: its answer (a search's: its field, or None)."""
    while True:
        try:
            next(search)
        except StopIteration as done:
            return cast(_T, done.value)


def route_search(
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
) -> Search:
    """`route_field` as a generator of stages (see `Search`): a caller may spread the stages
    over plan cycles, each cycle doing a bounded amount of work; the result is the same."""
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
        field = yield from _route_in_area(
            start, goal, obstacles, offsets, radii, clearance, max(coarse, resolution),
            resolution, max_cells if n == 0 else max_cells // 2, a_lo, a_hi, prefer=prefer,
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
    prefer: float = 0.0,
) -> Search:
    """The route field inside the box lo..hi (its edge counts as blocked), if start reaches it.

    Coarse to fine: the `coarse` grid first (exact: every cell keeps `clearance`); where it
    has no path, an optimistic coarse grid (a cell counts free if any point within half a
    diagonal of its centre may be) — no path even there means none at any resolution: stop.
    Otherwise the coarse grid with gates (`planning.gates`) in the gaps too narrow for it; then
    the finer levels, each first as a graph of blocks (`planning.blocks.block_chain`: coarse
    size, the fine grid's exact connectivity), then Dijkstra on the fine cells of the blocks
    along its chain. A fine search over the whole box is never made. In stages (`Search`).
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

    def make(clear: float, level: float, room: float) -> Generator[float, None, _Grid]:
        return (yield from _Grid.make_stages(start, goal, obstacles, offsets, radii, clear,
                                             level, lo, hi, room))  # fmt: skip

    grid = yield from make(clearance, coarse, prefer)
    yield _LABEL_WORK * grid.free.size
    if grid.connected():
        return (yield from grid.field_stages(goal))
    hint = yield from make(clearance - coarse / np.sqrt(2.0), coarse, 0.0)
    yield _LABEL_WORK * hint.free.size
    if not hint.connected():
        return None
    # Narrow gaps between blocked discs as gates of the coarse grid.
    links = yield from grid.gate_link_stages(
        *blocked_discs(obstacles, offsets, radii, clearance), hint.free
    )
    field = yield from grid.field_stages(goal, links)
    if field is not None:
        return field
    # The block graph's cost grows with its fine cells but its search does not: it may go
    # twice as fine as `max_cells` lets a grid searched cell by cell (the 5 cm of `octonav eval
    # planner`'s shortest-path reference over a 20 m area).
    levels = [r for r in (fine, fine / 2.0) if floor / 2.0 <= r < coarse]
    for level in levels:
        grid = yield from make(clearance, level, prefer)
        band = yield from block_chain_stages(grid.free, grid.s, grid.g,
                                             max(2, int(round(coarse / level))))  # fmt: skip
        if band is not None:
            banded = replace(grid, free=grid.free & band)
            return (yield from banded.field_stages(goal))
    return None


# Work estimates of the stages (see `Search`), fitted to this code's timings.
_MAKE_WORK = 0.1  # per cell and clearance
_MAKE_DISC_WORK = 0.02  # per disc and grid row it spans, and clearance
_LABEL_WORK = 0.05  # per cell
_GRAPH_WORK = 0.25  # per free cell (the graph)
_DIJKSTRA_WORK = 0.3  # per free cell
_FIELD_LINK_WORK = 0.5  # per gate link
_GATE_WORK = 4.0  # per disc (pairs, free points)
_GATE_SETUP_WORK = 5.0  # per gate (its links)
_LINK_WORK = 1.5  # per gate link tested
_LINKS_AT_ONCE = 500  # gate links tested in one stage


def _make_work(nx: int, ny: int, discs: int, clearances: int, level: float) -> float:
    """Estimated work of one strip of `_Grid.make` (nx × ny cells)."""
    rows = min(ny, 1.5 / level)  # rows a disc spans, about (its reach over the cell size)
    return float(clearances * (_MAKE_WORK * nx * ny + _MAKE_DISC_WORK * discs * rows))


_CELLS_AT_ONCE = 12000  # grid cells made in one stage


_WIDE_ONLY = 2.5  # the wide area alone is searched when it is at most this many times larger
_CROWDED_COST = 1.5  # a step between cells without the preferred room counts this many times
_EIGHT = np.ones((3, 3), dtype=bool)  # 8-connectivity for scipy.ndimage.label
_GATE_CELLS = 1.5  # gaps narrower than this many cells get a gate
_LINK_CELLS = 2  # a gate links to cells and gates up to this many cells away
# Gate links for `grid_field`: (extra nodes, node a, node b, length in cells).
_Links = tuple[int, NDArray[np.int64], NDArray[np.int64], NDArray[np.float64]]


@dataclass(frozen=True)
class _Grid:
    """One grid over a box: free cells (edge blocked; start and goal cells free), roomy ones."""

    lo: NDArray[np.float64]
    resolution: float
    free: NDArray[np.bool_]
    roomy: NDArray[np.bool_] | None  # None: no room asked for beyond the clearance
    s: tuple[int, int]  # start cell (row, col)
    g: tuple[int, int]  # goal cell

    @staticmethod
    def make(
        start: NDArray[np.float64],
        goal: NDArray[np.float64],
        obstacles: NDArray[np.float64],
        offsets: NDArray[np.complex128],
        radii: NDArray[np.float64],
        clearance: float,
        resolution: float,
        lo: NDArray[np.float64],
        hi: NDArray[np.float64],
        prefer: float,
    ) -> _Grid:
        return cast(
            _Grid,
            run_search(
                _Grid.make_stages(  # type: ignore[arg-type]
                    start, goal, obstacles, offsets, radii, clearance, resolution, lo, hi, prefer
                )
            ),
        )

    @staticmethod
    def make_stages(
        start: NDArray[np.float64],
        goal: NDArray[np.float64],
        obstacles: NDArray[np.float64],
        offsets: NDArray[np.complex128],
        radii: NDArray[np.float64],
        clearance: float,
        resolution: float,
        lo: NDArray[np.float64],
        hi: NDArray[np.float64],
        prefer: float,
    ) -> Generator[float, None, _Grid]:
        """`make` in stages (`Search`): its free space a strip of rows at a time."""
        xs = np.arange(lo[0], hi[0] + resolution, resolution)
        ys = np.arange(lo[1], hi[1] + resolution, resolution)
        clearances = (clearance, clearance + prefer) if prefer else (clearance,)
        step = max(1, _CELLS_AT_ONCE // max(1, len(xs)))
        strips = [(a, min(a + step, len(ys))) for a in range(0, len(ys), step)]
        parts = []
        for rows in strips:
            yield _make_work(len(xs), rows[1] - rows[0], 2 * len(obstacles), len(clearances),
                             resolution)  # fmt: skip
            parts.append(free_spaces(xs, ys, obstacles, offsets, radii, clearances, rows))
        masks = [np.vstack([p[i] for p in parts]) for i in range(len(clearances))]
        free = masks[0]
        free[0, :] = free[-1, :] = free[:, 0] = free[:, -1] = False  # the box edge is a wall

        def cell(p: NDArray[np.float64]) -> tuple[int, int]:
            r = int(np.clip(round((p[1] - lo[1]) / resolution), 0, len(ys) - 1))
            return r, int(np.clip(round((p[0] - lo[0]) / resolution), 0, len(xs) - 1))

        s, g = cell(start), cell(goal)
        # The robot stands where it stands, and the goal is asked for: both count as free.
        free[s] = True
        free[g] = True
        roomy = masks[1] if prefer else None
        return _Grid(lo.astype(np.float64), resolution, free, roomy, s, g)

    def connected(self) -> bool:
        """Whether the start's cell reaches the goal's over free cells (labelling: no search)."""
        labels, _ = label(self.free, structure=_EIGHT)
        return bool(labels[self.s] == labels[self.g])

    def field(
        self,
        goal: NDArray[np.float64],
        gates: tuple[_Links, NDArray[np.float64]] | None = None,
    ) -> RouteField | None:
        """Dijkstra from the goal over the free cells (and the `gates`, `gate_links`' answer);
        None when the start cannot reach it."""
        return run_search(self.field_stages(goal, gates))

    def field_stages(
        self,
        goal: NDArray[np.float64],
        gates: tuple[_Links, NDArray[np.float64]] | None = None,
    ) -> Search:
        """`field` in two stages (`Search`): the graph, then Dijkstra."""
        ny, nx = self.free.shape
        links, extra = (None, np.zeros((0, 2))) if gates is None else gates
        free = float(np.count_nonzero(self.free))
        yield _GRAPH_WORK * free * (1.0 if self.roomy is None else 1.5) + (
            0.0 if links is None else _FIELD_LINK_WORK * len(links[1]))  # fmt: skip
        number, nodes, graph = grid_graph(self.free, self.roomy, links)
        yield _DIJKSTRA_WORK * free
        number, nodes, dist, pred = search_graph(
            number, nodes, graph, int(number[self.g[0] * nx + self.g[1]])
        )
        if not np.isfinite(dist[number[self.s[0] * nx + self.s[1]]]):
            return None
        # Pulled straight only across cells with the room where room was asked for.
        sight = self.free if self.roomy is None else self.roomy & self.free
        end = np.asarray(goal[:2], dtype=np.float64)
        return RouteField(self.lo, self.resolution, (ny, nx), number, nodes,
                          dist * self.resolution, pred, sight, end, extra)  # fmt: skip

    def gate_links(
        self,
        discs: tuple[NDArray[np.complex128], NDArray[np.float64]],
        hint: NDArray[np.bool_] | None = None,
    ) -> tuple[_Links, NDArray[np.float64]]:
        """The gates between the blocked `discs` (`hint`: the optimistic grid's free cells,
        where gates may lie), for `field`."""
        return run_search(self.gate_link_stages(*discs, hint))

    def gate_link_stages(
        self,
        centres: NDArray[np.complex128],
        reach: NDArray[np.float64],
        hint: NDArray[np.bool_] | None,
    ) -> Generator[float, None, tuple[_Links, NDArray[np.float64]]]:
        """The gates of gaps this grid cannot resolve, linked to the free cells and gates
        within `_LINK_CELLS` by exactly free segments; and the gates as (row, col) in cells.
        In stages (`Search`): the gates, then their links a share at a time."""
        ny, nx = self.free.shape
        h = self.resolution
        origin = complex(self.lo[0], self.lo[1])

        def maybe(points: NDArray[np.complex128]) -> NDArray[np.bool_]:
            # A free point lies in a cell of the optimistic grid (`hint`): most middles do not.
            if hint is None:
                return np.ones(len(points), dtype=bool)
            cell = (points - origin) / h
            r = np.clip(np.rint(cell.imag).astype(np.int64), 0, ny - 1)
            c = np.clip(np.rint(cell.real).astype(np.int64), 0, nx - 1)
            return np.asarray(hint[r, c])

        yield _GATE_WORK * len(centres)
        gates = find_gates(centres, reach, _GATE_CELLS * h, maybe)
        at = (gates - origin) / h  # in cells: x = col, y = row
        inside = (at.real > 1) & (at.real < nx - 2) & (at.imag > 1) & (at.imag < ny - 2)
        gates, at = gates[inside], at[inside]
        n = len(gates)
        if n == 0:
            return (0, *(np.zeros(0, dtype=np.int64),) * 2, np.zeros(0)), np.zeros((0, 2))
        yield _GATE_SETUP_WORK * n
        # Gate → cell: every free cell within the link radius.
        d = np.arange(-_LINK_CELLS, _LINK_CELLS + 1)
        r = np.rint(at.imag).astype(np.int64)[:, None, None] + d[None, :, None]
        c = np.rint(at.real).astype(np.int64)[:, None, None] + d[None, None, :]
        r, c = np.broadcast_arrays(r, c)
        which = np.broadcast_to(np.arange(n)[:, None, None], r.shape)
        r = np.clip(r, 0, ny - 1)
        c = np.clip(c, 0, nx - 1)
        to_cell = (np.hypot(r - at.imag[:, None, None], c - at.real[:, None, None])
                   <= _LINK_CELLS) & self.free[r, c]  # fmt: skip
        gi, ci = which[to_cell], (r * nx + c)[to_cell]
        cell_xy = self.lo[0] + h * c[to_cell] + 1j * (self.lo[1] + h * r[to_cell])
        # Gate → gate.
        ga, gb = np.triu_indices(n, 1)
        close = np.abs(gates[ga] - gates[gb]) <= _LINK_CELLS * h
        ga, gb = ga[close], gb[close]
        p = np.concatenate([gates[gi], gates[ga]])
        q = np.concatenate([cell_xy, gates[gb]])
        of = np.concatenate([gi, ga])
        ok = np.zeros(len(q), dtype=bool)
        for first in range(0, len(q), _LINKS_AT_ONCE):
            part = slice(first, first + _LINKS_AT_ONCE)
            yield _LINK_WORK * len(q[part])
            ok[part] = free_links(gates, of[part], q[part], centres, reach)
        a = np.concatenate([-1 - gi, -1 - ga])[ok]
        b = np.concatenate([ci, -1 - gb])[ok]
        # Gates are narrow: their links count as crowded (the route keeps room where it can).
        w = np.abs(q - p)[ok] / h * (1.0 if self.roomy is None else _CROWDED_COST)
        return (n, a, b, w), np.column_stack([at.imag, at.real])


def point_along(route: NDArray[np.float64], distance: float) -> NDArray[np.float64]:
    """The point `distance` metres along a polyline (its end if shorter)."""
    seg = np.hypot(*np.diff(route, axis=0).T)
    run = np.concatenate([[0.0], np.cumsum(seg)])
    if distance >= run[-1]:
        return route[-1].copy()
    return np.array([np.interp(distance, run, route[:, 0]), np.interp(distance, run, route[:, 1])])


def resample(route: NDArray[np.float64], spacing: float) -> NDArray[np.float64]:
    """Points every `spacing` metres along a polyline, its vertices and its end included."""
    x, y = route[:, 0], route[:, 1]
    seg = np.hypot(x[1:] - x[:-1], y[1:] - y[:-1])
    run = np.concatenate([[0.0], np.cumsum(seg)])
    # The sorted union of the even points and the vertices (np.union1d's answer, without its
    # general machinery: this runs every plan cycle).
    at = np.concatenate([np.arange(0.0, run[-1], spacing), run])
    at.sort()
    at = at[np.concatenate([[True], at[1:] != at[:-1]])]
    return np.column_stack([np.interp(at, run, route[:, 0]), np.interp(at, run, route[:, 1])])
