"""The §3 optimiser's pieces against hand-computed values and a naive reference."""

from __future__ import annotations

import numpy as np
import pytest

from octonav.config import load_robot
from planning import (
    base_link_to_paper_deg,
    choose_direction,
    circle_distance,
    paper_deg_to_base_link,
    paper_deg_to_heading,
    penalty,
    target_direction,
    walking_capability,
)

CFG = load_robot().planner


def test_eq1_distance_between_circles() -> None:
    # Robot at the origin facing +y: its circles sit at (0, ±0.325) with r = 0.45.
    d = circle_distance(np.zeros(2), np.pi / 2, np.array([[0.0, 2.0, 0.5]]), CFG)
    assert d[:, 0] == pytest.approx([2.0 - 0.325 - 0.45 - 0.5, 2.0 + 0.325 - 0.45 - 0.5])


def test_eq2_target_direction_is_a_unit_vector() -> None:
    u = target_direction(np.array([1.0, 1.0]), np.array([4.0, 5.0]))
    assert u == pytest.approx([0.6, 0.8])


def test_paper_convention_round_trip() -> None:
    assert np.degrees(paper_deg_to_base_link(90.0)) == pytest.approx(0.0)  # forward
    assert np.degrees(paper_deg_to_base_link(0.0)) == pytest.approx(-90.0)  # right
    assert base_link_to_paper_deg(np.radians(90.0)) == pytest.approx(180.0)  # left
    # With the paper's yaw of +90 deg the map frame is the paper's frame.
    assert paper_deg_to_heading(135.0, np.pi / 2) == pytest.approx(np.radians(135.0))


def test_walking_capability_matches_table2_fit() -> None:
    angles = np.array([90.0, 75.0, 60.0, 45.0, 0.0, 180.0, 270.0, 300.0])
    expected = 0.75 - 0.005 * np.abs(np.array([90, 75, 60, 45, 0, 180, 90, 60]) - 90.0)
    assert walking_capability(angles, CFG) == pytest.approx(expected)


def test_eq5_penalty_printed_and_graded() -> None:
    d = np.array([0.0, 0.05, 0.1, 0.15, 0.2, 0.3])
    graded = penalty(d, 0.05, 0.2, "graded")
    assert graded == pytest.approx([1.0, 1.0, 2 / 3, 1 / 3, 0.0, 0.0])
    printed = penalty(d, 0.05, 0.2, "printed")
    assert printed[:2] == pytest.approx([1.0, 1.0])
    # As printed, the tanh term is ~1 everywhere inside (d_min, d_max): a step at d_max.
    assert printed[2:4] == pytest.approx([1.0, 1.0], abs=2e-6)
    assert printed[4:] == pytest.approx([0.0, 0.0])


def test_free_space_walks_straight_at_the_target() -> None:
    target = np.array([1.0, 5.0])
    decision = choose_direction(np.zeros(2), np.pi / 2, target, np.zeros((0, 3)), CFG)
    assert decision.status == "ok"
    assert decision.toward_goal[decision.index]
    u = target_direction(np.zeros(2), target)
    assert decision.heading == pytest.approx(np.arctan2(u[1], u[0]))


def _naive_scores(position, yaw, goal, obstacles, cfg):  # type: ignore[no-untyped-def]
    """Eq. (6) by plain loops over candidates, time-steps, robot circles and obstacles."""
    u_t = target_direction(position, goal)
    theta_t = float(base_link_to_paper_deg(np.arctan2(u_t[1], u_t[0]) - yaw))
    scores = []
    for theta in [*cfg.candidates_deg, theta_t]:
        heading = yaw + np.radians(theta - 90.0)
        u = np.array([np.cos(heading), np.sin(heading)])
        w = float(walking_capability(np.array([theta]), cfg)[0])
        f = 1.0 / (1.0 + u @ u_t)
        for r in range(1, cfg.n_t + 1):
            p = position + u * w * r / cfg.n_t
            for c in cfg.robot_circles:
                centre = p + np.array([[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]]) @ [
                    c.x,
                    c.y,
                ]
                for ox, oy, orad in obstacles:
                    d = np.hypot(*(centre - [ox, oy])) - c.r - orad
                    f += float(np.clip((cfg.d_max - d) / (cfg.d_max - cfg.d_min), 0, 1))
        scores.append(f)
    return np.array(scores)


def test_vectorised_pass_equals_naive_loops() -> None:
    rng = np.random.default_rng(3)
    for _ in range(5):
        obstacles = np.column_stack(
            [rng.uniform(-1.5, 1.5, 6), rng.uniform(0.5, 2.5, 6), rng.uniform(0.1, 0.3, 6)]
        )
        position, yaw, goal = (
            np.array([0.1, -0.2]),
            np.pi / 2 + rng.uniform(-0.3, 0.3),
            np.array([0.5, 6.0]),
        )
        decision = choose_direction(position, yaw, goal, obstacles, CFG)
        assert decision.scores == pytest.approx(_naive_scores(position, yaw, goal, obstacles, CFG))


def test_moving_obstacle_is_predicted_over_the_look_ahead() -> None:
    # A static obstacle ahead-right is harmless; the same one crossing the path is not.
    position, yaw, goal = np.zeros(2), np.pi / 2, np.array([0.0, 6.0])
    static = np.array([[2.0, 1.8, 0.3, 0.0, 0.0]])
    moving = np.array([[2.0, 1.8, 0.3, -2.0 / CFG.cycle_s, 0.0]])  # 2 m toward the path per cycle
    assert choose_direction(position, yaw, goal, static, CFG).paper_deg == pytest.approx(90.0)
    decision = choose_direction(position, yaw, goal, moving, CFG)
    assert not decision.feasible[decision.toward_goal].any()
    assert decision.status == "ok"
    assert decision.paper_deg != pytest.approx(90.0)


def test_every_candidate_breaking_d_min_is_blocked() -> None:
    ring = np.array(
        [
            [np.cos(a) * 1.0, np.sin(a) * 1.0, 0.35]
            for a in np.linspace(0, 2 * np.pi, 16, endpoint=False)
        ]
    )
    decision = choose_direction(np.zeros(2), np.pi / 2, np.array([0.0, 5.0]), ring, CFG)
    assert decision.status == "blocked"
    assert not decision.feasible.any()
