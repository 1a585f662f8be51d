"""Fine-grid connectivity at a coarse grid's cost: a graph of the free pieces of cell blocks."""

from __future__ import annotations

from collections.abc import Generator
from typing import cast

import numpy as np
from numpy.typing import NDArray
from scipy.ndimage import label, maximum_filter
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

_EIGHT = np.ones((3, 3), dtype=bool)  # 8-connectivity for scipy.ndimage.label


def block_chain(
    free: NDArray[np.bool_], s: tuple[int, int], g: tuple[int, int], b: int
) -> NDArray[np.bool_] | None:
    """The cells of the blocks (b × b cells) along a path from cell s to cell g, or None.

    A graph with one node per connected piece of free cells inside each block (labelled at
    once: blocks apart by a blocked separator row and column), an edge where two pieces of
    neighbouring blocks touch: the fine grid's connectivity exactly, with about as many nodes
    as a coarse grid has cells. Its shortest path (between the pieces' centroids) marks the
    blocks, and the blocks around them, that the fine search needs. `block_chain_stages` is
    the same in stages.
    """
    stages = block_chain_stages(free, s, g, b)
    while True:
        try:
            next(stages)
        except StopIteration as done:
            return cast("NDArray[np.bool_] | None", done.value)


def block_chain_stages(
    free: NDArray[np.bool_], s: tuple[int, int], g: tuple[int, int], b: int
) -> Generator[float, None, NDArray[np.bool_] | None]:
    """`block_chain` in stages: before each it yields its estimated work (as
    `planning.route.Search` does)."""
    ny, nx = free.shape
    by, bx = -(-ny // b), -(-nx // b)
    cells = float(ny * nx)
    yield _LABEL_WORK * cells
    apart = np.zeros((by, b + 1, bx, b + 1), dtype=bool)
    padded = np.zeros((by * b, bx * b), dtype=bool)
    padded[:ny, :nx] = free
    apart[:, :b, :, :b] = padded.reshape(by, b, bx, b)
    labels4, k = label(apart.reshape(by * (b + 1), bx * (b + 1)), structure=_EIGHT)
    pieces = labels4.reshape(by, b + 1, bx, b + 1)[:, :b, :, :b].reshape(by * b, bx * b)
    ps, pg = int(pieces[s]) - 1, int(pieces[g]) - 1
    yield _TOUCH_WORK * cells / b
    # Pieces of neighbouring blocks that touch (pieces of one block never do): only cells on
    # a block's last row or column (or first column, diagonally down-left) have a neighbour
    # in another block.
    h, w = pieces.shape
    last = slice(b - 1, None, b)  # a block's last row (or column)
    nxt = slice(b, None, b)  # the next block's first
    pairs = [
        (pieces[:, last][:, : (w - 1) // b], pieces[:, nxt]),  # right
        (pieces[last, :][: (h - 1) // b], pieces[nxt, :]),  # down
        (pieces[last, :-1][: (h - 1) // b], pieces[nxt, 1:]),  # down-right, across rows
        (pieces[:-1, last][:, : (w - 1) // b], pieces[1:, nxt]),  # down-right, across columns
        (pieces[last, 1:][: (h - 1) // b], pieces[nxt, :-1]),  # down-left, across rows
        (pieces[:-1, nxt], pieces[1:, last][:, : (w - 1) // b]),  # down-left, across columns
    ]
    a_parts, b_parts = [], []
    for n, (one, two) in enumerate(pairs):
        if n == 2:
            yield _DIAGONAL_WORK * cells  # the diagonals: a second stage
        one, two = one[: two.shape[0], : two.shape[1]], two[: one.shape[0], : one.shape[1]]
        touch = (one > 0) & (two > 0) & (one != two)
        a_parts.append(one[touch])
        b_parts.append(two[touch])
    pa = np.concatenate(a_parts) - 1
    pb = np.concatenate(b_parts) - 1
    yield _ROWS_WORK * cells
    # Centroids of the pieces (cells), for the edge lengths; each piece's block.
    flat = pieces.ravel()
    rows = np.repeat(np.arange(h, dtype=np.float64), w)
    cols = np.tile(np.arange(w, dtype=np.float64), h)
    count = np.bincount(flat, minlength=k + 1)[1:]
    cy = np.bincount(flat, rows, minlength=k + 1)[1:] / np.maximum(count, 1)
    yield _CENTROID_WORK * cells
    cx = np.bincount(flat, cols, minlength=k + 1)[1:] / np.maximum(count, 1)
    yield _HOME_WORK * cells
    home = np.zeros(k + 1, dtype=np.int64)
    block = (np.arange(h) // b)[:, None] * bx + (np.arange(w) // b)[None, :]
    home[flat] = block.ravel()
    home = home[1:]
    yield _CHAIN_WORK * (k + len(pa))
    # COO → CSR sums duplicate pairs (a counting sort, no comparison sort); the lengths are
    # set on the merged pairs.
    touching = csr_matrix((np.ones(len(pa)), (pa, pb)), shape=(k, k))
    yield _CHAIN_WORK * (k + len(pa))
    touching = (touching + touching.T).tocsr()
    yield _DIJKSTRA_WORK * (k + len(pa))
    i = np.repeat(np.arange(k), np.diff(touching.indptr))
    touching.data = np.hypot(cy[i] - cy[touching.indices], cx[i] - cx[touching.indices]) + 1e-9
    dist, pred = dijkstra(touching, indices=pg, return_predecessors=True)
    if not np.isfinite(dist[ps]):
        return None
    chain = [ps]
    while chain[-1] != pg:
        chain.append(int(pred[chain[-1]]))
    # The chain's blocks and their neighbours, as cells.
    near = np.zeros((by, bx), dtype=bool)
    near.flat[home[chain]] = True
    near = maximum_filter(near, size=3)
    band: NDArray[np.bool_] = np.repeat(np.repeat(near, b, axis=0), b, axis=1)[:ny, :nx]
    return band


# Work estimates of the stages (`planning.route.Search` units), fitted to their timings.
_LABEL_WORK = 0.04  # per fine cell
_TOUCH_WORK = 0.04  # per fine cell on a block edge
_DIAGONAL_WORK = 0.04  # per fine cell
_ROWS_WORK = 0.04  # per fine cell
_CENTROID_WORK = 0.01  # per fine cell
_HOME_WORK = 0.04  # per fine cell
_CHAIN_WORK = 0.04  # per piece and touching pair (each of two stages)
_DIJKSTRA_WORK = 0.08  # per piece and touching pair
