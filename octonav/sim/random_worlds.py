"""Random worlds for tests, benchmarks and `octonav eval planner`: one generator for every kind.

Random kinds: circle fields of three densities, corridors with pillars, dead ends. Hard kinds:
doors 1.15–1.5 m wide in walls across the way, U-traps open toward the robot, slaloms of
baffles, dense walled-in clutter, clutter with crossing movers, and doors with movers along
the wall before them. Every world from `make_worlds` is checked solvable for the robot's
footprint at its fixed heading with d_min kept (against the static obstacles) and carries its
shortest such path as `reference_path`.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from octonav.config import RobotConfig
from octonav.sim.scenario import Cylinder, Scenario, Wall
from planning import min_clearance
from planning.geometry import robot_circle_offsets
from planning.navigator import ROUTE_SPARE_M
from planning.route import plan_route

DENSITIES = {"sparse": (3, 8), "medium": (8, 15), "dense": (15, 25)}  # circles per 4 m × 6–12 m
_REFERENCE_GRID_M = 0.05  # the shortest-path reference's grid
_TRIES = 50  # redraws of a hard world before giving up on a seed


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
    count = int(rng.integers(n_obstacles[0], n_obstacles[1] + 1))
    circles = _strew(rng, robot, count, (-width_m / 2, width_m / 2), (0.0, length), radius,
                     np.array([0.0, length]))  # fmt: skip
    return Scenario(
        name=name,
        start=(0.0, 0.0),
        yaw_deg=90.0,
        target=(0.0, round(length, 3)),
        obstacles=circles,
        max_cycles=int(4 * length / 0.3) + 20,
    )


_STREW_DRAWS_PER_CIRCLE = 2000  # far above what a box with room needs (tens)


def _strew(
    rng: np.random.Generator,
    robot: RobotConfig,
    count: int,
    xr: tuple[float, float],
    yr: tuple[float, float],
    radius: tuple[float, float],
    target: NDArray[np.float64],
    avoid_y: tuple[float, ...] = (),
) -> list[Cylinder]:
    """`count` circles in the box xr × yr, each farther than d_max from the robot at both ends
    (and, with `avoid_y`, more than 2 m from those lines: walls whose doors stay open).

    Fewer when the box has no such room: the draws are bounded, so a world whose walls leave
    no spot for clutter comes out with less of it instead of never coming out.
    """
    start, yaw = np.zeros(2), np.pi / 2
    circles: list[Cylinder] = []
    for _ in range(_STREW_DRAWS_PER_CIRCLE * count):
        if len(circles) == count:
            break
        x, y, r = rng.uniform(*xr), rng.uniform(*yr), rng.uniform(*radius)
        c = np.array([[x, y, r]])
        ends = min(min_clearance(start, yaw, c, robot.planner),
                   min_clearance(target, yaw, c, robot.planner))  # fmt: skip
        if ends > robot.planner.d_max and all(abs(y - a) > 2.0 + r for a in avoid_y):
            circles.append(Cylinder(x=round(float(x), 3), y=round(float(y), 3),
                                    r=round(float(r), 3)))  # fmt: skip
    return circles


def field_world(rng: np.random.Generator, robot: RobotConfig, density: str, name: str) -> Scenario:
    """A random field of circles at one density."""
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
    target_y = back + float(rng.uniform(1.5, 3.0))
    return Scenario(
        name=name,
        start=(0.0, 0.0),
        yaw_deg=90.0,
        target=(0.0, round(target_y, 3)),
        obstacles=_u_walls(offset, half, back, depth),
        max_cycles=int(4 * target_y / 0.3) + 40,
        description=f"dead end {2 * half:.2f} m wide, {depth:.2f} m deep",
    )


def _u_walls(x: float, half: float, back: float, depth: float) -> list[Wall]:
    """A U of three walls, its back at y = back, open toward −y."""
    return [
        Wall(shape="wall", start=(x - half, back), end=(x + half, back)),
        Wall(shape="wall", start=(x - half, back - depth), end=(x - half, back)),
        Wall(shape="wall", start=(x + half, back - depth), end=(x + half, back)),
    ]


def _protrusion(length: float, thickness: float = 0.1) -> float:
    """How far a wall's end circle reaches past the wall's end (see scenario._chain)."""
    n = max(1, int(np.ceil(length / max(thickness, 0.2))))
    pitch = length / n
    return float(np.hypot(pitch / 2.0, thickness / 2.0) - pitch / 2.0)


def _wall_with_door(y: float, door_x: float, door_w: float, half_span: float) -> list[Wall]:
    """A wall across the way at `y` from −half_span to +half_span, a door `door_w` wide (free
    gap between the walls' circles) centred at `door_x`."""
    left_len = door_x - door_w / 2 + half_span
    right_len = half_span - door_x - door_w / 2
    a = door_x - door_w / 2 - _protrusion(left_len)
    b = door_x + door_w / 2 + _protrusion(right_len)
    return [
        Wall(shape="wall", start=(-half_span, y), end=(round(a, 4), y)),
        Wall(shape="wall", start=(round(b, 4), y), end=(half_span, y)),
    ]


def door_world(rng: np.random.Generator, robot: RobotConfig, name: str) -> Scenario:
    """One or two walls 16 m wide across the way, each with a door 1.15–1.5 m wide; clutter."""
    n_walls = int(rng.integers(1, 3))
    ys = (
        np.sort(rng.uniform(2.5, 4.0, 1))
        if n_walls == 1
        else np.array([rng.uniform(2.5, 3.5), rng.uniform(6.0, 7.0)])
    )
    walls: list[Wall] = []
    doors = []
    for y in ys:
        w, x = float(rng.uniform(1.15, 1.5)), float(rng.uniform(-1.5, 1.5))
        walls += _wall_with_door(float(y), x, w, 8.0)
        doors.append(f"{w:.2f} m at x {x:+.2f}")
    target_y = float(ys[-1] + rng.uniform(2.0, 3.5))
    target = np.array([0.0, target_y])
    clutter = _strew(rng, robot, int(rng.integers(0, 5)), (-3.0, 3.0), (1.0, target_y), (0.1, 0.3),
                     target, avoid_y=tuple(float(y) for y in ys))  # fmt: skip
    return Scenario(
        name=name, start=(0.0, 0.0), yaw_deg=90.0, target=(0.0, round(target_y, 3)),
        obstacles=[*walls, *clutter], max_cycles=int(4 * target_y / 0.3) + 60,
        description=f"doors {', '.join(doors)}",
    )  # fmt: skip


def trap_world(rng: np.random.Generator, robot: RobotConfig, name: str) -> Scenario:
    """A deep U-trap open toward the robot (1.4–3 m wide, 1.5–3.5 m deep), target behind it."""
    half = float(rng.uniform(0.7, 1.5))
    depth = float(rng.uniform(1.5, 3.5))
    mouth = float(rng.uniform(1.3, 2.5))  # y of the open side
    offset = float(rng.uniform(-0.4, 0.4))
    back = mouth + depth
    target_y = back + float(rng.uniform(1.5, 3.0))
    target = np.array([0.0, target_y])
    clutter = _strew(rng, robot, int(rng.integers(0, 4)), (-4.0, 4.0), (0.5, target_y), (0.1, 0.3),
                     target)  # fmt: skip
    return Scenario(
        name=name, start=(0.0, 0.0), yaw_deg=90.0, target=(0.0, round(target_y, 3)),
        obstacles=[*_u_walls(offset, half, back, depth), *clutter],
        max_cycles=int(4 * target_y / 0.3) + 60,
        description=f"U-trap {2 * half:.2f} m wide, {depth:.2f} m deep",
    )  # fmt: skip


def slalom_world(rng: np.random.Generator, robot: RobotConfig, name: str) -> Scenario:
    """A corridor 3–4 m wide, closed behind, with 2–4 baffles from alternate walls.

    Each baffle leaves a gap of 1.15–1.6 m against the other wall."""
    width = float(rng.uniform(3.0, 4.0))
    n = int(rng.integers(2, 5))
    gaps_y = 1.8 + np.cumsum(rng.uniform(1.8, 2.6, n))
    end_y = float(gaps_y[-1] + 2.0)
    half = width / 2
    walls = [
        Wall(shape="wall", start=(-half, -1.2), end=(-half, end_y)),
        Wall(shape="wall", start=(half, -1.2), end=(half, end_y)),
        Wall(shape="wall", start=(-half, -1.2), end=(half, -1.2)),
    ]
    side = float(rng.choice([-1.0, 1.0]))
    for y in gaps_y:
        gap = float(rng.uniform(1.15, 1.6))
        # A baffle from one wall; the gap (free between circles) lies against the other wall,
        # whose circles reach 0.05 m + their protrusion inside.
        inner = half - 0.1
        door_x = side * (inner - gap / 2)
        walls += [w for w in _wall_with_door(float(y), door_x, gap, half)
                  if abs(w.start[0] + w.end[0]) / 2 < half - 0.2]  # fmt: skip
        side = -side
    target_y = end_y - 1.0
    return Scenario(
        name=name, start=(0.0, 0.0), yaw_deg=90.0, target=(0.0, round(target_y, 3)),
        obstacles=walls, max_cycles=int(6 * target_y / 0.3) + 60,
        description=f"slalom {width:.2f} m wide, {n} baffles",
    )  # fmt: skip


def clutter_world(rng: np.random.Generator, robot: RobotConfig, name: str) -> Scenario:
    """15–25 circles (r 0.1–0.3 m) in a corridor 5–6.5 m wide, closed behind: no way round."""
    width = float(rng.uniform(5.0, 6.5))
    length = float(rng.uniform(8.0, 12.0))
    half = width / 2
    walls = [
        Wall(shape="wall", start=(-half, -1.2), end=(-half, length + 1.0)),
        Wall(shape="wall", start=(half, -1.2), end=(half, length + 1.0)),
        Wall(shape="wall", start=(-half, -1.2), end=(half, -1.2)),
    ]
    target = np.array([0.0, length])
    count = int(rng.integers(15, 26))
    inside = (-half + 0.2, half - 0.2)
    circles = _strew(rng, robot, count, inside, (0.5, length), (0.1, 0.3), target)
    return Scenario(
        name=name, start=(0.0, 0.0), yaw_deg=90.0, target=(0.0, round(length, 3)),
        obstacles=[*walls, *circles], max_cycles=int(5 * length / 0.3) + 60,
        description=f"clutter: {count} circles in a corridor {width:.2f} m wide",
    )  # fmt: skip


def movers_world(rng: np.random.Generator, robot: RobotConfig, name: str) -> Scenario:
    """A dense field (15–25 circles) with one or two movers (0.05–0.2 m/s) crossing the way.

    Each mover crosses the start–target line at a random height, timed to meet a robot that
    walks straight at ~0.2 m/s there (within ±6 s), and starts ≥ 2 m to the side.
    """
    base = random_field(rng, robot, n_obstacles=DENSITIES["dense"], name=name)
    length = base.target[1]
    movers = []
    for _ in range(int(rng.integers(1, 3))):
        speed = float(rng.uniform(0.05, 0.2))
        y = float(rng.uniform(2.0, max(2.5, length - 2.0)))
        meet = y / 0.2 + float(rng.uniform(-6.0, 6.0))
        direction = float(rng.choice([-1.0, 1.0]))
        x0 = -direction * max(2.0, speed * meet)
        r = float(rng.uniform(0.2, 0.4))
        movers.append(Cylinder(x=round(x0, 3), y=round(y, 3), r=round(r, 3),
                               vx=round(direction * speed, 3), vy=0.0))  # fmt: skip
    return base.model_copy(update={
        "obstacles": [*base.obstacles, *movers],
        "description": f"dense field with {len(movers)} crossing movers",
    })  # fmt: skip


def door_movers_world(rng: np.random.Generator, robot: RobotConfig, name: str) -> Scenario:
    """A door world with one or two movers (0.05–0.2 m/s) walking along the wall before a door.

    A mover 0.9–1.4 m before the first wall goes along it from 2.5–4.5 m to the side: it comes
    up along the lane where the robot waits or sidesteps toward the door, faster than the
    robot's 0.08 m/s sidestep when above that speed.
    """
    base = door_world(rng, robot, name)
    wall_y = min(float(w.start[1]) for w in base.obstacles if isinstance(w, Wall))
    movers = []
    for _ in range(int(rng.integers(1, 3))):
        speed = float(rng.uniform(0.05, 0.2))
        direction = float(rng.choice([-1.0, 1.0]))
        y = wall_y - float(rng.uniform(0.9, 1.4))
        x0 = -direction * float(rng.uniform(2.5, 4.5))
        movers.append(Cylinder(x=round(x0, 3), y=round(y, 3), r=0.25,
                               vx=round(direction * speed, 3), vy=0.0))  # fmt: skip
    return base.model_copy(update={
        "obstacles": [*base.obstacles, *movers],
        "description": f"{base.description}; {len(movers)} movers along the wall",
    })  # fmt: skip


WorldMaker = Callable[[np.random.Generator, RobotConfig, str], Scenario]
KINDS: dict[str, WorldMaker] = {
    "sparse": lambda rng, robot, name: field_world(rng, robot, "sparse", name),
    "medium": lambda rng, robot, name: field_world(rng, robot, "medium", name),
    "dense": lambda rng, robot, name: field_world(rng, robot, "dense", name),
    "corridor": corridor_world,
    "dead_end": dead_end_world,
    "door": door_world,
    "trap": trap_world,
    "slalom": slalom_world,
    "clutter": clutter_world,
    "movers": movers_world,
    "door_movers": door_movers_world,
}
GROUPS: dict[str, tuple[str, ...]] = {
    "random": ("sparse", "medium", "dense", "corridor", "dead_end"),
    "hard": ("door", "trap", "slalom", "clutter", "movers", "door_movers"),
}
GROUPS["all"] = GROUPS["random"] + GROUPS["hard"]


def expand_kinds(names: tuple[str, ...]) -> tuple[str, ...]:
    """World kinds from names and group names (`random`, `hard`, `all`), in order."""
    out: list[str] = []
    for name in names:
        out += GROUPS.get(name, (name,))
    unknown = [k for k in out if k not in KINDS]
    if unknown:
        raise ValueError(
            f"unknown world kinds {unknown} (choose from {', '.join([*KINDS, *GROUPS])})"
        )
    return tuple(out)


def static_circles(scenario: Scenario) -> NDArray[np.float64]:
    """The scenario's obstacles that do not move, as `(M, 3)` circles."""
    circles = scenario.circles_at(0.0)
    return circles[np.hypot(circles[:, 3], circles[:, 4]) == 0.0, :3]


def shortest_path(scenario: Scenario, robot: RobotConfig) -> NDArray[np.float64] | None:
    """The shortest path for the robot's footprint at its heading, d_min kept from the static
    obstacles (with the navigator's 1 cm grid tolerance): Dijkstra on a 0.05 m grid,
    string-pulled; None when there is none."""
    offsets, radii = robot_circle_offsets(robot.planner, scenario.yaw)
    return plan_route(
        np.array(scenario.start, dtype=np.float64), np.array(scenario.target, dtype=np.float64),
        static_circles(scenario), offsets, radii, clearance=robot.planner.d_min + ROUTE_SPARE_M,
        resolution=_REFERENCE_GRID_M, coarse=_REFERENCE_GRID_M, max_cells=800,
    )  # fmt: skip


def path_length(path: NDArray[np.float64]) -> float:
    """Length of a polyline (m)."""
    return float(np.hypot(*np.diff(path, axis=0).T).sum()) if len(path) > 1 else 0.0


def make_worlds(
    n: int, *, seed: int, robot: RobotConfig, kinds: tuple[str, ...] = GROUPS["random"]
) -> list[tuple[str, Scenario]]:
    """`n` worlds cycling through `kinds` (or groups), reproducible from `seed`: (kind, scenario).

    Every world is checked solvable (a world without a path is drawn again) and carries the
    shortest path as `reference_path`.
    """
    kinds = expand_kinds(kinds)
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        kind = kinds[i % len(kinds)]
        for _ in range(_TRIES):
            scenario = KINDS[kind](rng, robot, f"{kind}-{i:04d}")
            path = shortest_path(scenario, robot)
            if path is not None:
                break
        else:
            raise ValueError(f"{kind}: no solvable world in {_TRIES} draws (seed {seed})")
        reference = [(round(float(x), 4), round(float(y), 4)) for x, y in path]
        out.append((kind, scenario.model_copy(update={"reference_path": reference})))
    return out
