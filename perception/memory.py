"""A map-frame obstacle memory seen through a sensor's view: what is in view, what is clipped.

The tracker (`perception.tracking`) keeps obstacles; this module says, for one frame, which
remembered obstacles the sensor should have seen (a miss counts only then), which detections
are clipped by the edge of the view (they place tracks but give no velocity), and how much
each detection is worth (σ growing with range and with clipping).

`ObstacleMemory` splits each frame: wall chains (runs of small circles that hug a wall's
points) go to a static layer in the map frame — replaced where seen again, kept out of view,
dropped when missed in view — and only the rest (poles, people, crates: what can move) are
tracked. A real scan holds hundreds of chain circles: as tracks, their association was most of
the memory's cost, and a Kalman update has nothing to add to a wall.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from perception.config import PerceptionConfig
from perception.errors import PerceptionError
from perception.results import Intrinsics
from perception.tracking import Tracker, TrackerConfig, _gate_pairs, sweep_window

_TAU = 2.0 * np.pi
_DENSE_PAIRS = 4096  # circle × detection pairs up to which the shadow test tries them all
_WIDEST = 16  # the widest seen circles the shadow test tries against every circle

Polar = tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]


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
    distance, bearing, half = _polar(circles, sensor_xy, yaw)
    return distance, np.degrees(bearing), np.degrees(half)


def _polar(circles: NDArray[np.float64], sensor_xy: NDArray[np.float64], yaw: float) -> Polar:
    # `polar` in radians, bearing in [-π, π): the memory's every frame, in few array passes
    # (in place: with a few hundred circles the calls cost more than the arithmetic).
    dx = circles[:, 0] - sensor_xy[0]
    dy = circles[:, 1] - sensor_xy[1]
    distance = np.hypot(dx, dy)
    bearing = np.arctan2(dy, dx)
    bearing -= yaw - np.pi
    np.remainder(bearing, _TAU, out=bearing)
    bearing -= np.pi
    half = np.maximum(distance, 1e-9, out=dx)
    np.divide(circles[:, 2], half, out=half)
    np.minimum(half, 1.0, out=half)
    np.arcsin(half, out=half)
    return distance, bearing, half


def in_view(
    view: ViewLimits,
    circles: NDArray[np.float64],
    sensor_xy: NDArray[np.float64],
    yaw: float,
    seen: NDArray[np.float64],
    *,
    seen_polar: Polar | None = None,
) -> NDArray[np.bool_]:
    """Circles whole inside the view and not in the shadow of a nearer detection in `seen`
    (`seen_polar`: `seen` in polar form, in radians, when already known)."""
    distance, bearing, half = _polar(circles, sensor_xy, yaw)
    radius = circles[:, 2]
    edge = distance - radius
    out = edge >= view.near_edge_m
    np.add(distance, radius, out=edge)
    out &= edge <= view.far_edge_m
    np.abs(bearing, out=edge)
    edge += half
    out &= edge <= math.radians(view.half_fov_deg)
    if not np.count_nonzero(out):
        return out
    seen_d, seen_b, seen_half = _polar(seen, sensor_xy, yaw) if seen_polar is None else seen_polar
    # Only the K' circles whole in view need the shadow test.
    check = out.nonzero()[0]
    shadowed = _shadowed(distance.take(check), bearing.take(check), half.take(check), seen_d,
                         seen_b, seen_half)  # fmt: skip
    out[check.compress(shadowed)] = False
    return out


def _shadowed(
    d: NDArray[np.float64], b: NDArray[np.float64], h: NDArray[np.float64],
    seen_d: NDArray[np.float64], seen_b: NDArray[np.float64], seen_h: NDArray[np.float64],
) -> NDArray[np.bool_]:  # fmt: skip
    """Per circle (distance, bearing, half-width): behind a seen one within their overlap.

    A sweep in bearing, as `gate_pairs` in x: the seen circles sorted by bearing (repeated at
    ±2π for the wrap), each circle takes those within its half-width plus the widest seen one,
    and only those pairs are tested — not every circle against every detection. The few widest
    seen circles (near ones: 28° where the rest are under 5° in a real scan) would widen every
    window, so they are tested against every circle instead.
    """
    if len(seen_d) == 0 or len(d) == 0:
        return np.zeros(len(d), dtype=bool)
    if len(d) * len(seen_d) <= _DENSE_PAIRS:  # few pairs: every one tested, fewer array passes
        return _shadowed_by_all(d, b, h, seen_d, seen_b, seen_h)
    if len(seen_h) <= _WIDEST:
        return _swept(d, b, h, seen_d, seen_b, seen_h)
    wide = seen_h >= np.partition(seen_h, -_WIDEST)[-_WIDEST]
    out = _shadowed_by_all(d, b, h, seen_d.compress(wide), seen_b.compress(wide),
                           seen_h.compress(wide))  # fmt: skip
    narrow = ~wide
    if np.count_nonzero(narrow):
        out |= _swept(d, b, h, seen_d.compress(narrow), seen_b.compress(narrow),
                      seen_h.compress(narrow))  # fmt: skip
    return out


def _shadowed_by_all(
    d: NDArray[np.float64], b: NDArray[np.float64], h: NDArray[np.float64],
    seen_d: NDArray[np.float64], seen_b: NDArray[np.float64], seen_h: NDArray[np.float64],
) -> NDArray[np.bool_]:  # fmt: skip
    # `_shadowed` with every (circle, seen) pair tested: (K, S) arrays.
    hit = _overlap(b[:, None] - seen_b, seen_h + h[:, None])
    hit &= d[:, None] > seen_d
    # Not `cast(NDArray[...], …)`: the subscript is built at run time, at 10 µs a call.
    out: NDArray[np.bool_] = np.logical_or.reduce(hit, axis=1)
    return out


def _overlap(apart: NDArray[np.float64], width: NDArray[np.float64]) -> NDArray[np.bool_]:
    """Bearings `apart` (rad, both in [-π, π)) closer than `width` (≤ π) round the circle.

    The wrapped difference is |Δ| or 2π − |Δ|, so |wrap(Δ)| < w ⇔ |Δ| < w or |Δ| > 2π − w:
    no remainder, which costs more than the rest of the test on a (K, S) block. `apart` is
    overwritten.
    """
    np.abs(apart, out=apart)
    hit = apart < width
    hit |= apart > _TAU - width
    return hit


def _swept(
    d: NDArray[np.float64], b: NDArray[np.float64], h: NDArray[np.float64],
    seen_d: NDArray[np.float64], seen_b: NDArray[np.float64], seen_h: NDArray[np.float64],
) -> NDArray[np.bool_]:  # fmt: skip
    # `_shadowed` by the sweep in bearing.
    order = np.argsort(seen_b, kind="stable")
    by_bearing = seen_b.take(order)
    ring = np.concatenate([by_bearing - _TAU, by_bearing, by_bearing + _TAU])
    reach = h + np.maximum.reduce(seen_h)
    rows, at = sweep_window(ring, b - reach, b + reach)
    cols = order.take(at % len(order))
    hit = _overlap(b.take(rows) - seen_b.take(cols), seen_h.take(cols) + h.take(rows))
    hit &= d.take(rows) > seen_d.take(cols)
    return np.bincount(rows.compress(hit), minlength=len(d)) > 0


@dataclass(frozen=True)
class StaticConfig:
    """Which circles are wall chains, and how the static layer keeps them (m)."""

    link_radius_m: float = 0.1  # chain circles are no larger (circles.max_bulge_m + margin_m)
    neighbour_m: float = 0.3  # ... and have another such circle this close (centre to centre)
    replace_m: float = 0.2  # a remembered wall circle this close to a new one is replaced by it
    max_misses: int = 2  # frames a wall circle may be in view yet not seen again
    forget_beyond_m: float = 30.0  # wall circles farther from the sensor are dropped

    def __post_init__(self) -> None:
        for key in ("link_radius_m", "neighbour_m", "replace_m", "forget_beyond_m"):
            if not getattr(self, key) > 0.0:
                raise PerceptionError(f"memory: {key} must be > 0, got {getattr(self, key)}")
        if self.max_misses < 0:
            raise PerceptionError(f"memory: max_misses must be ≥ 0, got {self.max_misses}")


def wall_links(circles: NDArray[np.float64], config: StaticConfig) -> NDArray[np.bool_]:
    """Circles that are links of a wall chain: small, with another small one next to them."""
    small = circles[:, 2] <= config.link_radius_m + 1e-6
    index = small.nonzero()[0]
    out = np.zeros(len(circles), dtype=bool)
    if len(index) < 2:
        return out
    xy = circles[:, :2].take(index, axis=0)  # (NumPy is slow at `a[index, :2]`)
    # Chains come out of the detector in order along the wall: most links are within reach of
    # the next or the previous small circle, and only the rest are looked for among them all.
    step = xy[1:] - xy[:-1]
    reach = config.neighbour_m * config.neighbour_m
    near = step[:, 0] * step[:, 0] + step[:, 1] * step[:, 1] <= reach
    link = np.zeros(len(index), dtype=bool)
    link[:-1] = near
    link[1:] |= near
    rest = (~link).nonzero()[0]
    if len(rest):
        rows, cols, _ = _gate_pairs(xy.take(rest, axis=0), xy, config.neighbour_m)
        # Each circle pairs with itself: a link has at least one other.
        other = rows.compress(rest.take(rows) != cols)
        link[rest] = np.bincount(other, minlength=len(rest)) > 0
    out[index] = link
    return out


class StaticLayer:
    """Wall circles in the map frame, without ids or velocities: what a wall needs."""

    def __init__(self, config: StaticConfig | None = None) -> None:
        self.config = config or StaticConfig()
        self.circles = np.zeros((0, 3))
        self.misses = np.zeros(0, dtype=np.int64)

    def __len__(self) -> int:
        return len(self.circles)

    def update(
        self,
        walls: NDArray[np.float64],
        visible: Callable[[NDArray[np.float64]], NDArray[np.bool_]],
        sensor_xy: NDArray[np.float64],
    ) -> None:
        """Fold in this frame's wall circles `(W, 3)`; `visible` says which remembered ones the
        sensor should have seen (those not seen again count a miss)."""
        cfg = self.config
        kept, misses = self.circles, self.misses
        if len(kept) and len(walls):
            # Seen again: the new circle replaces the remembered one (no average: the wall's
            # circles land a little differently frame to frame, which would only thicken it).
            rows, _, _ = _gate_pairs(kept, walls, cfg.replace_m)
            stay = np.ones(len(kept), dtype=bool)
            stay[rows] = False
            kept, misses = kept.compress(stay, axis=0), misses.compress(stay)
        if len(kept):
            misses = misses + np.asarray(visible(kept), dtype=bool)
            dx, dy = kept[:, 0] - sensor_xy[0], kept[:, 1] - sensor_xy[1]
            dx *= dx
            dy *= dy
            dx += dy
            stay = dx <= cfg.forget_beyond_m**2
            stay &= misses <= cfg.max_misses
            kept, misses = kept.compress(stay, axis=0), misses.compress(stay)
        self.circles = np.concatenate([kept, np.asarray(walls, dtype=np.float64)[:, :3]])
        self.misses = np.concatenate([misses, np.zeros(len(walls), dtype=np.int64)])


class ObstacleMemory:
    """A map-frame memory: tracks (ids, velocities) for what may move, a static wall layer."""

    def __init__(
        self, tracker: TrackerConfig | None = None, static: StaticConfig | None = None
    ) -> None:
        self.tracker = Tracker(tracker)
        self.static = StaticLayer(static)

    def __len__(self) -> int:
        return len(self.tracker) + len(self.static)

    def tracked(self) -> NDArray[np.float64]:
        """Every remembered obstacle `(K + S, 5)`: the tracks, then the walls (at v = 0)."""
        return np.concatenate([self.tracker.tracked(), self.walls()])

    def walls(self) -> NDArray[np.float64]:
        """The static layer `(S, 5)`: x, y, r and a zero velocity."""
        out = np.zeros((len(self.static), 5))
        out[:, :3] = self.static.circles
        return out


def static_config_for(config: PerceptionConfig) -> StaticConfig:
    """The static layer's rules for a sensor preset: its chain links' largest radius."""
    circles = config.circles
    return StaticConfig(link_radius_m=circles.max_bulge_m + circles.margin_m)


def observe(
    memory: Tracker | ObstacleMemory,
    view: ViewLimits,
    circles: NDArray[np.float64],
    sensor_xy: NDArray[np.float64],
    yaw: float,
    t: float,
) -> NDArray[np.float64]:
    """Fold one frame's map-frame circles `(M, 3)` into the memory; return its `(K, 5)` content.

    A bare `Tracker` tracks every circle; an `ObstacleMemory` tracks the circles that are not
    wall chains and keeps the chains in its static layer.
    """
    circles = np.asarray(circles, dtype=np.float64).reshape(-1, 3)
    sensor_xy = np.asarray(sensor_xy, dtype=np.float64)
    seen = _polar(circles, sensor_xy, yaw)
    distance, bearing, half = seen

    def visible(remembered: NDArray[np.float64]) -> NDArray[np.bool_]:
        return in_view(view, remembered, sensor_xy, yaw, circles, seen_polar=seen)

    tracker = memory.tracker if isinstance(memory, ObstacleMemory) else memory
    if isinstance(memory, ObstacleMemory):
        wall = wall_links(circles, memory.static.config)
        if tracker._t is not None and t < tracker._t:  # neither layer takes a frame from the past
            raise PerceptionError(f"memory: time went back from {tracker._t} s to {t} s")
        memory.static.update(circles.compress(wall, axis=0), visible, sensor_xy)
        keep = ~wall
        circles = circles.compress(keep, axis=0)
        distance, bearing = distance.compress(keep), bearing.compress(keep)
        half = half.compress(keep)
    # How far each circle reaches out of the reliable view: past the near edge, the far edge
    # and the side (rad → m), as rows of one array (few calls, in place).
    radius = circles[:, 2]
    reach = np.empty((3, len(circles)))
    near, far, side = reach[0], reach[1], reach[2]
    np.subtract(distance, radius, out=near)
    np.subtract(view.near_edge_m, near, out=near)
    np.add(distance, radius, out=far)
    far -= view.far_edge_m
    np.abs(bearing, out=side)
    side += half
    side -= math.radians(view.half_fov_deg)
    np.maximum(reach, 0.0, out=reach)
    side *= distance
    out_by = np.add.reduce(reach, axis=0)  # near + far + side, in that order
    partial = out_by > 0.0
    # Clipped views count for less: σ grows with range and with how far they are clipped.
    sigma = view.sigma_per_m2 * distance
    sigma *= distance
    sigma += view.sigma_m
    sigma += out_by
    tracked = tracker.update(circles, t, visible=visible, partial=partial, sigma=sigma)
    if isinstance(memory, ObstacleMemory):
        return np.concatenate([tracked, memory.walls()])
    return tracked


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


__all__ = [
    "ObstacleMemory",
    "StaticConfig",
    "StaticLayer",
    "ViewLimits",
    "in_view",
    "observe",
    "polar",
    "static_config_for",
    "view_of",
    "wall_links",
]
