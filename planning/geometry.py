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
    local = np.array([c.x + 1j * c.y for c in config.robot_circles], dtype=np.complex128)
    radii = np.array([c.r for c in config.robot_circles], dtype=np.float64)
    return local * np.exp(1j * yaw), radii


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
