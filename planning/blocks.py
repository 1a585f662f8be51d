"""Fine-grid connectivity at a coarse grid's cost: a graph of the free pieces of cell blocks."""

from __future__ import annotations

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
    blocks, and the blocks around them, that the fine search needs.
    """
    ny, nx = free.shape
    by, bx = -(-ny // b), -(-nx // b)
    apart = np.zeros((by, b + 1, bx, b + 1), dtype=bool)
    padded = np.zeros((by * b, bx * b), dtype=bool)
    padded[:ny, :nx] = free
    apart[:, :b, :, :b] = padded.reshape(by, b, bx, b)
    labels4, k = label(apart.reshape(by * (b + 1), bx * (b + 1)), structure=_EIGHT)
    pieces = labels4.reshape(by, b + 1, bx, b + 1)[:, :b, :, :b].reshape(by * b, bx * b)
    ps, pg = int(pieces[s]) - 1, int(pieces[g]) - 1
    # Pieces of neighbouring blocks that touch (pieces of one block never do).
    a_parts, b_parts = [], []
    for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
        one = pieces[: by * b - dr, max(0, -dc) : bx * b - max(0, dc)]
        two = pieces[dr:, max(0, dc) : bx * b - max(0, -dc) or None]
        touch = (one > 0) & (two > 0) & (one != two)
        a_parts.append(one[touch])
        b_parts.append(two[touch])
    pa = np.concatenate(a_parts) - 1
    pb = np.concatenate(b_parts) - 1
    # Centroids of the pieces (cells), for the edge lengths.
    rows, cols = np.nonzero(pieces)
    which = pieces[rows, cols] - 1
    count = np.bincount(which, minlength=k)
    cy = np.bincount(which, rows, minlength=k) / np.maximum(count, 1)
    cx = np.bincount(which, cols, minlength=k) / np.maximum(count, 1)
    # COO → CSR sums duplicate pairs (a counting sort, no comparison sort); the lengths are
    # set on the merged pairs.
    touching = csr_matrix((np.ones(len(pa)), (pa, pb)), shape=(k, k))
    touching = (touching + touching.T).tocsr()
    i = np.repeat(np.arange(k), np.diff(touching.indptr))
    touching.data = np.hypot(cy[i] - cy[touching.indices], cx[i] - cx[touching.indices]) + 1e-9
    dist, pred = dijkstra(touching, indices=pg, return_predecessors=True)
    if not np.isfinite(dist[ps]):
        return None
    chain = [ps]
    while chain[-1] != pg:
        chain.append(int(pred[chain[-1]]))
    # The chain's blocks and their neighbours, as cells.
    block_of = (rows // b) * bx + cols // b
    home = np.zeros(k, dtype=np.int64)
    home[which] = block_of
    near = np.zeros((by, bx), dtype=bool)
    near.flat[home[chain]] = True
    near = maximum_filter(near, size=3)
    cells: NDArray[np.bool_] = np.repeat(np.repeat(near, b, axis=0), b, axis=1)[:ny, :nx]
    return cells
