"""Grid filters in plain numpy: box sums, a running minimum and connected components.

Each replaces a scipy.ndimage call of the detection path with the same result; importing
scipy.ndimage costs ~0.3 s, more than a whole frame's detection, and the grids are small
(≤ 200 × 200 cells), so a few vectorised numpy passes are as fast as the C routines.
"""

from __future__ import annotations

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view


def box_sum(values: np.ndarray, size: int) -> np.ndarray:
    """Sum over the `size` × `size` window centred on each cell (odd `size`; zeros outside).

    `ndimage.uniform_filter(values, size, mode="constant")` times size², in float64 (an
    integer or boolean input gives exact counts) from cumulative sums along each axis.
    """
    half = size // 2
    out = np.asarray(values)
    out = out.astype(np.int64 if out.dtype.kind in "bui" else np.float64)
    for axis in (0, 1):
        n = out.shape[axis]
        pad = [(0, 0), (0, 0)]
        pad[axis] = (half + 1, half)  # a leading zero row makes every window a difference
        total = np.cumsum(np.pad(out, pad), axis=axis)
        upper = np.take(total, np.arange(size, size + n), axis=axis)
        lower = np.take(total, np.arange(0, n), axis=axis)
        out = upper - lower
    return out


def minimum_filter(values: np.ndarray, size: int) -> np.ndarray:
    """Minimum over the `size` × `size` window centred on each cell, edges repeated.

    `ndimage.minimum_filter(values, size, mode="nearest")` for odd `size`: two 1-D passes.
    """
    half = size // 2
    out = np.asarray(values)
    for axis in (0, 1):
        pad = [(0, 0), (0, 0)]
        pad[axis] = (half, half)
        windows = sliding_window_view(np.pad(out, pad, mode="edge"), size, axis=axis)
        out = windows.min(axis=-1)
    return out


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
        inside = (jx < nx) & (jy >= 0) & (jy < ny)
        other = np.full(len(flat), -1, dtype=np.int64)
        other[inside] = slot[jx[inside] * ny + jy[inside]]
        has = other >= 0
        a_parts.append(np.flatnonzero(has))
        b_parts.append(other[has])
    a, b = np.concatenate(a_parts), np.concatenate(b_parts)
    parent = np.arange(len(flat))
    while len(a):
        pa, pb = parent[a], parent[b]
        low, high = np.minimum(pa, pb), np.maximum(pa, pb)
        differ = low != high
        if not differ.any():
            break
        np.minimum.at(parent, high[differ], low[differ])  # hook the larger root under the smaller
        while True:  # pointer jumping: every cell straight to its root
            grand = parent[parent]
            if np.array_equal(grand, parent):
                break
            parent = grand
        keep = differ  # pairs already joined stay joined
        a, b = a[keep], b[keep]
    roots = parent == np.arange(len(flat))
    number = np.cumsum(roots).astype(np.int32)  # roots are each component's first cell
    labels.ravel()[flat] = number[parent]
    return labels, int(number[-1])
