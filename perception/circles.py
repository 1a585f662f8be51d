"""Circle envelopes of obstacle clusters: Taubin arc fit, enclosing circle, chains of circles."""

from __future__ import annotations

import numpy as np

from perception.config import CircleConfig


def taubin_fit(xy: np.ndarray) -> tuple[float, float, float] | None:
    """Circle (cx, cy, r) through `(K, 2)` points by Taubin's algebraic fit; None if degenerate.

    Works on a partial arc (the near side of a pole), unlike an enclosing circle.
    Taubin (1991); the Newton iteration on the characteristic polynomial follows Chernov's code.
    """
    if len(xy) < 3:
        return None
    centre = xy.mean(axis=0)
    u, v = (xy - centre).T
    z = u * u + v * v
    zmean = z.mean()
    zc = z - zmean
    suu, svv, suv = (u * u).mean(), (v * v).mean(), (u * v).mean()
    suz, svz, szz = (u * zc).mean(), (v * zc).mean(), (zc * zc).mean()
    cov_xy = suu * svv - suv * suv
    var_z = szz
    a3 = 4.0 * zmean
    a2 = -3.0 * zmean * zmean - szz
    a1 = var_z * zmean + 4.0 * cov_xy * zmean - suz * suz - svz * svz
    a0 = suz * (suz * svv - svz * suv) + svz * (svz * suu - suz * suv) - var_z * cov_xy
    a22, a33 = a2 + a2, a3 + a3 + a3
    root = 0.0
    for _ in range(50):  # Newton from 0 converges to the smallest positive root
        poly = a0 + root * (a1 + root * (a2 + root * a3))
        deriv = a1 + root * (a22 + root * a33)
        if deriv == 0:
            return None
        step = root - poly / deriv
        if not np.isfinite(step):
            return None
        if abs(step - root) < 1e-12 * max(1.0, abs(step)):
            root = step
            break
        root = step
    det = root * root - root * zmean + cov_xy
    if abs(det) < 1e-18:
        return None
    cu = (suz * (svv - root) - svz * suv) / det / 2.0
    cv = (svz * (suu - root) - suz * suv) / det / 2.0
    r = float(np.sqrt(cu * cu + cv * cv + zmean))
    if not np.isfinite(r):
        return None
    return float(cu + centre[0]), float(cv + centre[1]), r


def enclosing_circle(xy: np.ndarray, *, iterations: int = 64) -> tuple[float, float, float]:
    """An enclosing circle (cx, cy, r) of `(K, 2)` points: Bădoiu–Clarkson centre, exact cover."""
    centre = 0.5 * (xy.min(axis=0) + xy.max(axis=0))
    for k in range(iterations):
        far = xy[np.argmax(((xy - centre) ** 2).sum(axis=1))]
        centre = centre + (far - centre) / (k + 2)
    r = float(np.sqrt(((xy - centre) ** 2).sum(axis=1).max()))
    return float(centre[0]), float(centre[1]), r


def fit_compact(xy: np.ndarray, config: CircleConfig) -> tuple[float, float, float]:
    """One circle for a compact cluster: the arc fit when stable, else the enclosing circle."""
    cx, cy, r_enc = enclosing_circle(xy)
    if config.fit == "taubin" and len(xy) >= 4:
        fit = taubin_fit(xy)
        if fit is not None and r_enc * 0.5 <= fit[2] <= config.max_arc_radius_ratio * r_enc:
            if fit[2] <= config.max_radius_m or r_enc > config.max_radius_m:
                cx, cy, r_enc = fit
    return cx, cy, r_enc


def chain_circles(xy: np.ndarray, pad: float, config: CircleConfig) -> np.ndarray:
    """`(M, 3)` circles of radius ≤ max_radius_m (plus `pad`) tiling an elongated cluster.

    The cluster is cut into tiles along its principal axes; each tile's points get the circle
    centred on their bounding box, whose radius is their farthest distance (+ `pad`).
    """
    centre = xy.mean(axis=0)
    _, _, vt = np.linalg.svd(xy - centre, full_matrices=False)
    uv = (xy - centre) @ vt.T  # principal-axis coordinates (m)
    reach = max(config.max_radius_m - pad, 1e-3)
    side = reach * np.sqrt(2.0)  # square tile whose half-diagonal is `reach`
    extent = uv.max(axis=0) - uv.min(axis=0)
    tiles = np.maximum(1, np.ceil(extent / side - 1e-9)).astype(int)
    if tiles[1] == 1:  # a thin cluster: long tiles, each still inside the radius limit
        width = extent[1] / 2
        half_len = np.sqrt(max(reach * reach - width * width, (reach * 0.25) ** 2))
        tiles[0] = max(1, int(np.ceil(extent[0] / (2 * half_len) - 1e-9)))
    step = extent / tiles
    idx = np.minimum(((uv - uv.min(axis=0)) / np.maximum(step, 1e-9)).astype(int), tiles - 1)
    key = idx[:, 0] * tiles[1] + idx[:, 1]
    out = []
    for k in np.unique(key):
        part = uv[key == k]
        mid = 0.5 * (part.min(axis=0) + part.max(axis=0))
        r = float(np.sqrt(((part - mid) ** 2).sum(axis=1).max())) + pad
        world = centre + mid @ vt
        out.append((world[0], world[1], r))
    return np.asarray(out, dtype=np.float64).reshape(-1, 3)


def cover_radius(
    circles: np.ndarray, owner: np.ndarray, xy: np.ndarray, *, minimum: np.ndarray | None = None
) -> np.ndarray:
    """Radii grown so that circle `owner[k]` covers point `xy[k]` (all circles at once)."""
    d = np.sqrt(((xy - circles[owner, :2]) ** 2).sum(axis=1))
    radius = circles[:, 2].copy() if minimum is None else np.maximum(circles[:, 2], minimum)
    np.maximum.at(radius, owner, d)
    return radius
