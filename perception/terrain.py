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
    dx = x - np.append(xs.ravel(), 0.0).astype(np.float32)[cells]
    dy = y - np.append(ys.ravel(), 0.0).astype(np.float32)[cells]
    with np.errstate(invalid="ignore"):
        near = np.abs(height) < np.float32(band_m)
    key = np.where(near, cells, size)

    def total(weights: np.ndarray | None = None) -> np.ndarray:
        return np.bincount(key, weights=weights, minlength=size + 1)[:size]

    n = total().astype(np.float64)
    sx, sy, sz = total(dx), total(dy), total(height)
    sxx, sxy, syy = total(dx * dx), total(dx * dy), total(dy * dy)
    sxz, syz = total(dx * height), total(dy * height)
    ridge = grid.resolution**2 / 6.0  # ≈ two level points' worth of slope prior (m²)
    sxx += ridge
    syy += ridge
    # Cramer's rule for [[n, sx, sy], [sx, sxx, sxy], [sy, sxy, syy]] · [a, b, c] = [sz, sxz, syz].
    det = n * (sxx * syy - sxy * sxy) - sx * (sx * syy - sxy * sy) + sy * (sx * sxy - sxx * sy)
    det_a = (
        sz * (sxx * syy - sxy * sxy) - sx * (sxz * syy - sxy * syz) + sy * (sxz * sxy - sxx * syz)
    )
    det_b = n * (sxz * syy - syz * sxy) - sz * (sx * syy - sxy * sy) + sy * (sx * syz - sxz * sy)
    det_c = n * (sxx * syz - sxy * sxz) - sx * (sx * syz - sxz * sy) + sz * (sx * sxy - sxx * sy)
    ok = (n > 0) & (np.abs(det) > 1e-12)
    safe = np.where(ok, det, 1.0)
    coef = [
        np.append(np.where(ok, d / safe, 0.0), 0.0).astype(np.float32)
        for d in (det_a, det_b, det_c)
    ]
    return height - (coef[0][cells] + coef[1][cells] * dx + coef[2][cells] * dy)
