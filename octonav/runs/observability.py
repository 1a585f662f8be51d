"""How well a scan pins down horizontal motion: the degeneracy of bare corridors and long walls."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

CELL_M = 0.1  # normals are fitted over 3 × 3 cells: 0.3 m of surface, half a pillar across
RADIUS_M = 20.0  # what a scan registers against; farther points are sparse and noisy
MAX_POINTS = 8000  # a line fit per 0.1 m cell needs a few points, not a whole scan's


def horizontal_observability(
    xyz: NDArray[np.float64], *, cell_m: float = CELL_M, radius_m: float = RADIUS_M
) -> float:
    """λ_min / λ_max of Σ n nᵀ over the scan's surface normals seen from above.

    `xyz` (N, 3) are the scan's points above the floor in base_link. Seen from above they
    are binned into `cell_m` cells; at every occupied cell the points of its 3 × 3
    neighbourhood give a line fit, whose normal n is weighted by how line-like the points
    are. Σ w n nᵀ is the translation information of a point-to-plane registration: a bare
    corridor or a single long wall has all its normals one way, so motion along it is
    unobservable and the ratio is near 0; pillars, corners and clutter give normals every
    way and a ratio near 1. The same scene turned any way gives the same value. 0 when there
    is nothing to see.
    """
    xy = np.asarray(xyz, dtype=np.float64)[:, :2]
    if len(xy) > MAX_POINTS:  # an even stride keeps every part of the scan
        xy = xy[:: -(-len(xy) // MAX_POINTS)]
    xy = xy[np.einsum("ij,ij->i", xy, xy) < radius_m**2]
    if len(xy) < 3:
        return 0.0
    n = int(np.ceil(2.0 * radius_m / cell_m)) + 2  # a free ring of cells round the disc
    ij = ((xy + radius_m) / cell_m).astype(np.intp) + 1
    cells, which = np.unique(ij[:, 0] * n + ij[:, 1], return_inverse=True)
    # Moments per occupied cell (coordinates from the raster's corner keep the sums small),
    # then summed over each one's 3 × 3 neighbourhood, looked up among the occupied cells.
    local = xy + radius_m
    per_cell = np.stack([np.bincount(which, weights=w, minlength=len(cells)) for w in (
        np.ones(len(xy)), local[:, 0], local[:, 1], local[:, 0] ** 2,
        local[:, 0] * local[:, 1], local[:, 1] ** 2)])  # fmt: skip
    summed = np.zeros_like(per_cell)
    for offset in (-n - 1, -n, -n + 1, -1, 0, 1, n - 1, n, n + 1):
        k = np.searchsorted(cells, cells + offset)
        k = np.minimum(k, len(cells) - 1)
        found = cells[k] == cells + offset
        summed[:, found] += per_cell[:, k[found]]
    count, sx, sy, sxx, sxy, syy = summed[:, summed[0] >= 3]
    mx, my = sx / count, sy / count
    a, b, c = sxx / count - mx * mx, sxy / count - mx * my, syy / count - my * my
    # The fitted line's direction is at 0.5 atan2(2b, a - c); its normal at 90° to it, so
    # n nᵀ = [[sin², -sin cos], [-sin cos, cos²]] of that angle, in double-angle form.
    spread = np.hypot(0.5 * (a - c), b)
    weight = np.where(a + c > 0.0, 2.0 * spread / np.maximum(a + c, 1e-18), 0.0)  # 1 = a line
    cos2, sin2 = (a - c) / np.maximum(2.0 * spread, 1e-18), b / np.maximum(spread, 1e-18)
    jxx = float(np.sum(weight * 0.5 * (1.0 - cos2)))
    jyy = float(np.sum(weight * 0.5 * (1.0 + cos2)))
    jxy = float(np.sum(weight * -0.5 * sin2))
    mean, half = 0.5 * (jxx + jyy), float(np.hypot(0.5 * (jxx - jyy), jxy))
    return 0.0 if mean + half <= 0.0 else max(0.0, (mean - half) / (mean + half))
