"""Hard worlds (doors, U-traps, slaloms, clutter, movers): solvable, solved, or `blocked` fast."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from octonav.cli import app
from octonav.config import load_robot
from octonav.runs.closed_loop import run_closed_loop, truth_clearance
from octonav.sim.random_worlds import (
    GROUPS,
    expand_kinds,
    make_worlds,
    path_length,
    shortest_path,
    static_circles,
)
from octonav.sim.scenario import Cylinder, Scenario, Wall
from planning import min_clearance
from planning.geometry import circle_distance

ROBOT = load_robot()
D_MIN = ROBOT.planner.d_min
runner = CliRunner()


def _clearance_along(path: np.ndarray, circles: np.ndarray, yaw: float) -> float:
    """Eq. (1) clearance sampled every 1 cm along a polyline."""
    points = [
        a + u * (b - a)
        for a, b in zip(path[:-1], path[1:], strict=True)
        for u in np.linspace(0.0, 1.0, max(2, int(np.hypot(*(b - a)) / 0.01)))
    ]
    return min(float(circle_distance(p, yaw, circles, ROBOT.planner).min()) for p in points)


def test_every_hard_kind_is_solvable_and_carries_its_shortest_path() -> None:
    worlds = make_worlds(len(GROUPS["hard"]), seed=3, robot=ROBOT, kinds=("hard",))
    assert [k for k, _ in worlds] == list(GROUPS["hard"])
    for kind, s in worlds:
        ref = np.array(s.reference_path)
        assert np.allclose(ref[0], s.start) and np.allclose(ref[-1], s.target)
        # The reference keeps d_min from the static obstacles (to within its 5 cm grid).
        assert _clearance_along(ref, static_circles(s), s.yaw) > D_MIN - 0.05, kind
        # Nothing walks a shorter way than straight, and the reference is a real detour
        # where the kind forces one.
        assert path_length(ref) >= np.hypot(*np.subtract(s.target, s.start)) - 1e-9
    for kind in ("movers", "door_movers"):
        movers = next(s for k, s in worlds if k == kind)
        speeds = [np.hypot(o.vx, o.vy) for o in movers.obstacles if isinstance(o, Cylinder)]
        assert 1 <= sum(v > 0 for v in speeds) <= 2, kind
        assert all(0.05 <= v <= 0.2 for v in speeds if v > 0), kind
    # The door movers walk along the first wall, before it.
    doors = next(s for k, s in worlds if k == "door_movers")
    wall_y = min(w.start[1] for w in doors.obstacles if isinstance(w, Wall))
    lanes = [o.y for o in doors.obstacles if isinstance(o, Cylinder) and o.vx != 0.0]
    assert all(wall_y - 1.4 - 1e-9 <= y <= wall_y - 0.9 + 1e-9 for y in lanes)


def test_doors_are_as_wide_as_asked() -> None:
    worlds = make_worlds(5, seed=11, robot=ROBOT, kinds=("door",))
    for _, s in worlds:
        walls = [o for o in s.obstacles if isinstance(o, Wall)]
        for y in sorted({w.start[1] for w in walls}):
            row = np.vstack([w.circles_at(0.0) for w in walls if w.start[1] == y])
            # The free gap between the two walls' circles is the door.
            edges = sorted(zip(row[:, 0] - row[:, 2], row[:, 0] + row[:, 2], strict=True))
            gaps = [b[0] - a[1] for a, b in zip(edges[:-1], edges[1:], strict=True)]
            assert 1.15 - 1e-3 <= max(gaps) <= 1.5 + 1e-3


def test_kind_groups_expand_and_unknown_kinds_are_named() -> None:
    assert expand_kinds(("random", "door")) == (*GROUPS["random"], "door")
    try:
        expand_kinds(("maze",))
    except ValueError as exc:
        assert "maze" in str(exc) and "hard" in str(exc)
    else:
        raise AssertionError("an unknown kind was accepted")


def test_eval_planner_on_hard_worlds_reaches_all_with_short_paths(tmp_path: Path) -> None:
    report = tmp_path / "hard.json"
    result = runner.invoke(
        app,
        ["eval", "planner", "--random", "6", "--seed", "7", "--kinds", "hard",
         "--planners", "paper,ftg", "--json", str(report)],
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    data = json.loads(report.read_text())
    paper = data["planners"]["paper"]
    assert paper["success_rate"] == 1.0
    assert paper["collision_rate"] == 0.0 and paper["dmin_violation_rate"] == 0.0
    assert paper["min_static_clearance_m"] > D_MIN
    assert paper["shortest_ratio_median"] <= 1.15
    assert set(paper["decision_ms_by_mode"]) <= {"direct", "route"}
    assert "ftg" in data["planners"] and set(data["by_kind"]) == set(GROUPS["hard"])


def _room(door: float, door_x: float) -> Scenario:
    """The robot in a closed 4 m × 4 m room whose front wall has a door; the target outside."""
    half, front = 2.0, 2.5
    edge_l, edge_r = door_x - door / 2, door_x + door / 2
    walls = [
        Wall(shape="wall", start=(-half, -1.5), end=(half, -1.5)),
        Wall(shape="wall", start=(-half, -1.5), end=(-half, front)),
        Wall(shape="wall", start=(half, -1.5), end=(half, front)),
        # Circles of a wall reach ~1 cm past its end: the ends are set back by that much.
        Wall(shape="wall", start=(-half, front), end=(edge_l - 0.012, front)),
        Wall(shape="wall", start=(edge_r + 0.012, front), end=(half, front)),
    ]
    return Scenario(name="room", target=(0.0, 5.0), obstacles=walls, max_cycles=60)


@settings(max_examples=4, deadline=None)
@given(door=st.floats(1.15, 1.5), door_x=st.floats(-0.8, 0.8))
def test_a_door_wide_enough_is_found(door: float, door_x: float) -> None:
    scenario = _room(door, door_x)
    assert shortest_path(scenario, ROBOT) is not None
    result = run_closed_loop(scenario, ROBOT)
    assert result.status == "reached", result.reason
    assert result.min_clearance_m > D_MIN


@settings(max_examples=4, deadline=None)
@given(door=st.floats(0.4, 0.95), door_x=st.floats(-0.8, 0.8))
def test_a_door_too_narrow_is_blocked_at_once_with_the_reason(door: float, door_x: float) -> None:
    # The robot is 0.9 m wide and keeps d_min = 0.05 m on each side: 1.0 m is the least.
    scenario = _room(door, door_x)
    result = run_closed_loop(scenario, ROBOT)
    assert result.status == "blocked"
    assert len(result.plans) <= 3  # within a few cycles
    assert "no route" in result.reason and "footprint" in result.reason
    assert not result.collided


def test_a_crossing_mover_is_waited_for_or_dodged() -> None:
    # A mover crossing the straight way at 0.2 m/s, timed to meet a robot walking straight.
    mover = Cylinder(x=-3.0, y=3.0, r=0.35, vx=0.2, vy=0.0)
    scenario = Scenario(name="crossing", target=(0.0, 6.0), obstacles=[mover], max_cycles=60)
    straight = np.column_stack([np.zeros(61), np.linspace(0.0, 6.0, 61)])
    times = np.linspace(0.0, 6.0 / 0.2, 61)  # walked straight at 0.2 m/s
    assert truth_clearance(straight, times, scenario.yaw, scenario, ROBOT) < 0.0  # would hit
    result = run_closed_loop(scenario, ROBOT)
    assert result.status == "reached"
    assert result.min_clearance_m > D_MIN


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_vectorised_truth_clearance_equals_the_sample_loop(seed: int) -> None:
    rng = np.random.default_rng(seed)
    obstacles = [
        Cylinder(x=float(x), y=float(y), r=float(r), vx=float(vx), vy=float(vy))
        for x, y, r, vx, vy in zip(rng.uniform(-3, 3, 6), rng.uniform(0, 6, 6),
                                   rng.uniform(0.1, 0.4, 6), rng.uniform(-0.2, 0.2, 6),
                                   rng.uniform(-0.2, 0.2, 6), strict=True)
    ]  # fmt: skip
    obstacles.append(Wall(shape="wall", start=(-2.0, 4.0), end=(1.0, 4.5)))
    scenario = Scenario(name="w", target=(0.0, 6.0), obstacles=obstacles)
    positions = np.column_stack([rng.uniform(-1, 1, 30), rng.uniform(0, 6, 30)])
    times = np.sort(rng.uniform(0, 20, 30))
    yaw = float(rng.uniform(-3, 3))
    loop = min(
        min_clearance(p, yaw, scenario.circles_at(float(t)), ROBOT.planner)
        for p, t in zip(positions, times, strict=True)
    )
    assert np.isclose(truth_clearance(positions, times, yaw, scenario, ROBOT), loop)


def test_door_worlds_with_no_room_for_clutter_still_come_out() -> None:
    """Seed 5 once drew two walls that left no spot for clutter: `make_worlds` never returned."""
    from octonav.sim.random_worlds import _strew

    rng = np.random.default_rng(0)
    # Walls at y 2.5 and 6.0 keep clutter 2 m away: nothing in y 1–8 is left.
    none = _strew(rng, ROBOT, 3, (-3.0, 3.0), (1.0, 8.0), (0.1, 0.3), np.array([0.0, 8.0]),
                  avoid_y=(2.5, 6.0))  # fmt: skip
    assert none == []
    worlds = make_worlds(8, seed=5, robot=ROBOT, kinds=("hard",))
    assert len(worlds) == 8 and {k for k, _ in worlds} == set(GROUPS["hard"])


@pytest.mark.parametrize(
    ("wall_y", "door", "mover"),
    [
        # A door up and to the left; the mover comes from the left along the robot's lane.
        (4.07, (-1.92, -0.40), Cylinder(x=-4.16, y=2.87, r=0.25, vx=0.142, vy=0.0)),
        # A door ahead; the mover comes from the right, slower.
        (4.41, (-0.60, 0.80), Cylinder(x=3.10, y=3.21, r=0.25, vx=-0.117, vy=0.0)),
    ],
)
def test_a_mover_along_the_lane_before_a_door_never_corners_the_robot(
    wall_y: float, door: tuple[float, float], mover: Cylinder
) -> None:
    # Faster than the robot's 0.08 m/s sidestep: seen one cycle ahead only, it cornered the
    # robot against the wall (clearance -0.055 and -0.166 m with `mover_stand_cycles: 1`).
    walls = [
        Wall(shape="wall", start=(-5.0, wall_y), end=(door[0], wall_y), thickness=0.15),
        Wall(shape="wall", start=(door[1], wall_y), end=(5.0, wall_y), thickness=0.15),
    ]
    scenario = Scenario(name="lane-mover", target=(0.0, 8.0), obstacles=[*walls, mover],
                        max_cycles=80)  # fmt: skip
    result = run_closed_loop(scenario, ROBOT)
    assert result.status == "reached"
    assert not result.collided
    assert result.min_clearance_m > D_MIN
