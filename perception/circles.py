"""Circle envelopes of obstacle clusters: Taubin arc fit, enclosing circle, chains of circles."""

from __future__ import annotations

import numpy as np

from perception.config import CircleConfig


def _norm(dx: np.ndarray, dy: np.ndarray) -> np.ndarray:
    # Euclidean length: np.hypot calls libm's overflow-safe hypot, ~6x slower here, and
    # the coordinates (≤ 100 m) cannot overflow.
    return np.sqrt(dx * dx + dy * dy)


def _group_mean(values: np.ndarray, group: np.ndarray, count: np.ndarray) -> np.ndarray:
    return np.bincount(group, weights=values, minlength=len(count)) / np.maximum(count, 1)


def _group_extent(values: np.ndarray, group: np.ndarray, n_groups: int) -> tuple[np.ndarray, ...]:
    # Per-group min and max of each column of `values` (K, C): one 1-D ufunc.at per column
    # (numpy's fast path; a 2-D ufunc.at is many times slower).
    lo = np.full((n_groups, values.shape[1]), np.inf)
    hi = np.full((n_groups, values.shape[1]), -np.inf)
    for c in range(values.shape[1]):
        column = np.ascontiguousarray(values[:, c], dtype=np.float64)
        np.minimum.at(lo[:, c], group, column)
        np.maximum.at(hi[:, c], group, column)
    return lo, hi


def taubin_fit_groups(xy: np.ndarray, group: np.ndarray, n_groups: int) -> np.ndarray:
    """Circles `(G, 3)` cx, cy, r fitted to each group of `(K, 2)` points; NaN rows if degenerate.

    Taubin's algebraic fit (1991), all groups at once: the moments are per-group means and
    Newton's iteration on the characteristic polynomial (as in Chernov's code) runs vectorised.
    It works on a partial arc (the near side of a pole), unlike an enclosing circle.
    """
    return _taubin(xy, group, n_groups)[0]


def _taubin(xy: np.ndarray, group: np.ndarray, n_groups: int) -> tuple[np.ndarray, np.ndarray]:
    # Taubin's fit and, from the same moments, each group's RMS distance (m) from its best
    # straight line (PCA minor axis).
    count = np.bincount(group, minlength=n_groups).astype(np.float64)
    centre_x = _group_mean(xy[:, 0], group, count)
    centre_y = _group_mean(xy[:, 1], group, count)
    u = xy[:, 0] - centre_x[group]
    v = xy[:, 1] - centre_y[group]
    z = u * u + v * v
    zmean = _group_mean(z, group, count)
    zc = z - zmean[group]
    suu, svv, suv = (_group_mean(w, group, count) for w in (u * u, v * v, u * v))
    suz, svz, szz = (_group_mean(w, group, count) for w in (u * zc, v * zc, zc * zc))
    cov_xy = suu * svv - suv * suv
    a3 = 4.0 * zmean
    a2 = -3.0 * zmean * zmean - szz
    a1 = szz * zmean + 4.0 * cov_xy * zmean - suz * suz - svz * svz
    a0 = suz * (suz * svv - svz * suv) + svz * (svz * suu - suz * suv) - szz * cov_xy
    root = np.zeros(n_groups)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        # Newton from 0 converges to the smallest positive root; the groups still moving are
        # iterated alone (a few collinear ones may run the whole 30 steps).
        active = np.arange(n_groups)
        b0, b1, b2, b3 = a0, a1, a2, a3
        for _ in range(30):
            x = root[active]
            poly = b0 + x * (b1 + x * (b2 + x * b3))
            deriv = b1 + x * (2.0 * b2 + x * 3.0 * b3)
            step = poly / deriv
            x = x - step
            root[active] = x
            moving = np.abs(step) > 1e-12 * np.maximum(1.0, np.abs(x))
            if not moving.any():
                break
            if moving.sum() < 0.5 * len(active):
                active = active[moving]
                b0, b1, b2, b3 = b0[moving], b1[moving], b2[moving], b3[moving]
        det = root * root - root * zmean + cov_xy
        cu = (suz * (svv - root) - svz * suv) / det / 2.0
        cv = (svz * (suu - root) - suz * suv) / det / 2.0
        r = np.sqrt(cu * cu + cv * cv + zmean)
    out = np.column_stack([cu + centre_x, cv + centre_y, r])
    out[(count < 3) | ~np.isfinite(out).all(axis=1)] = np.nan
    minor = 0.5 * (suu + svv) - np.sqrt(0.25 * (suu - svv) ** 2 + suv * suv)
    return out, np.sqrt(np.maximum(minor, 0.0))


def taubin_fit(xy: np.ndarray) -> tuple[float, float, float] | None:
    """Circle (cx, cy, r) through `(K, 2)` points by Taubin's fit; None if degenerate."""
    fit = taubin_fit_groups(np.asarray(xy, dtype=np.float64), np.zeros(len(xy), np.int64), 1)[0]
    return None if np.isnan(fit).any() else (float(fit[0]), float(fit[1]), float(fit[2]))


def bounding_circles(xy: np.ndarray, group: np.ndarray, n_groups: int) -> np.ndarray:
    """`(G, 3)` circles centred on each group's bounding box, with its half-diagonal as radius."""
    lo, hi = _group_extent(xy, group, n_groups)
    with np.errstate(invalid="ignore"):
        centre = 0.5 * (lo + hi)
    return np.column_stack([centre, 0.5 * _norm(*(hi - lo).T)])


def fit_compact_groups(
    xy: np.ndarray, group: np.ndarray, n_groups: int, config: CircleConfig, *, noise_m: float
) -> np.ndarray:
    """One circle per compact group: the arc fit where stable, else the bounding-box circle.

    The arc fit is used only where the points form an arc: they stray from their best line
    by more than `noise_m`, and from the fitted circle by less than half as much. It is
    rejected when its radius is far beyond the group's extent or beyond `max_radius_m`.
    Radii are not yet grown to cover the points.
    """
    box = bounding_circles(xy, group, n_groups)
    if config.fit != "taubin":
        return box
    fit, spread = _taubin(xy, group, n_groups)
    count = np.bincount(group, minlength=n_groups)
    residual = _norm(xy[:, 0] - fit[group, 0], xy[:, 1] - fit[group, 1]) - fit[group, 2]
    rms = np.sqrt(_group_mean(residual * residual, group, count.astype(np.float64)))
    with np.errstate(invalid="ignore"):
        stable = (
            (count >= 4)
            & (fit[:, 2] >= 0.5 * box[:, 2])
            & (fit[:, 2] <= config.max_arc_radius_ratio * np.maximum(box[:, 2], 1e-6))
            & (fit[:, 2] <= config.max_radius_m)
            & (spread >= noise_m)
            & (rms <= 0.5 * spread)
        )
    return np.where(stable[:, None], fit, box)


def tile_groups(xy: np.ndarray, group: np.ndarray, n_groups: int, reach: float) -> np.ndarray:
    """Tile id per point: each group cut along its principal axes into tiles whose points lie
    within `reach` of the tile's bounding-box centre (two people side by side → two tiles).

    All groups at once: moments by bincount, 2×2 eigenvectors in closed form, tiles keyed by
    (group, tile row, tile column) and numbered 0 … T−1.
    """
    count = np.bincount(group, minlength=n_groups).astype(np.float64)
    mean = np.column_stack([_group_mean(xy[:, k], group, count) for k in (0, 1)])
    off = xy - mean[group]
    suu, svv, suv = (
        _group_mean(w, group, count)
        for w in (off[:, 0] ** 2, off[:, 1] ** 2, off[:, 0] * off[:, 1])
    )
    theta = 0.5 * np.arctan2(2.0 * suv, suu - svv)  # major-axis direction (rad)
    cos_t, sin_t = np.cos(theta)[group], np.sin(theta)[group]
    uv = np.column_stack(
        [off[:, 0] * cos_t + off[:, 1] * sin_t, -off[:, 0] * sin_t + off[:, 1] * cos_t]
    )
    lo, hi = _group_extent(uv, group, n_groups)
    extent = np.maximum(hi - lo, 0.0)
    reach = max(reach, 1e-3)
    side = reach * np.sqrt(2.0)  # square tile whose half-diagonal is `reach`
    tiles = np.maximum(1, np.ceil(extent / side - 1e-9)).astype(np.int64)
    # A thin group: one row of long tiles, each still inside the radius limit.
    half_width = extent[:, 1] / 2
    half_len = np.sqrt(np.maximum(reach * reach - half_width**2, (reach * 0.25) ** 2))
    thin = tiles[:, 1] == 1
    tiles[thin, 0] = np.maximum(1, np.ceil(extent[thin, 0] / (2 * half_len[thin]) - 1e-9))
    step = np.maximum(extent / tiles, 1e-9)
    idx = np.minimum(((uv - lo[group]) / step[group]).astype(np.int64), tiles[group] - 1)
    first = np.concatenate([[0], np.cumsum(tiles[:, 0] * tiles[:, 1])[:-1]])
    key = first[group] + idx[:, 0] * tiles[group, 1] + idx[:, 1]
    _, tile = np.unique(key, return_inverse=True)
    return tile.reshape(-1)


def near_side_bulge(
    circles: np.ndarray,
    xy: np.ndarray,
    owner: np.ndarray,
    origin: tuple[float, float],
    *,
    samples: int = 16,
) -> np.ndarray:
    """`(G,)` how far (m) each circle's sensor-facing half reaches beyond its group's points.

    The boundary is sampled at `samples` angles; a sample counts when it lies within 60° of
    the direction to the sensor at `origin` (the far side lies behind the points, unseen;
    a pole's limbs are seen at grazing angles, sparsely), and its bulge is its distance to
    the nearest point `xy[k]` of group `owner[k]`.
    """
    n = len(circles)
    angle = np.linspace(0.0, 2.0 * np.pi, samples, endpoint=False)
    ox, oy = origin
    to_sensor = np.arctan2(oy - circles[:, 1], ox - circles[:, 0])
    # within 60° of the sensor's direction: the limbs of a pole's arc are seen at grazing angles
    near = np.cos(angle[None, :] - to_sensor[:, None]) > 0.5
    # Only the near samples (a third of them) are measured: each circle's near sample indices,
    # padded with its first one (a repeat does not change the maximum).
    width = max(int(near.sum(axis=1).max(initial=0)), 1)
    order = np.argsort(~near, axis=1, kind="stable")[:, :width]
    pick = np.where(np.take_along_axis(near, order, axis=1), order, order[:, :1])
    j = pick[owner]  # (K, width) sample index per point
    r = circles[owner, 2, None]
    qx = circles[owner, 0, None] + r * np.cos(angle)[j]
    qy = circles[owner, 1, None] + r * np.sin(angle)[j]
    dx, dy = xy[:, 0, None] - qx, xy[:, 1, None] - qy
    flat = np.full(n * samples, np.inf)
    index = owner[:, None] * samples + j
    np.minimum.at(flat, index.ravel(), (dx * dx + dy * dy).ravel())  # 1-D: numpy's fast ufunc.at
    with np.errstate(invalid="ignore"):
        nearest = np.where(near, flat.reshape(n, samples), 0.0).max(axis=1, initial=0.0)
    return np.sqrt(nearest)


def sagitta_ratio(
    xy: np.ndarray, group: np.ndarray, n_groups: int, origin: tuple[float, float]
) -> tuple[np.ndarray, np.ndarray]:
    """`(G,)` how far each group's visible surface bows toward the sensor, and how thick it is,
    both over its half-width.

    Each group's points get a coordinate t along its principal axis and a depth d across it,
    pointing away from the sensor at `origin`; d = a + b·t + c·t² is fitted by least squares and
    the bow is c·h² / h with h the half-width: a pole's or a person's front is convex toward
    the sensor (≈ 0.2–0.7), a straight wall ≈ 0, the inside of an L or a U negative. The
    thickness is the fit's RMS residual / h: a surface (wall, L, U) ≈ 0, a blob seen in depth
    (a walking pedestrian through 64 rings) larger. NaN for fewer than 3 points.
    """
    count = np.bincount(group, minlength=n_groups).astype(np.float64)
    mx, my = _group_mean(xy[:, 0], group, count), _group_mean(xy[:, 1], group, count)
    ox, oy = xy[:, 0] - mx[group], xy[:, 1] - my[group]
    suu, svv, suv = (_group_mean(w, group, count) for w in (ox * ox, oy * oy, ox * oy))
    minor = 0.5 * np.arctan2(2.0 * suv, suu - svv) + 0.5 * np.pi  # minor-axis direction (rad)
    ux, uy = np.cos(minor), np.sin(minor)
    away = ux * (mx - origin[0]) + uy * (my - origin[1]) < 0.0
    ux, uy = np.where(away, -ux, ux), np.where(away, -uy, uy)  # depth: away from the sensor
    t = -ox * uy[group] + oy * ux[group]
    d = ox * ux[group] + oy * uy[group]
    lo = np.full(n_groups, np.inf)
    hi = np.full(n_groups, -np.inf)
    np.minimum.at(lo, group, t)
    np.maximum.at(hi, group, t)
    half = np.maximum((hi - lo) / 2.0, 1e-9)
    t2 = t * t  # powers by products: t**k goes through pow(), many times slower
    s = [count > 0, _group_mean(t, group, count), _group_mean(t2, group, count),
         _group_mean(t2 * t, group, count), _group_mean(t2 * t2, group, count)]  # fmt: skip
    s[0] = s[0].astype(np.float64)
    r = [_group_mean(d, group, count), _group_mean(d * t, group, count),
         _group_mean(d * t2, group, count)]  # fmt: skip
    # The 3×3 normal equations [[s0 s1 s2] [s1 s2 s3] [s2 s3 s4]] · coef = r of every group at
    # once by Cramer's rule (np.linalg.solve on G tiny systems costs ten times more).
    c00, c01, c02 = s[2] * s[4] - s[3] * s[3], s[2] * s[3] - s[1] * s[4], s[1] * s[3] - s[2] * s[2]
    c11, c12, c22 = s[0] * s[4] - s[2] * s[2], s[1] * s[2] - s[0] * s[3], s[0] * s[2] - s[1] * s[1]
    det = s[0] * c00 + s[1] * c01 + s[2] * c02
    ok = (count >= 3) & (np.abs(det) > 1e-18)
    safe = np.where(ok, det, 1.0)
    coef = np.column_stack(
        [
            (c00 * r[0] + c01 * r[1] + c02 * r[2]) / safe,
            (c01 * r[0] + c11 * r[1] + c12 * r[2]) / safe,
            (c02 * r[0] + c12 * r[1] + c22 * r[2]) / safe,
        ]
    )
    coef[~ok] = 0.0
    residual = d - (coef[group, 0] + t * (coef[group, 1] + t * coef[group, 2]))
    rms = np.sqrt(_group_mean(residual * residual, group, count))
    sag = np.where(ok, coef[:, 2] * half, np.nan)
    return sag, np.where(ok, rms / half, np.nan)


def finest_cells(resolution: float, max_bulge: float) -> int:
    """Sub-cells per grid cell side for chains: a sub-cell's diagonal is at most `max_bulge`."""
    return max(1, int(np.ceil(resolution * np.sqrt(2.0) / max_bulge - 1e-9)))


def chain_circles_points(
    x: np.ndarray,
    y: np.ndarray,
    rank: np.ndarray,
    cell_ix: np.ndarray,
    cell_iy: np.ndarray,
    owner: np.ndarray,
    origin: tuple[float, float],
    resolution: float,
    max_bulge: float,
) -> np.ndarray:
    """`(M, 3)` circles, each of radius ≤ `max_bulge`, covering every point of chained clusters.

    `x, y` (m) are the points; `rank[k]` indexes point k's grid cell in `cell_ix, cell_iy`
    (its grid column and row) and `owner` (its cluster); `origin` is the grid's corner (m).
    Points are binned into sub-cells whose diagonal is ≤ `max_bulge`; each occupied sub-cell
    has its points' mean and their farthest distance from it. Coarser blocks of 2ʲ × 2ʲ
    sub-cells of one cluster (up to 2·max_bulge wide) are tried first: a block becomes one
    circle centred on its sub-cell mean nearest the block's mean when it covers all the
    block's points (triangle inequality over the sub-cells) within `max_bulge` less half that
    offset. The circles thus sit on the points and follow any outline (walls, L and U shapes):
    none reaches more than `max_bulge` beyond its centre. All clusters at once.
    """
    if len(x) == 0:
        return np.zeros((0, 3))
    k = finest_cells(resolution, max_bulge)
    side = resolution / k
    x32 = np.asarray(x, dtype=np.float32)
    y32 = np.asarray(y, dtype=np.float32)
    if k == 1:  # the grid cells are the sub-cells: no per-point binning needed
        key = np.asarray(rank, dtype=np.intp)
    else:  # position inside the point's own grid cell, in sub-cells (clipped: float32 edges)
        scale = np.float32(k / resolution)
        fx = (x32 - np.float32(origin[0])) * scale - (cell_ix * k).astype(np.float32)[rank]
        fy = (y32 - np.float32(origin[1])) * scale - (cell_iy * k).astype(np.float32)[rank]
        sx = np.clip(fx.astype(np.intp), 0, k - 1)
        sy = np.clip(fy.astype(np.intp), 0, k - 1)
        key = (rank * k + sx) * k + sy
    size = len(cell_ix) * k * k
    count = np.bincount(key, minlength=size)
    filled = np.flatnonzero(count)
    if len(filled) == size:
        sub = key
    else:
        slot = np.zeros(size, dtype=np.intp)
        slot[filled] = np.arange(len(filled))
        sub = slot[key]
    n = count[filled].astype(np.float64)
    mean = np.column_stack(
        [np.bincount(sub, weights=v, minlength=len(filled)) / n for v in (x32, y32)]
    )
    mean32 = mean.astype(np.float32)
    dx = x32 - mean32[sub, 0]
    dy = y32 - mean32[sub, 1]
    reach32 = np.zeros(len(filled), dtype=np.float32)  # same dtype as the values: fast ufunc.at
    np.maximum.at(reach32, sub, np.sqrt(dx * dx + dy * dy))
    reach = reach32.astype(np.float64)
    cell = filled // (k * k)
    gx = cell_ix[cell] * k + (filled // k) % k  # sub-cell column and row on the whole grid
    gy = cell_iy[cell] * k + filled % k
    group = owner[cell].astype(np.int64)
    out = []
    done = np.zeros(len(filled), dtype=bool)
    level = int(np.floor(np.log2(max(2.0 * max_bulge / side, 1.0)) + 1e-9))
    for j in range(level, 0, -1):
        live = np.flatnonzero(~done)
        if len(live) == 0:
            break
        block_key = (group[live] << 42) | ((gx[live] >> j) << 21) | (gy[live] >> j)
        _, block = np.unique(block_key, return_inverse=True)
        nb = int(block.max()) + 1
        w = n[live]
        total = np.bincount(block, weights=w, minlength=nb)
        centre = np.column_stack(
            [np.bincount(block, weights=w * mean[live, c], minlength=nb) / total for c in (0, 1)]
        )
        # Snap each block's centre to its nearest sub-cell mean: the circle sits on points (and
        # lands on the same spot frame after frame, which the tracker needs). Half the snap's
        # offset counts against the allowance: noisy wall points do not push the circle out.
        gap = _norm(*(mean[live] - centre[block]).T)
        # Per block the first sub-cell of least gap, by two scatter-minimums (no sort).
        least = np.full(nb, np.inf)
        np.minimum.at(least, block, gap)
        tie = np.flatnonzero(gap == least[block])
        first = np.full(nb, len(live), dtype=np.intp)
        np.minimum.at(first, block[tie], tie)
        offset = gap[first]
        centre = mean[live[first]]
        radius = np.zeros(nb)
        np.maximum.at(radius, block, _norm(*(mean[live] - centre[block]).T) + reach[live])
        accept = radius + 0.5 * offset <= max_bulge
        out.append(np.column_stack([centre[accept], radius[accept]]))
        done[live[accept[block]]] = True
    rest = ~done
    out.append(np.column_stack([mean[rest], reach[rest]]))
    circles = np.concatenate(out, axis=0)
    # float32 rounding of the distances above (m, coordinates ≤ 100 m); a lone point's circle
    # gets half a sub-cell, not a zero radius (still within max_bulge: side·√2 ≤ max_bulge).
    circles[:, 2] = np.maximum(circles[:, 2] + 3e-5, side / 2)
    return circles


def chain_circles(xy: np.ndarray, max_bulge: float, *, resolution: float = 0.1) -> np.ndarray:
    """`chain_circles_points` for one cluster's `(K, 2)` points, on a grid through (0, 0)."""
    xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    ix = np.floor(xy[:, 0] / resolution).astype(np.int64)
    iy = np.floor(xy[:, 1] / resolution).astype(np.int64)
    lo_x, lo_y = (int(ix.min()), int(iy.min())) if len(xy) else (0, 0)
    cells, rank = np.unique(np.column_stack([ix - lo_x, iy - lo_y]), axis=0, return_inverse=True)
    origin = (lo_x * resolution, lo_y * resolution)
    return chain_circles_points(
        xy[:, 0], xy[:, 1], rank.reshape(-1), cells[:, 0], cells[:, 1],
        np.zeros(len(cells), dtype=np.int64), origin, resolution, max_bulge,
    )  # fmt: skip


def cover_radius(circles: np.ndarray, owner: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """Radii grown so that circle `owner[k]` covers point `xy[k]` (all circles at once)."""
    d = _norm(xy[:, 0] - circles[owner, 0], xy[:, 1] - circles[owner, 1])
    radius = circles[:, 2].copy()
    np.maximum.at(radius, owner, d)
    return radius
