"""Worlds for the planner evaluation: random fields of varied density, corridors, dead ends."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from octonav.config import RobotConfig
from octonav.sim.random_worlds import random_field
from octonav.sim.scenario import Cylinder, Scenario, Wall

DENSITIES = {"sparse": (3, 8), "medium": (8, 15), "dense": (15, 25)}  # circles per 4 m × 6–12 m


def field_world(rng: np.random.Generator, robot: RobotConfig, density: str, name: str) -> Scenario:
    """A random field of circles (octonav.sim.random_worlds) at one density."""
    return random_field(rng, robot, n_obstacles=DENSITIES[density], name=name)


def corridor_world(rng: np.random.Generator, robot: RobotConfig, name: str) -> Scenario:
    """A walled corridor 1.6–2.4 m wide with pillars against alternate walls to weave past.

    Each pillar leaves at least 1.25 m free: the robot's 0.9 m width plus 2·d_max and a margin.
    """
    width = float(rng.uniform(1.6, 2.4))
    length = float(rng.uniform(5.0, 9.0))
    y0 = 1.5  # corridor entrance (m ahead of the start)
    walls = [
        Wall(shape="wall", start=(-width / 2, y0), end=(-width / 2, y0 + length)),
        Wall(shape="wall", start=(width / 2, y0), end=(width / 2, y0 + length)),
    ]
    pillars = []
    n = int(rng.integers(1, 4))
    for k, y in enumerate(np.linspace(y0 + 1.0, y0 + length - 1.0, n)):
        r = float(rng.uniform(0.1, min(0.3, (width - 1.25) / 2.0)))
        side = -1.0 if k % 2 == 0 else 1.0
        x = side * (width / 2 - 0.05 - r)  # touching the wall's inner face (wall ±0.05 m)
        pillars.append(Cylinder(x=round(x, 3), y=round(float(y), 3), r=round(r, 3)))
    target_y = y0 + length + 1.5
    return Scenario(
        name=name,
        start=(0.0, 0.0),
        yaw_deg=90.0,
        target=(0.0, round(target_y, 3)),
        obstacles=[*walls, *pillars],
        max_cycles=int(4 * target_y / 0.3) + 20,
        description=f"corridor {width:.2f} m wide, {length:.2f} m long, {n} pillars",
    )


def dead_end_world(rng: np.random.Generator, robot: RobotConfig, name: str) -> Scenario:
    """A U-shaped cul-de-sac opening toward the robot, the target straight behind it.

    The potential-field trap: walking at the target leads into the U. Open space around it
    makes every such world solvable by walking around.
    """
    half = float(rng.uniform(0.9, 1.6))  # half the U's inner width (m)
    depth = float(rng.uniform(1.0, 2.5))
    back = float(rng.uniform(3.0, 4.5))  # y of the U's back wall
    offset = float(rng.uniform(-0.3, 0.3))  # U slightly off the start–target line
    walls = [
        Wall(shape="wall", start=(offset - half, back), end=(offset + half, back)),
        Wall(shape="wall", start=(offset - half, back - depth), end=(offset - half, back)),
        Wall(shape="wall", start=(offset + half, back - depth), end=(offset + half, back)),
    ]
    target_y = back + float(rng.uniform(1.5, 3.0))
    return Scenario(
        name=name,
        start=(0.0, 0.0),
        yaw_deg=90.0,
        target=(0.0, round(target_y, 3)),
        obstacles=walls,
        max_cycles=int(4 * target_y / 0.3) + 40,
        description=f"dead end {2 * half:.2f} m wide, {depth:.2f} m deep",
    )


KINDS: dict[str, Callable[[np.random.Generator, RobotConfig, str], Scenario]] = {
    "sparse": lambda rng, robot, name: field_world(rng, robot, "sparse", name),
    "medium": lambda rng, robot, name: field_world(rng, robot, "medium", name),
    "dense": lambda rng, robot, name: field_world(rng, robot, "dense", name),
    "corridor": corridor_world,
    "dead_end": dead_end_world,
}


def make_worlds(
    n: int, *, seed: int, robot: RobotConfig, kinds: tuple[str, ...] = tuple(KINDS)
) -> list[tuple[str, Scenario]]:
    """`n` worlds cycling through `kinds`, reproducible from `seed`: (kind, scenario) pairs."""
    unknown = [k for k in kinds if k not in KINDS]
    if unknown:
        raise ValueError(f"unknown world kinds {unknown} (choose from {', '.join(KINDS)})")
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        kind = kinds[i % len(kinds)]
        out.append((kind, KINDS[kind](rng, robot, f"{kind}-{i:04d}")))
    return out
