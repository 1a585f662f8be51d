"""A map-frame obstacle memory seen through a sensor's view: what is in view, what is clipped.

The tracker (`perception.tracking`) keeps obstacles; this module says, for one frame, which
remembered obstacles the sensor should have seen (a miss counts only then), which detections
are clipped by the edge of the view (they place tracks but give no velocity), and how much
each detection is worth (σ growing with range and with clipping).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from perception.config import PerceptionConfig
from perception.results import Intrinsics
from perception.tracking import Tracker


@dataclass(frozen=True)
class ViewLimits:
    """Where an obstacle counts as whole in view (horizontal, from the sensor; m and deg)."""

    near_edge_m: float  # an obstacle's near edge closer than this is (partly) below the view
    far_edge_m: float  # its far edge beyond this is (partly) out of range
    half_fov_deg: float  # 180 = all round
    sigma_m: float  # σ of a detected centre at the sensor ...
    sigma_per_m2: float  # ... growing with the square of the distance (m / m²)


def polar(
    circles: NDArray[np.float64], sensor_xy: NDArray[np.float64], yaw: float
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Horizontal distance (m), bearing from the heading (deg) and angular half-width (deg)."""
    offset = circles[:, :2] - sensor_xy
    distance = np.hypot(offset[:, 0], offset[:, 1])
    bearing = (np.degrees(np.arctan2(offset[:, 1], offset[:, 0]) - yaw) + 180.0) % 360.0 - 180.0
    ratio = np.clip(circles[:, 2] / np.maximum(distance, 1e-9), 0.0, 1.0)
    return distance, bearing, np.degrees(np.arcsin(ratio))


def in_view(
    view: ViewLimits,
    circles: NDArray[np.float64],
    sensor_xy: NDArray[np.float64],
    yaw: float,
    seen: NDArray[np.float64],
) -> NDArray[np.bool_]:
    """Circles whole inside the view and not in the shadow of a nearer detection in `seen`."""
    distance, bearing, half = polar(circles, sensor_xy, yaw)
    out = distance - circles[:, 2] >= view.near_edge_m
    out &= distance + circles[:, 2] <= view.far_edge_m
    out &= np.abs(bearing) + half <= view.half_fov_deg
    seen_d, seen_b, seen_half = polar(seen, sensor_xy, yaw)
    # (K, M): remembered circle k lies behind detection m, within their angular overlap.
    apart = np.abs((bearing[:, None] - seen_b[None, :] + 180.0) % 360.0 - 180.0)
    shadowed = (distance[:, None] > seen_d[None, :]) & (apart < seen_half[None, :] + half[:, None])
    return out & ~shadowed.any(axis=1)


def observe(
    tracker: Tracker,
    view: ViewLimits,
    circles: NDArray[np.float64],
    sensor_xy: NDArray[np.float64],
    yaw: float,
    t: float,
) -> NDArray[np.float64]:
    """Fold one frame's map-frame circles `(M, 3)` into the tracker; return its `(K, 5)` memory."""
    circles = np.asarray(circles, dtype=np.float64).reshape(-1, 3)
    distance, bearing, half = polar(circles, sensor_xy, yaw)
    # How far each circle reaches out of the reliable view (m, and deg at the side).
    near = np.maximum(0.0, view.near_edge_m - (distance - circles[:, 2]))
    far = np.maximum(0.0, distance + circles[:, 2] - view.far_edge_m)
    side = np.maximum(0.0, np.abs(bearing) + half - view.half_fov_deg)
    partial = (near > 0.0) | (far > 0.0) | (side > 0.0)
    sigma = view.sigma_m + view.sigma_per_m2 * distance**2
    sigma = sigma + near + far + np.radians(side) * distance  # clipped views count for less

    def visible(remembered: NDArray[np.float64]) -> NDArray[np.bool_]:
        return in_view(view, remembered, sensor_xy, yaw, circles)

    return tracker.update(circles, t, visible=visible, partial=partial, sigma=sigma)


def view_of(
    config: PerceptionConfig,
    extrinsic: NDArray[np.float64],
    *,
    intrinsics: Intrinsics | None = None,
    obstacle_top_m: float = 0.1,
) -> ViewLimits:
    """The reliable view of a sensor from its preset and mount.

    A depth camera (`intrinsics` given): its horizontal field of view, out to the end of its
    range less a margin, and in from where the lower edge of its view rises above
    `obstacle_top_m` (a low obstacle nearer than that is seen clipped). A LiDAR: all round,
    from its minimum range out to where the grid ends.
    """
    grid = config.grid
    reach = float(min(config.range.max_m, max(abs(v) for v in (*grid.x_range_m, *grid.y_range_m))))
    if intrinsics is None:
        return ViewLimits(
            near_edge_m=config.range.min_m + 0.1, far_edge_m=0.75 * reach, half_fov_deg=180.0,
            sigma_m=0.03, sigma_per_m2=0.001,
        )  # fmt: skip
    axis = extrinsic[:3, 2] if config.mount.optical_frame else extrinsic[:3, 0]
    half_h = np.degrees(
        np.arctan(max(intrinsics.cx, intrinsics.width - intrinsics.cx) / intrinsics.fx)
    )
    half_v = np.arctan(max(intrinsics.cy, intrinsics.height - intrinsics.cy) / intrinsics.fy)
    pitch_down = float(np.arcsin(np.clip(-axis[2], -1.0, 1.0)))
    lower_edge = pitch_down + half_v  # the view's lower edge, radians below horizontal
    height = float(extrinsic[2, 3]) - obstacle_top_m
    near = height / np.tan(lower_edge) if lower_edge > 0.0 and height > 0.0 else 0.0
    return ViewLimits(
        near_edge_m=max(config.range.min_m, float(near)), far_edge_m=0.9 * reach,
        half_fov_deg=float(half_h) - 2.0, sigma_m=0.02, sigma_per_m2=0.01,
    )  # fmt: skip


__all__ = ["ViewLimits", "in_view", "observe", "polar", "view_of"]
