"""Grid filters in plain numpy: box sums, a running minimum and connected components.

Each replaces a scipy.ndimage call of the detection path with the same result; importing
scipy.ndimage costs ~0.3 s, more than a whole frame's detection, and the grids are small
(≤ 200 × 200 cells), so a few vectorised numpy passes are as fast as the C routines.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

Reduce = Callable[[np.ndarray, np.ndarray], np.ndarray]


def _slide(padded: np.ndarray, size: int, op: Reduce) -> np.ndarray:
    # op over every `size` consecutive rows of `padded` (n + size − 1 rows → n rows), by
    # doubling: blocks of 1, 2, 4 … rows, the binary digits of `size` combined (log₂ passes).
    n = padded.shape[0] - size + 1
    block, width, offset, remaining = padded, 1, 0, size
    result: np.ndarray | None = None
    while remaining:
        if remaining & 1:
            part = block[offset : offset + n]
            result = part.copy() if result is None else op(result, part)
            offset += width
        remaining >>= 1
        if remaining:
            block = op(block[:-width], block[width:])
            width *= 2
    assert result is not None
    return result


def _separable(values: np.ndarray, size: int, op: Reduce, edge: bool, fill: float) -> np.ndarray:
    # The window op along x, then along y (through a transposed copy: contiguous rows).
    half = size // 2
    out = values
    for _ in range(2):
        n = out.shape[0]
        padded = np.empty((n + 2 * half,) + out.shape[1:], dtype=out.dtype)
        padded[half : half + n] = out
        if edge:  # mode "nearest": the border rows repeated
            padded[:half] = out[:1]
            padded[half + n :] = out[-1:]
        else:  # mode "constant"
            padded[:half] = fill
            padded[half + n :] = fill
        out = np.ascontiguousarray(_slide(padded, size, op).T)
    return out


def box_sum(values: np.ndarray, size: int) -> np.ndarray:
    """Sum over the `size` × `size` window centred on each cell (odd `size`; zeros outside).

    `ndimage.uniform_filter(values, size, mode="constant")` times size², in float64 (an
    integer or boolean input gives exact counts).
    """
    values = np.asarray(values)
    values = values.astype(np.int64 if values.dtype.kind in "bui" else np.float64)
    return _separable(values, size, np.add, edge=False, fill=0)


def minimum_filter(values: np.ndarray, size: int) -> np.ndarray:
    """Minimum over the `size` × `size` window centred on each cell, edges repeated.

    `ndimage.minimum_filter(values, size, mode="nearest")` for odd `size`.
    """
    return _separable(np.asarray(values), size, np.minimum, edge=True, fill=0)


def label_cells(mask: np.ndarray, connectivity: int) -> tuple[np.ndarray, int]:
    """Connected components of a 2-D boolean mask (4- or 8-connected): labels 1 … n, 0 off.

    Numbered in raster order of each component's first cell, as `ndimage.label` numbers
    them. Union by minimum over the neighbour pairs, then pointer jumping, until stable:
    a handful of passes over the few obstacle cells, not over the grid.
    """
    nx, ny = mask.shape
    flat = np.flatnonzero(mask)
    labels = np.zeros(mask.shape, dtype=np.int32)
    if len(flat) == 0:
        return labels, 0
    slot = np.full(nx * ny, -1, dtype=np.int64)
    slot[flat] = np.arange(len(flat))
    ix, iy = flat // ny, flat % ny
    steps = [(1, 0), (0, 1)] if connectivity == 4 else [(1, 0), (0, 1), (1, 1), (1, -1)]
    a_parts, b_parts = [], []
    for dx, dy in steps:  # each pair once: the neighbour ahead in raster order
        jx, jy = ix + dx, iy + dy
        inside = np.flatnonzero((jx < nx) & (jy >= 0) & (jy < ny))
        other = slot[jx[inside] * ny + jy[inside]]
        has = other >= 0
        a_parts.append(inside[has])
        b_parts.append(other[has])
    a, b = np.concatenate(a_parts), np.concatenate(b_parts)
    parent = np.arange(len(flat))
    while len(a):
        pa, pb = parent[a], parent[b]
        low, high = np.minimum(pa, pb), np.maximum(pa, pb)
        differ = np.flatnonzero(low != high)
        if len(differ) == 0:
            break
        np.minimum.at(parent, high[differ], low[differ])  # hook the larger root under the smaller
        while True:  # pointer jumping: every cell straight to its root
            grand = parent[parent]
            if np.array_equal(grand, parent):
                break
            parent = grand
        a, b = a[differ], b[differ]  # pairs already joined stay joined
    roots = parent == np.arange(len(flat))
    number = np.cumsum(roots).astype(np.int32)  # roots are each component's first cell
    labels.ravel()[flat] = number[parent]
    return labels, int(number[-1])
