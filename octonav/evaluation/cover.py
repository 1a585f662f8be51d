"""How well circles hug what the sensor saw: shares of ground and object points inside them."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

CHUNK = 65536  # points tested per query batch


def inside_any(
    circles: NDArray[np.float64], xy: NDArray[np.floating], *, tolerance: float = 1e-6
) -> NDArray[np.bool_]:
    """Which `(N, 2+)` points lie inside (or within `tolerance` m of) a `(M, 3+)` circle."""
    xy = np.asarray(xy, dtype=np.float64).reshape(-1, np.shape(xy)[-1] if np.size(xy) else 2)
    circles = np.asarray(circles, dtype=np.float64).reshape(-1, np.shape(circles)[-1] or 3)
    out = np.zeros(len(xy), dtype=bool)
    if len(circles) == 0 or len(xy) == 0:
        return out
    tree = cKDTree(circles[:, :2])
    reach = float(circles[:, 2].max())
    for start in range(0, len(xy), CHUNK):
        part = xy[start : start + CHUNK, :2]
        near = tree.query_ball_point(part, reach + tolerance)
        size = np.fromiter((len(n) for n in near), dtype=np.int64, count=len(near))
        if not size.any():
            continue
        point = np.repeat(np.arange(len(part)), size)
        circle = np.fromiter((c for n in near for c in n), dtype=np.int64, count=int(size.sum()))
        gap = np.hypot(*(part[point] - circles[circle, :2]).T) - circles[circle, 2]
        hit = np.zeros(len(part), dtype=bool)
        hit[point[gap <= tolerance]] = True
        out[start : start + len(part)] = hit
    return out


def covered_share(
    circles: NDArray[np.float64], xy: NDArray[np.floating], *, tolerance: float = 1e-6
) -> float | None:
    """The share of points inside some circle; None without points."""
    if len(xy) == 0:
        return None
    return float(inside_any(circles, xy, tolerance=tolerance).mean())


def beyond_bulge(
    xy: NDArray[np.floating], obstacle_xy: NDArray[np.floating], bulge_m: float
) -> NDArray[np.float64]:
    """The `(K, 2)` points of `xy` farther than `bulge_m` from every obstacle point."""
    xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    if len(obstacle_xy) == 0 or len(xy) == 0:
        return xy
    distance, _ = cKDTree(np.asarray(obstacle_xy, dtype=np.float64)[:, :2]).query(
        xy, distance_upper_bound=bulge_m
    )
    return xy[~np.isfinite(distance)]


@dataclass(frozen=True)
class PointCover:
    """One frame: shares of the ground and of the object points that lie inside circles.

    `ground` counts every ground point inside a circle; `ground_beyond_bulge` only those
    farther than the bulge allowance from every obstacle point (free floor swallowed).
    """

    ground: float | None
    ground_beyond_bulge: float | None
    objects: float | None

    def as_dict(self) -> dict[str, float | None]:
        """The shares under the names eval and the benchmark report."""
        return {"ground_covered": self.ground, "ground_covered_beyond_bulge":
                self.ground_beyond_bulge, "object_covered": self.objects}  # fmt: skip


FIELDS = ("ground_covered", "ground_covered_beyond_bulge", "object_covered")


def point_cover(
    circles: NDArray[np.float64],
    ground_xy: NDArray[np.floating] | None,
    object_xy: NDArray[np.floating] | None,
    *,
    bulge_m: float = 0.1,
    obstacle_xy: NDArray[np.floating] | None = None,
    tolerance: float = 1e-6,
) -> PointCover:
    """Ground points covered (free floor swallowed: want ≈ 0) and object points covered (≈ 1).

    `obstacle_xy` (default: the object points) are what the bulge is measured from;
    `tolerance` (m) absorbs rounded circles (obstacles.jsonl keeps 0.1 mm).
    """
    objects = None if object_xy is None else covered_share(circles, object_xy, tolerance=tolerance)
    if ground_xy is None or len(ground_xy) == 0:
        return PointCover(None, None, objects)
    ground_xy = np.asarray(ground_xy, dtype=np.float64)[:, :2]
    inside = ground_xy[inside_any(circles, ground_xy)]
    reference = obstacle_xy if obstacle_xy is not None else object_xy
    far = inside if reference is None else beyond_bulge(inside, reference, bulge_m)
    return PointCover(len(inside) / len(ground_xy), len(far) / len(ground_xy), objects)


def mean_cover(frames: list[PointCover]) -> dict[str, float | None]:
    """Mean over frames of each share (frames without it left out)."""
    out: dict[str, float | None] = {}
    for name in FIELDS:
        kept = [v for v in (f.as_dict()[name] for f in frames) if v is not None]
        out[name] = float(np.mean(kept)) if kept else None
    return out
