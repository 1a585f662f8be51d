"""Circle geometry of §3.1: robot envelope circles and the distance of eq. (1)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from planning.config import PlannerConfig


def as_circles(obstacles: NDArray[np.float64]) -> NDArray[np.float64]:
    """`(Q, 3+)` float64 obstacle circles x, y, r[, vx, vy]; an empty input becomes `(0, 3)`."""
    circles = np.asarray(obstacles, dtype=np.float64)
    return circles.reshape(-1, circles.shape[-1] if circles.size else 3)


def robot_circle_offsets(
    config: PlannerConfig, yaw: float
) -> tuple[NDArray[np.complex128], NDArray[np.float64]]:
    """Envelope circle centres relative to the robot (map frame, as complex x + iy) and radii."""
    known = _CIRCLES.get((id(config), yaw))
    if known is None or known[0] is not config:
        local = np.array([c.x + 1j * c.y for c in config.robot_circles], dtype=np.complex128)
        radii = np.array([c.r for c in config.robot_circles], dtype=np.float64)
        offsets = local * np.exp(1j * yaw)
        radii.flags.writeable = offsets.flags.writeable = False
        # Asked several times per plan cycle, at the heading the robot keeps: read the (frozen)
        # config once per heading. The config is kept with its arrays, so its id cannot be
        # reused while it is cached.
        if len(_CIRCLES) >= 256:  # configs and headings made on the fly: keep it small
            _CIRCLES.clear()
        known = _CIRCLES[(id(config), yaw)] = (config, offsets, radii)
    return known[1], known[2]


_CIRCLES: dict[
    tuple[int, float], tuple[PlannerConfig, NDArray[np.complex128], NDArray[np.float64]]
] = {}


def circle_distance(
    robot_xy: NDArray[np.float64],
    yaw: float,
    obstacles: NDArray[np.float64],
    config: PlannerConfig,
) -> NDArray[np.float64]:
    """Eq. (1) between every robot circle and every obstacle circle: `(P, Q)` metres.

    `robot_xy` is the robot's map position, `obstacles` an `(Q, 3+)` array of x, y, r.
    """
    offsets, radii = robot_circle_offsets(config, yaw)
    centres = complex(robot_xy[0], robot_xy[1]) + offsets
    obs = as_circles(obstacles)
    obs_c = obs[:, 0] + 1j * obs[:, 1]
    return np.abs(centres[:, None] - obs_c[None, :]) - radii[:, None] - obs[None, :, 2]


def min_clearance(
    robot_xy: NDArray[np.float64], yaw: float, obstacles: NDArray[np.float64], config: PlannerConfig
) -> float:
    """Smallest eq. (1) distance from the robot to any obstacle (inf without obstacles)."""
    if len(obstacles) == 0:
        return float("inf")
    return float(circle_distance(robot_xy, yaw, obstacles, config).min())


def body_reach(config: PlannerConfig) -> float:
    """The footprint's reach from the robot's centre (m)."""
    return max(float(np.hypot(c.x, c.y) + c.r) for c in config.robot_circles)


def min_gap(
    walks: NDArray[np.float64],
    times: NDArray[np.float64] | None,
    obstacles: NDArray[np.float64],
    config: PlannerConfig,
    yaw: float,
) -> NDArray[np.float64]:
    """Smallest eq. (1) distance of each walk `(K, S, 2)` to the obstacles (moved to `times`)."""
    if len(obstacles) == 0:
        return np.full(len(walks), np.inf)
    offsets, radii = robot_circle_offsets(config, yaw)
    centres = (walks[..., 0] + 1j * walks[..., 1])[:, :, None] + offsets[None, None, :]
    obs = obstacles[:, 0] + 1j * obstacles[:, 1]
    if times is not None:
        obs = obs[None, :] + (obstacles[:, 3] + 1j * obstacles[:, 4])[None, :] * times[:, None]
        diff = centres[:, :, :, None] - obs[None, :, None, :]
    else:
        diff = centres[:, :, :, None] - obs[None, None, None, :]
    d = np.abs(diff) - radii[None, None, :, None] - obstacles[None, None, None, :, 2]
    return np.asarray(d.min(axis=(1, 2, 3)))
