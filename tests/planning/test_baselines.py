"""Baselines VFH+, potential field and follow-the-gap: the same interface, capability and guard."""

from __future__ import annotations

import numpy as np
import pytest

from octonav.config import load_robot
from planning import REACHED, WALKING, min_clearance, walking_capability
from planning.angles import heading_to_paper_deg
from planning.baselines import BASELINES, PotentialField, VfhPlus
from planning.baselines.base import blocked_directions
from planning.baselines.vfh import free_valleys

CONFIG = load_robot().planner
YAW = np.pi / 2
START = np.array([0.0, 0.0])
TARGET = np.array([0.0, 6.0])


def walk(nav: object, obstacles: np.ndarray, cycles: int = 60) -> tuple[str, np.ndarray, float]:
    """Step a navigator with fixed obstacles until it stops: status, path, min clearance."""
    p = START.copy()
    path = [p]
    clearance = np.inf
    for _ in range(cycles):
        plan = nav.step(p, YAW, obstacles)  # type: ignore[attr-defined]
        if plan.status != WALKING:
            return plan.status, np.array(path), clearance
        for q in plan.steps:
            clearance = min(clearance, min_clearance(q, YAW, obstacles, CONFIG))
        if len(plan.steps):
            p = plan.steps[-1]
            path.extend(plan.steps)
    return "unfinished", np.array(path), clearance


@pytest.mark.parametrize("name", sorted(BASELINES))
def test_open_field_walks_straight_at_the_walking_capability(name: str) -> None:
    nav = BASELINES[name](CONFIG, TARGET, max_cycles=50)
    plan = nav.step(START, YAW, np.zeros((0, 3)))
    assert plan.status == WALKING and len(plan.steps) == CONFIG.n_t
    # Forward (paper 90°) is 0.75 m per plan cycle.
    assert np.allclose(plan.steps[-1], [0.0, 0.75])
    status, path, _ = walk(BASELINES[name](CONFIG, TARGET, max_cycles=50), np.zeros((0, 3)))
    assert status == REACHED
    assert np.hypot(*(path[-1] - TARGET)) <= CONFIG.target_tolerance_m


@pytest.mark.parametrize("name", sorted(BASELINES))
def test_one_pillar_on_the_line_is_passed_without_breaking_d_min(name: str) -> None:
    pillar = np.array([[0.05, 3.0, 0.3]])
    status, path, clearance = walk(BASELINES[name](CONFIG, TARGET, max_cycles=60), pillar)
    assert status == REACHED
    assert clearance > CONFIG.d_min
    assert np.abs(path[:, 0]).max() > 0.5  # it went around


def test_sideways_steps_are_shorter() -> None:
    # A wall straight ahead: the chosen direction is sideways, walked at |w(θ)| < 0.75 m.
    wall = np.array([[x, 1.2, 0.2] for x in np.arange(-3.0, 0.4, 0.3)])
    nav = VfhPlus(CONFIG, np.array([0.0, 5.0]))
    plan = nav.step(START, YAW, wall)
    step = np.diff(np.vstack([START, plan.steps]), axis=0)
    heading = np.arctan2(step[0, 1], step[0, 0])
    expected = walking_capability(heading_to_paper_deg(heading, YAW), CONFIG) / CONFIG.n_t
    assert np.hypot(*step[0]) <= expected + 1e-9
    assert np.hypot(*step[0]) < 0.75 / CONFIG.n_t


def test_potential_field_is_trapped_by_a_dead_end() -> None:
    # A U opening toward the robot with the target behind it: the field's local minimum.
    u = [(x, 3.0) for x in np.arange(-1.2, 1.25, 0.2)]
    u += [(s * 1.2, y) for s in (-1, 1) for y in np.arange(1.6, 3.0, 0.2)]
    obstacles = np.array([[x, y, 0.15] for x, y in u])
    status, _, clearance = walk(PotentialField(CONFIG, np.array([0.0, 5.0])), obstacles, 80)
    assert status == "circling"
    assert clearance > CONFIG.d_min  # trapped, but the guard kept it off the walls


def test_the_guard_stops_before_d_min() -> None:
    # Heading straight at a pillar with the guard: the cycle ends before coming within d_min.
    nav = PotentialField(CONFIG, TARGET, k_rep=0.0)  # no repulsion: walks straight at it
    pillar = np.array([[0.0, 1.5, 0.2]])
    plan = nav.step(START, YAW, pillar)
    assert 0 < len(plan.steps) < CONFIG.n_t
    assert all(min_clearance(q, YAW, pillar, CONFIG) > CONFIG.d_min for q in plan.steps)
    unguarded = PotentialField(CONFIG, TARGET, k_rep=0.0, guard=False).step(START, YAW, pillar)
    assert min(min_clearance(q, YAW, pillar, CONFIG) for q in unguarded.steps) < 0.0


@pytest.mark.parametrize("name", sorted(BASELINES))
def test_moving_obstacles_are_predicted(name: str) -> None:
    # A pillar 1.5 m to the right walks into the robot's straight path at 0.3 m/s: at the end of
    # the 3.75 s cycle it is at x = 0.375 m, where the straight walk (y = 0.75 m) would hit it.
    # The truth is the pillar's own trajectory, x(t) = x0 + v t, computed here.
    moving = np.array([[1.5, 0.5, 0.2, -0.3, 0.0]])
    dt = CONFIG.cycle_s / CONFIG.n_t

    def clearances(steps: np.ndarray) -> np.ndarray:
        """Eq. (1) from each time-step's position to where the pillar really is then."""
        at = [moving[:, :3] + [*(moving[0, 3:5] * dt * (k + 1)), 0.0] for k in range(len(steps))]
        return np.array([min_clearance(q, YAW, o, CONFIG) for q, o in zip(steps, at, strict=True)])

    predicted = BASELINES[name](CONFIG, TARGET).step(START, YAW, moving)
    assert predicted.status == WALKING and len(predicted.steps) > 0
    assert clearances(predicted.steps).min() > CONFIG.d_min  # never within d_min of the pillar
    # Without its velocity the same pillar looks static and off the path: the robot walks the
    # full straight cycle and runs into it. So the first assertion needs the prediction.
    static = BASELINES[name](CONFIG, TARGET).step(START, YAW, moving[:, :3])
    assert len(static.steps) == CONFIG.n_t and np.allclose(static.steps[-1], [0.0, 0.75])
    assert clearances(static.steps).min() < 0.0


def test_blocked_directions_follow_the_two_circle_envelope() -> None:
    # An obstacle 1.2 m to the robot's left: the body's long axis (x) is forward, so walking
    # forward past it needs the half-width (0.45 m) only; walking left hits it.
    obstacle = np.array([[-1.2, 0.0, 0.2]])
    dirs = np.array([YAW, YAW + np.pi / 2])  # forward, left
    w = blocked_directions(START, YAW, obstacle, dirs, CONFIG, margin_m=0.2, view_m=3.0)
    assert w[0, 0] == 0.0 and w[0, 1] > 0.0


def test_free_valleys_wrap_around() -> None:
    blocked = np.array([False, True, True, False, False, True, False])
    assert sorted(free_valleys(blocked)) == [(3, 2), (6, 2)]
    assert free_valleys(np.zeros(4, dtype=bool)) == [(0, 4)]
    assert free_valleys(np.ones(4, dtype=bool)) == []
