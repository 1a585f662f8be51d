"""Edges of the §3 optimiser the experiments never reach: one candidate, a blocked cycle, a
target straight behind, an obstacle just inside the look-ahead's d_max (hand-computed)."""

from __future__ import annotations

import numpy as np
import pytest

from octonav.config import load_robot
from planning import choose_direction
from planning.direction import relevant_obstacles

CFG = load_robot().planner
YAW = np.pi / 2  # facing map +y, as in the paper's experiments


def test_a_single_candidate_is_chosen_and_reported() -> None:
    decision = choose_direction(
        np.zeros(2), YAW, np.array([0.0, 5.0]), np.zeros((0, 3)), CFG,
        grid_deg=np.array([90.0]), include_goal=False,
    )  # fmt: skip
    assert decision.status == "ok" and decision.index == 0
    assert decision.paper_deg == 90.0 and decision.heading == pytest.approx(YAW)


def test_blocked_reports_no_direction() -> None:
    # Enclosed by a ring of pillars touching the envelope: every candidate breaks d_min.
    ring = np.array([[np.cos(a), np.sin(a), 0.3] for a in np.linspace(0, 2 * np.pi, 24)])
    decision = choose_direction(np.zeros(2), YAW, np.array([0.0, 5.0]), ring, CFG)
    assert decision.status == "blocked" and decision.index == -1
    assert np.isnan(decision.heading) and np.isnan(decision.paper_deg)


@pytest.mark.parametrize("target", [[0.0, -4.0], [-4.0, 0.0], [0.0, 4.0], [3.0, 0.0]])
def test_the_target_direction_is_a_candidate_whatever_its_sign(target: list[float]) -> None:
    decision = choose_direction(np.zeros(2), YAW, np.array(target), np.zeros((0, 3)), CFG)
    assert decision.toward_goal.sum() == 1
    goal = np.arctan2(target[1], target[0])
    chosen = decision.headings[decision.toward_goal][0]
    assert np.cos(chosen - goal) == pytest.approx(1.0)


def test_obstacle_just_inside_d_max_of_the_last_step_is_scored() -> None:
    # Walking forward (paper 90°) a cycle reaches 0.75 m; the front circle's edge is then
    # 0.75 + 0.325 + 0.45 = 1.525 m ahead. An obstacle (r 0.2) whose surface is d_max - 1 cm
    # beyond that adds the graded penalty (d_max - d)/(d_max - d_min) = 0.01/0.15 on the last
    # time-step only: the forward score rises by exactly that (nothing else is that close).
    d = CFG.d_max - 0.01
    obstacle = np.array([[0.0, 1.525 + d + 0.2, 0.2]])
    goal = np.array([0.0, 8.0])
    kept = relevant_obstacles(np.zeros(2), obstacle, 0.75, CFG)
    assert len(kept) == 1
    grid = np.array([90.0])
    free = choose_direction(np.zeros(2), YAW, goal, np.zeros((0, 3)), CFG, grid_deg=grid,
                            include_goal=False)  # fmt: skip
    near = choose_direction(np.zeros(2), YAW, goal, obstacle, CFG, grid_deg=grid,
                            include_goal=False)  # fmt: skip
    expected = (CFG.d_max - d) / (CFG.d_max - CFG.d_min)
    assert near.scores[0] - free.scores[0] == pytest.approx(expected, abs=1e-9)
    assert near.min_distance_m[0] == pytest.approx(d)
    # One obstacle far beyond any reach is not relevant, and leaves the distances infinite.
    far = np.array([[0.0, 30.0, 0.2]])
    assert len(relevant_obstacles(np.zeros(2), far, 0.75, CFG)) == 0
    assert np.isinf(choose_direction(np.zeros(2), YAW, goal, far, CFG).min_distance_m).all()
