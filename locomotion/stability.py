"""Support polygon and stability margin: how far the CoG projection lies inside it (eqs. 9, 15)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


def support_polygon(feet_xy: Array) -> Array:
    """Convex hull (K, 2) of the supporting feet, counter-clockwise (Andrew's monotone chain)."""
    pts = sorted(map(tuple, np.asarray(feet_xy, dtype=float)))

    def cross(o: tuple[float, ...], a: tuple[float, ...], b: tuple[float, ...]) -> float:
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list[tuple[float, ...]] = []
    upper: list[tuple[float, ...]] = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1])


def edge_lines(polygon: Array) -> tuple[Array, Array]:
    """Inward unit normals (K, 2) and offsets (K,): distance of p to edge k is n_k.p + c_k."""
    edges = np.roll(polygon, -1, axis=0) - polygon
    length = np.linalg.norm(edges, axis=1)
    if polygon.shape[0] < 3 or np.any(length < 1e-9):
        return np.zeros((1, 2)), np.array([-np.inf])  # degenerate: nothing is inside
    normals = np.column_stack([-edges[:, 1], edges[:, 0]]) / length[:, None]  # left of CCW edge
    return normals, -np.einsum("ki,ki->k", normals, polygon)


def stability_margin(polygon: Array, points: Array) -> Array:
    """Signed distance (...,) of points (..., 2) inside the polygon (negative = outside)."""
    normals, offsets = edge_lines(polygon)
    return (np.asarray(points) @ normals.T + offsets).min(axis=-1)


def max_travel_inside(polygon: Array, start: Array, direction: Array, margin: float) -> float:
    """Largest t >= 0 keeping start + t*direction `margin` inside (-inf if not at t = 0)."""
    normals, offsets = edge_lines(polygon)
    dist0 = normals @ start + offsets  # (K,) distances at t = 0, m
    if dist0.min() < margin - 1e-12:
        return -np.inf
    rate = normals @ direction  # (K,) change of distance per metre travelled
    closing = rate < -1e-15
    if not closing.any():
        return np.inf
    return float(np.min((dist0[closing] - margin) / -rate[closing]))
