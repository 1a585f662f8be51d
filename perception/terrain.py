"""Per-cell least-squares ground planes: heights above the terrain inside each grid cell."""

from __future__ import annotations

import numpy as np

from perception.results import HeightGrid


def local_plane_heights(
    x: np.ndarray,
    y: np.ndarray,
    height: np.ndarray,
    cells: np.ndarray,
    grid: HeightGrid,
    *,
    band_m: float,
) -> np.ndarray:
    """Heights (m) above a plane fitted in each cell to its points within `band_m` of ground.

    `height` is a first estimate (above the smoothed surface). Per cell, the correction
    `a + b·dx + c·dy` (dx, dy from the cell centre, m) is the least-squares fit to the
    near-ground points' heights, with a ridge term pulling the slopes b, c towards zero so
    that a cell with one or two points just shifts. Moments come from bincount; the 3×3
    normal equations are solved for all cells at once by Cramer's rule.
    """
    nx, ny = grid.shape
    size = nx * ny
    xs, ys = grid.cell_centres()
    with np.errstate(invalid="ignore"):
        near = np.flatnonzero(np.abs(height) < np.float32(band_m))
    key = cells[near]
    px = x[near].astype(np.float64)  # m; moments about the origin, centred per cell below
    py = y[near].astype(np.float64)
    dz = height[near].astype(np.float64)

    count = np.bincount(key, minlength=size)
    occupied = np.flatnonzero(count)  # per-cell work only where near-ground points are

    def total(weights: np.ndarray) -> np.ndarray:
        return np.bincount(key, weights=weights, minlength=size)[occupied]

    n = count[occupied].astype(np.float64)
    sx, sy, sz = total(px), total(py), total(dz)
    sxx, sxy, syy = total(px * px), total(px * py), total(py * py)
    sxz, syz = total(px * dz), total(py * dz)
    # Moments about each cell's centre (cx, cy) from those about the origin, per cell: two
    # gathers fewer per point than subtracting the centre from every point (float64: the
    # cancellation costs ~1e-11 of a cell's spread).
    cx, cy = xs.ravel()[occupied], ys.ravel()[occupied]
    sxx = sxx - 2.0 * cx * sx + n * cx * cx
    syy = syy - 2.0 * cy * sy + n * cy * cy
    sxy = sxy - cx * sy - cy * sx + n * cx * cy
    sxz = sxz - cx * sz
    syz = syz - cy * sz
    sx = sx - n * cx
    sy = sy - n * cy
    ridge = grid.resolution**2 / 6.0  # ≈ two level points' worth of slope prior (m²)
    sxx += ridge
    syy += ridge
    # Cramer's rule for [[n, sx, sy], [sx, sxx, sxy], [sy, sxy, syy]] · [a, b, c] = [sz, sxz, syz].
    minor_xx = sxx * syy - sxy * sxy
    det = n * minor_xx - sx * (sx * syy - sxy * sy) + sy * (sx * sxy - sxx * sy)
    det_a = sz * minor_xx - sx * (sxz * syy - sxy * syz) + sy * (sxz * sxy - sxx * syz)
    det_b = n * (sxz * syy - syz * sxy) - sz * (sx * syy - sxy * sy) + sy * (sx * syz - sxz * sy)
    det_c = n * (sxx * syz - sxy * sxz) - sx * (sx * syz - sxz * sy) + sz * (sx * sxy - sxx * sy)
    ok = np.abs(det) > 1e-12
    safe = np.where(ok, det, 1.0)
    a, b, c = (np.where(ok, d / safe, 0.0) for d in (det_a, det_b, det_c))
    # Fold the cell centre into the offset: correction = a' + b·x + c·y per point.
    a = a - b * cx - c * cy
    coef = []
    for values in (a, b, c):
        table = np.zeros(size + 1, dtype=np.float32)  # the spare bin and empty cells: no shift
        table[occupied] = values
        coef.append(table)
    return height - (coef[0][cells] + coef[1][cells] * x + coef[2][cells] * y)
