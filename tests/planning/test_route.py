"""The route over the circle map: free space, shortest paths, sub-goals."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from octonav.config import load_robot
from planning.freespace import free_space
from planning.geometry import robot_circle_offsets
from planning.route import plan_route, point_along

CFG = load_robot().planner


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), clearance=st.floats(0.0, 0.3), yaw=st.floats(-3.2, 3.2))
def test_free_space_is_eq1_clearance_on_every_cell(seed: int, clearance: float, yaw: float) -> None:
    rng = np.random.default_rng(seed)
    obstacles = np.column_stack(
        [rng.uniform(-3, 3, 12), rng.uniform(-1, 6, 12), rng.uniform(0.05, 0.5, 12)]
    )
    offsets, radii = robot_circle_offsets(CFG, yaw)
    xs, ys = np.arange(-3.0, 3.0, 0.1), np.arange(-1.0, 6.0, 0.1)
    cells = xs[None, :] + 1j * ys[:, None]
    # The definition: every robot circle placed at a cell keeps more than `clearance` (eq. 1).
    expected = np.ones(cells.shape, dtype=bool)
    for offset, radius in zip(offsets, radii, strict=True):
        for ox, oy, r in obstacles:
            expected &= np.abs(cells + offset - complex(ox, oy)) - radius - r > clearance
    got = free_space(xs, ys, obstacles, offsets, radii, clearance)
    # Cells exactly on a disc's edge may differ by rounding; nothing else may.
    assert (got != expected).sum() <= 2


def test_route_goes_around_a_wall_of_circles_and_keeps_clearance() -> None:
    wall = np.array([[x, 3.0, 0.2] for x in np.arange(-2.0, 2.01, 0.3)])
    offsets, radii = robot_circle_offsets(CFG, np.pi / 2)
    route = plan_route(
        np.zeros(2), np.array([0.0, 6.0]), wall, offsets, radii, clearance=0.1, resolution=0.05
    )
    assert route is not None
    assert np.allclose(route[0], [0, 0]) and np.allclose(route[-1], [0, 6])
    assert np.abs(route[:, 0]).max() > 2.0  # it walks round the end of the wall
    centres = route[:, None, 0] + 1j * route[:, None, 1] + offsets[None, :]
    gaps = (
        np.abs(centres[:, :, None] - (wall[:, 0] + 1j * wall[:, 1])[None, None, :])
        - radii[None, :, None]
        - wall[:, 2]
    )
    assert gaps[1:-1].min() > 0.1 - 0.05  # within a grid cell of the clearance asked for


def test_no_route_out_of_a_closed_ring() -> None:
    ring = np.array(
        [
            [2.0 * np.cos(a), 2.0 * np.sin(a), 0.5]
            for a in np.linspace(0, 2 * np.pi, 24, endpoint=False)
        ]
    )
    offsets, radii = robot_circle_offsets(CFG, np.pi / 2)
    assert (
        plan_route(
            np.zeros(2), np.array([0.0, 6.0]), ring, offsets, radii, clearance=0.05, resolution=0.05
        )
        is None
    )


def test_point_along_a_polyline() -> None:
    line = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 2.0]])
    assert np.allclose(point_along(line, 0.5), [0.5, 0.0])
    assert np.allclose(point_along(line, 2.0), [1.0, 1.0])
    assert np.allclose(point_along(line, 9.0), [1.0, 2.0])
