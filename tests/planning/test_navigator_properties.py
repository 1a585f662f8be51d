"""Invariants of the navigator over random obstacle fields (hypothesis)."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from octonav.config import load_robot
from octonav.runs.closed_loop import run_closed_loop
from octonav.sim.random_worlds import random_field
from octonav.sim.scenario import Cylinder, Scenario, load_scenario
from planning import Navigator, choose_direction, min_clearance
from planning.route import RouteField

ROBOT = load_robot()
D_MIN = ROBOT.planner.d_min


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**32 - 1))
def test_walk_never_comes_closer_than_d_min(seed: int) -> None:
    scenario = random_field(np.random.default_rng(seed), ROBOT)
    result = run_closed_loop(scenario, ROBOT)
    # Sampled at every time-step of every cycle, against the true circles.
    assert result.min_clearance_m > D_MIN
    if result.reached:
        end = result.path[-1]
        assert np.hypot(*(end - np.array(scenario.target))) <= ROBOT.planner.target_tolerance_m


@settings(max_examples=20, deadline=None)
@given(
    radius=st.floats(0.2, 0.5),
    gap=st.floats(0.06, 0.3),
    count=st.integers(10, 18),
)
def test_boxed_in_robot_reports_blocked(radius: float, gap: float, count: int) -> None:
    # A closed ring of obstacles around the robot, `gap` beyond its envelope: no way out.
    body = 0.325 + 0.45
    s = np.sin(np.pi / count)
    r = max(radius, (body + gap) * s / (1 - s) + 0.01)  # neighbours overlap: the ring is closed
    ring_r = body + gap + r
    angles = np.linspace(0.0, 2 * np.pi, count, endpoint=False)
    obstacles = [
        Cylinder(x=float(ring_r * np.cos(a)), y=float(ring_r * np.sin(a)), r=float(r))
        for a in angles
    ]
    scenario = Scenario(name="boxed", target=(0.0, 6.0), obstacles=obstacles, max_cycles=30)
    start_clear = min_clearance(np.zeros(2), scenario.yaw, scenario.circles_at(0.0), ROBOT.planner)
    result = run_closed_loop(scenario, ROBOT)
    assert result.status == "blocked"
    assert result.min_clearance_m >= min(start_clear, D_MIN)  # it never moved closer
    assert not result.collided


def test_navigator_solves_random_worlds_and_beats_the_faithful_optimiser() -> None:
    rng = np.random.default_rng(20261213)
    faithful = ROBOT.model_copy(
        update={
            "planner": ROBOT.planner.model_copy(
                update={"navigator": ROBOT.planner.navigator.model_copy(update={"enabled": False})}
            )
        }
    )
    worlds = [random_field(rng, ROBOT) for _ in range(40)]
    nav = [run_closed_loop(w, ROBOT) for w in worlds]
    alone = [run_closed_loop(w, faithful) for w in worlds]
    nav_rate = np.mean([r.reached for r in nav])
    alone_rate = np.mean([r.reached for r in alone])
    assert nav_rate >= 0.9
    assert alone_rate < nav_rate
    assert min(r.min_clearance_m for r in nav) > D_MIN
    assert all(r.status in ("reached", "circling", "blocked", "max_cycles") for r in alone)


def test_target_inside_an_obstacle_is_blocked_with_a_reason() -> None:
    nav = Navigator(ROBOT.planner, np.array([0.0, 5.0]))
    plan = nav.step(np.zeros(2), np.pi / 2, np.array([[0.0, 5.0, 0.3]]))
    assert plan.status == "blocked"
    assert "target" in plan.reason


def test_start_inside_an_obstacle_is_blocked_with_a_reason() -> None:
    nav = Navigator(ROBOT.planner, np.array([0.0, 5.0]))
    plan = nav.step(np.zeros(2), np.pi / 2, np.array([[0.2, 0.1, 0.3]]))
    assert plan.status == "blocked"
    assert "already stands" in plan.reason


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), jitter=st.floats(0.0, 0.02))
def test_route_field_is_kept_while_the_map_hardly_changes(seed: int, jitter: float) -> None:
    rng = np.random.default_rng(seed)
    wall = np.array([[x, 3.0, 0.2] for x in np.arange(-2.0, 2.01, 0.3)])  # the line is blocked
    nav = Navigator(ROBOT.planner, np.array([0.0, 6.0]))
    field = nav._route_field(np.zeros(2), np.pi / 2, wall)  # the whole search at once
    assert isinstance(field, RouteField)
    # Perception noise (every circle within 2 cm, the order shuffled): the same field.
    noisy = wall + rng.uniform(-jitter, jitter, wall.shape) / np.sqrt(2.0)
    assert nav._route_field(np.zeros(2), np.pi / 2, noisy[rng.permutation(len(wall))]) is field
    # A circle 10 cm off, or one more circle: a new search.
    moved = wall.copy()
    moved[3, 0] += 0.1
    assert nav._route_field(np.zeros(2), np.pi / 2, moved) is not field
    again = Navigator(ROBOT.planner, np.array([0.0, 6.0]))
    first = again._route_field(np.zeros(2), np.pi / 2, wall)
    more = np.vstack([wall, [[5.0, 5.0, 0.2]]])
    assert first is not None and again._route_field(np.zeros(2), np.pi / 2, more) is not first


@settings(max_examples=6, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_a_search_spread_over_cycles_finds_the_same_route_while_the_robot_stands(seed: int) -> None:
    # A wall with a door off the straight line: the search takes several cycles of bounded
    # work; meanwhile the robot stands (the greedy optimiser could walk into a trap).
    rng = np.random.default_rng(seed)
    door = rng.choice([-1.0, 1.0]) * rng.uniform(2.0, 2.5)  # the way round is long
    wall = np.array([[x, 2.0, 0.1] for x in np.arange(-6.0, 6.01, 0.2) if abs(x - door) > 0.8])
    clutter = np.column_stack([rng.uniform(-3, 3, 6), rng.uniform(3.0, 6.0, 6), np.full(6, 0.15)])
    target = np.array([0.0, 4.0])
    obstacles = np.vstack([wall, clutter[np.hypot(*(clutter[:, :2] - target).T) > 1.2]])
    at_once = Navigator(ROBOT.planner, target, search_budget=np.inf)
    # A small budget of work per cycle: the search takes several cycles.
    spread = Navigator(ROBOT.planner, target, search_budget=300.0, first_search_budget=300.0)
    first = at_once.step(np.zeros(2), np.pi / 2, obstacles)
    holds = 0
    plan = spread.step(np.zeros(2), np.pi / 2, obstacles)
    while plan.reason == "searching for a route":
        assert len(plan.steps) == 0 and plan.status == "walking"
        holds += 1
        plan = spread.step(np.zeros(2), np.pi / 2, obstacles)
    assert holds >= 3
    assert plan.mode == first.mode == "route"
    assert spread.route is not None and at_once.route is not None
    np.testing.assert_array_equal(spread.route, at_once.route)
    np.testing.assert_array_equal(plan.steps, first.steps)


def test_a_pending_search_goes_on_between_cycles_and_the_next_decision_walks() -> None:
    # The same wall with a door off the line: the first decision does none of the search and
    # stands; the per-frame calls between cycles (each bounded) finish the search and read its
    # route from where the robot stands, so the next decision walks the route without
    # searching or reading it: one standing cycle, no decision that waits for the search.
    wall = np.array([[x, 2.0, 0.1] for x in np.arange(-6.0, 6.01, 0.2) if abs(x - 2.2) > 0.8])
    target = np.array([0.0, 4.0])
    at_once = Navigator(ROBOT.planner, target, search_budget=np.inf)
    first = at_once.step(np.zeros(2), np.pi / 2, wall)
    nav = Navigator(ROBOT.planner, target, search_budget=300.0)
    plan = nav.step(np.zeros(2), np.pi / 2, wall)
    assert plan.reason == "searching for a route" and len(plan.steps) == 0
    assert nav.searching and nav._search_spent == 0.0  # the decision left the search alone
    calls = 0
    while nav.advance_search():
        calls += 1
    assert calls >= 2 and not nav.searching and not nav.advance_search()  # nothing left
    ready = nav._ready
    assert ready is not None and ready[1] is not None  # read between cycles
    plan = nav.step(np.zeros(2), np.pi / 2, wall)
    assert plan.reason == "" and plan.mode == "route" and nav._search_spent == 0.0
    assert nav.route is not None and at_once.route is not None
    np.testing.assert_array_equal(nav.route, at_once.route)
    np.testing.assert_array_equal(plan.steps, first.steps)


def test_a_few_posts_on_the_line_walk_the_papers_optimiser_while_the_search_runs() -> None:
    # Experiment 1's four circles: the straight line is blocked, so a route search starts, but
    # only a few obstacles stand across the way: the first decision walks the paper's optimiser
    # (Table 2's first cycle) and leaves the search to the calls between cycles.
    scenario = load_scenario("experiment1")
    circles = scenario.circles_at(0.0)
    start, target = np.array(scenario.start), np.array(scenario.target)
    nav = Navigator(ROBOT.planner, target)
    plan = nav.step(start, scenario.yaw, circles)
    assert nav.searching and nav._search_spent == 0.0
    paper = choose_direction(start, scenario.yaw, target, circles, ROBOT.planner)
    assert plan.mode == "direct" and plan.reason == "" and len(plan.steps) == ROBOT.planner.n_t
    assert plan.decision is not None and plan.decision.paper_deg == paper.paper_deg
    while nav.advance_search():
        pass
    assert not nav.searching and nav._field is not None  # done between cycles
    second = nav.step(plan.steps[-1], scenario.yaw, circles)
    assert second.mode == "direct" and nav._search_spent == 0.0  # the detour is short
