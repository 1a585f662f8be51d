"""How well circles hug what the sensor saw: shares of ground and object points inside them."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

CHUNK = 65536  # points tested per query batch


def inside_any(circles: NDArray[np.float64], xy: NDArray[np.floating]) -> NDArray[np.bool_]:
    """Which `(N, 2+)` points lie inside (or on) at least one `(M, 3+)` circle x, y, r."""
    xy = np.asarray(xy, dtype=np.float64).reshape(-1, np.shape(xy)[-1] if np.size(xy) else 2)
    circles = np.asarray(circles, dtype=np.float64).reshape(-1, np.shape(circles)[-1] or 3)
    out = np.zeros(len(xy), dtype=bool)
    if len(circles) == 0 or len(xy) == 0:
        return out
    tree = cKDTree(circles[:, :2])
    reach = float(circles[:, 2].max())
    for start in range(0, len(xy), CHUNK):
        part = xy[start : start + CHUNK, :2]
        for k, near in enumerate(tree.query_ball_point(part, reach + 1e-9)):
            if near:
                c = circles[near]
                out[start + k] = bool(
                    (np.hypot(c[:, 0] - part[k, 0], c[:, 1] - part[k, 1]) <= c[:, 2] + 1e-6).any()
                )
    return out


def covered_share(circles: NDArray[np.float64], xy: NDArray[np.floating]) -> float | None:
    """The share of points inside some circle; None without points."""
    if len(xy) == 0:
        return None
    return float(inside_any(circles, xy).mean())


@dataclass(frozen=True)
class PointCover:
    """One frame: shares of the ground and of the object points that lie inside circles."""

    ground: float | None
    objects: float | None

    def as_dict(self) -> dict[str, float | None]:
        """`{"ground_covered", "object_covered"}` as eval and the benchmark report them."""
        return {"ground_covered": self.ground, "object_covered": self.objects}


def point_cover(
    circles: NDArray[np.float64],
    ground_xy: NDArray[np.floating] | None,
    object_xy: NDArray[np.floating] | None,
) -> PointCover:
    """Ground points covered (free floor swallowed: want ≈ 0) and object points covered (≈ 1)."""
    return PointCover(
        None if ground_xy is None else covered_share(circles, ground_xy),
        None if object_xy is None else covered_share(circles, object_xy),
    )


def mean_cover(frames: list[PointCover]) -> dict[str, float | None]:
    """Mean over frames of each share (frames without it left out)."""

    def mean(values: list[float | None]) -> float | None:
        kept = [v for v in values if v is not None]
        return float(np.mean(kept)) if kept else None

    return {
        "ground_covered": mean([f.ground for f in frames]),
        "object_covered": mean([f.objects for f in frames]),
    }
