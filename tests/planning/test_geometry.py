"""Eq. (1)'s circle geometry for envelopes the shipped robot does not have (off-axis circles)."""

from __future__ import annotations

import numpy as np
import pytest

from octonav.config import load_robot
from planning.config import RobotCircle
from planning.geometry import as_circles, circle_distance, min_clearance

CFG = load_robot().planner


def test_off_axis_envelope_circle_is_rotated_with_the_yaw() -> None:
    # One circle 0.2 m to the robot's left (base_link y), r = 0.3. Facing +y (yaw 90°) its
    # left is map -x, so the centre sits at (-0.2, 0): 1.0 m from an obstacle at (0.8, 0).
    cfg = CFG.model_copy(update={"robot_circles": [RobotCircle(x=0.0, y=0.2, r=0.3)]})
    obstacle = np.array([[0.8, 0.0, 0.1]])
    d = circle_distance(np.zeros(2), np.pi / 2, obstacle, cfg)
    assert d.shape == (1, 1) and d[0, 0] == pytest.approx(1.0 - 0.3 - 0.1)
    # Facing +x the same circle is at (0, 0.2): hypot(0.8, 0.2) from the obstacle.
    assert min_clearance(np.zeros(2), 0.0, obstacle, cfg) == pytest.approx(np.hypot(0.8, 0.2) - 0.4)


def test_as_circles_shapes() -> None:
    assert as_circles(np.zeros(0)).shape == (0, 3)
    assert as_circles([]).shape == (0, 3)
    assert as_circles([1.0, 2.0, 0.3]).shape == (1, 3)
    moving = as_circles(np.ones((2, 5), dtype=np.float32))
    assert moving.shape == (2, 5) and moving.dtype == np.float64
    assert min_clearance(np.zeros(2), 0.0, as_circles([]), CFG) == np.inf
