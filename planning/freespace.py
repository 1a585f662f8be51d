"""Free space of the robot's footprint at a fixed heading on a grid: exact per cell."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray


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
    rows: tuple[int, int] | None = None,
) -> list[NDArray[np.bool_]]:
    """`free_space` for several clearances from one pass over the discs; with `rows` (first,
    end), only those grid rows (the same cells as the whole grid's: a grid made a strip at a
    time).

    Each disc blocks, on every grid row it crosses, one run of cells; the runs are marked in
    a difference array (+1 at a run's first cell, −1 past its last) whose running sum along
    the row is the number of discs covering a cell: a few values per disc and row instead of
    a test per cell of its window.
    """
    ny, nx = len(ys), len(xs)
    row0, row1 = (0, ny) if rows is None else rows
    masks = [np.ones((row1 - row0, nx), dtype=bool) for _ in clearances]
    if nx == 0 or row1 <= row0 or len(obstacles) == 0:
        return masks
    step_x = float(xs[1] - xs[0]) if nx > 1 else 1.0
    step_y = float(ys[1] - ys[0]) if ny > 1 else 1.0
    # The robot at p puts circle k at p + offset_k: it is blocked within `reach` of o - offset_k.
    cx = (obstacles[None, :, 0] - offsets.real[:, None]).ravel()
    cy = (obstacles[None, :, 1] - offsets.imag[:, None]).ravel()
    base = (obstacles[None, :, 2] + radii[:, None]).ravel()
    widest = base + max(clearances)
    j0 = np.floor((cy - widest - ys[0]) / step_y).astype(np.int64)
    wy = int(np.ceil(2.0 * widest.max() / step_y)) + 2
    if rows is not None:  # only the discs that reach into the strip
        touch = (j0 < row1) & (j0 + wy > row0)
        cx, cy, base, j0 = cx[touch], cy[touch], base[touch], j0[touch]
    jj = j0[:, None] + np.arange(wy)[None, :]  # (D, wy): every row a disc may cross
    dy2 = (ys[0] + jj * step_y - cy[:, None]) ** 2
    row_ok = (jj >= row0) & (jj < row1)
    for mask, clearance in zip(masks, clearances, strict=True):
        reach2 = ((base + clearance) ** 2)[:, None]
        half = np.sqrt(np.maximum(reach2 - dy2, 0.0))  # half the run's width on each row
        first = np.maximum(np.ceil((cx[:, None] - half - xs[0]) / step_x), 0.0)
        last = np.minimum(np.floor((cx[:, None] + half - xs[0]) / step_x), nx - 1.0)
        run = row_ok & (dy2 <= reach2) & (first <= last)
        at = jj[run] - row0
        starts = at * (nx + 1) + first[run].astype(np.int64)
        ends = at * (nx + 1) + last[run].astype(np.int64) + 1
        size = (row1 - row0) * (nx + 1)
        diff = np.bincount(starts, minlength=size) - np.bincount(ends, minlength=size)
        covered = np.cumsum(diff.reshape(row1 - row0, nx + 1), axis=1)[:, :nx]
        mask &= covered == 0
    return masks
