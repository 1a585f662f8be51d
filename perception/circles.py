"""Circle envelopes of obstacle clusters: Taubin arc fit, enclosing circle, chains of circles."""

from __future__ import annotations

import numpy as np

from perception.config import CircleConfig


def _group_mean(values: np.ndarray, group: np.ndarray, count: np.ndarray) -> np.ndarray:
    return np.bincount(group, weights=values, minlength=len(count)) / np.maximum(count, 1)


def taubin_fit_groups(xy: np.ndarray, group: np.ndarray, n_groups: int) -> np.ndarray:
    """Circles `(G, 3)` cx, cy, r fitted to each group of `(K, 2)` points; NaN rows if degenerate.

    Taubin's algebraic fit (1991), all groups at once: the moments are per-group means and
    Newton's iteration on the characteristic polynomial (as in Chernov's code) runs vectorised.
    It works on a partial arc (the near side of a pole), unlike an enclosing circle.
    """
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
        for _ in range(30):  # Newton from 0 converges to the smallest positive root
            poly = a0 + root * (a1 + root * (a2 + root * a3))
            deriv = a1 + root * (2.0 * a2 + root * 3.0 * a3)
            step = poly / deriv
            root = root - step
            if not (np.abs(step) > 1e-12 * np.maximum(1.0, np.abs(root))).any():
                break
        det = root * root - root * zmean + cov_xy
        cu = (suz * (svv - root) - svz * suv) / det / 2.0
        cv = (svz * (suu - root) - suz * suv) / det / 2.0
        r = np.sqrt(cu * cu + cv * cv + zmean)
    out = np.column_stack([cu + centre_x, cv + centre_y, r])
    out[(count < 3) | ~np.isfinite(out).all(axis=1)] = np.nan
    return out


def taubin_fit(xy: np.ndarray) -> tuple[float, float, float] | None:
    """Circle (cx, cy, r) through `(K, 2)` points by Taubin's fit; None if degenerate."""
    fit = taubin_fit_groups(np.asarray(xy, dtype=np.float64), np.zeros(len(xy), np.int64), 1)[0]
    return None if np.isnan(fit).any() else (float(fit[0]), float(fit[1]), float(fit[2]))


def bounding_circles(xy: np.ndarray, group: np.ndarray, n_groups: int) -> np.ndarray:
    """`(G, 3)` circles centred on each group's bounding box, with its half-diagonal as radius."""
    lo = np.full((n_groups, 2), np.inf)
    hi = np.full((n_groups, 2), -np.inf)
    np.minimum.at(lo, group, xy)
    np.maximum.at(hi, group, xy)
    with np.errstate(invalid="ignore"):
        centre = 0.5 * (lo + hi)
    return np.column_stack([centre, 0.5 * np.hypot(*(hi - lo).T)])


def _minor_spread(xy: np.ndarray, group: np.ndarray, n_groups: int) -> np.ndarray:
    # RMS distance (m) of each group's points from its best straight line (PCA minor axis).
    count = np.bincount(group, minlength=n_groups).astype(np.float64)
    mx, my = _group_mean(xy[:, 0], group, count), _group_mean(xy[:, 1], group, count)
    u, v = xy[:, 0] - mx[group], xy[:, 1] - my[group]
    suu, svv, suv = (_group_mean(w, group, count) for w in (u * u, v * v, u * v))
    minor = 0.5 * (suu + svv) - np.sqrt(0.25 * (suu - svv) ** 2 + suv * suv)
    return np.sqrt(np.maximum(minor, 0.0))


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
    fit = taubin_fit_groups(xy, group, n_groups)
    count = np.bincount(group, minlength=n_groups)
    spread = _minor_spread(xy, group, n_groups)
    residual = np.hypot(xy[:, 0] - fit[group, 0], xy[:, 1] - fit[group, 1]) - fit[group, 2]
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


def chain_circles_groups(
    xy: np.ndarray, group: np.ndarray, n_groups: int, pad: float, config: CircleConfig
) -> np.ndarray:
    """`(M, 3)` circles of radius ≤ max_radius_m (`pad` included) tiling elongated groups.

    Each group of `(K, 2)` points is cut into tiles along its principal axes; each tile's
    points get the circle centred on their bounding box, whose radius is their farthest
    distance (+ `pad`). All groups at once: moments by bincount, 2×2 eigenvectors in closed
    form, tiles keyed by (group, tile row, tile column).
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
    lo = np.full((n_groups, 2), np.inf)
    hi = np.full((n_groups, 2), -np.inf)
    np.minimum.at(lo, group, uv)
    np.maximum.at(hi, group, uv)
    extent = np.maximum(hi - lo, 0.0)
    reach = max(config.max_radius_m - pad, 1e-3)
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
    n_tiles = int(tile.max()) + 1
    box = bounding_circles(uv, tile, n_tiles)
    radius = np.zeros(n_tiles)
    np.maximum.at(radius, tile, np.hypot(*(uv - box[tile, :2]).T))
    owner = np.zeros(n_tiles, dtype=np.int64)
    owner[tile] = group
    c, s_ = np.cos(theta)[owner], np.sin(theta)[owner]
    world = mean[owner] + np.column_stack(
        [box[:, 0] * c - box[:, 1] * s_, box[:, 0] * s_ + box[:, 1] * c]
    )
    return np.column_stack([world, radius + pad])


def chain_circles(xy: np.ndarray, pad: float, config: CircleConfig) -> np.ndarray:
    """`chain_circles_groups` for one cluster's `(K, 2)` points."""
    xy = np.asarray(xy, dtype=np.float64)
    return chain_circles_groups(xy, np.zeros(len(xy), dtype=np.int64), 1, pad, config)


def cover_radius(circles: np.ndarray, owner: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """Radii grown so that circle `owner[k]` covers point `xy[k]` (all circles at once)."""
    d = np.hypot(xy[:, 0] - circles[owner, 0], xy[:, 1] - circles[owner, 1])
    radius = circles[:, 2].copy()
    np.maximum.at(radius, owner, d)
    return radius
