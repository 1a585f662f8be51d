"""Random cluttered worlds between start and target, for tests, benchmarks and evaluation."""

from __future__ import annotations

import numpy as np

from octonav.config import RobotConfig
from octonav.sim.scenario import Cylinder, Scenario
from planning import min_clearance


def random_field(
    rng: np.random.Generator,
    robot: RobotConfig,
    *,
    n_obstacles: tuple[int, int] = (3, 12),
    radius: tuple[float, float] = (0.1, 0.4),
    width_m: float = 4.0,
    length_m: tuple[float, float] = (6.0, 12.0),
    name: str = "random",
) -> Scenario:
    """3–12 circles strewn over a 4 m wide field between start and target, open space around it.

    Obstacles that would touch the robot standing at the start or at the target (within
    d_max) are drawn again, so that both ends are free; the open space around the field means
    every world is solvable by walking around.
    """
    length = float(rng.uniform(*length_m))
    start = np.array([0.0, 0.0])
    target = np.array([0.0, length])
    yaw = np.pi / 2
    count = int(rng.integers(n_obstacles[0], n_obstacles[1] + 1))
    circles: list[Cylinder] = []
    while len(circles) < count:
        x = float(rng.uniform(-width_m / 2, width_m / 2))
        y = float(rng.uniform(0.0, length))
        r = float(rng.uniform(*radius))
        c = np.array([[x, y, r]])
        margin = robot.planner.d_max
        if (
            min(
                min_clearance(start, yaw, c, robot.planner),
                min_clearance(target, yaw, c, robot.planner),
            )
            <= margin
        ):
            continue
        circles.append(Cylinder(x=round(x, 3), y=round(y, 3), r=round(r, 3)))
    return Scenario(
        name=name,
        start=(0.0, 0.0),
        yaw_deg=90.0,
        target=(0.0, round(length, 3)),
        obstacles=circles,
        max_cycles=int(4 * length / 0.3) + 20,
    )
