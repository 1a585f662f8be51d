"""Gates of the route graph: exact free points and links, and no narrow door missed."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from octonav.config import load_robot
from planning.gates import blocked_discs, find_gates, free_links
from planning.geometry import robot_circle_offsets
from planning.navigator import ROUTE_SPARE_M
from planning.route import plan_route, route_field

CFG = load_robot().planner
CLEARANCE = CFG.d_min + ROUTE_SPARE_M


def _clearance_along(route: np.ndarray, obstacles: np.ndarray, yaw: float) -> float:
    """Smallest eq. (1) distance of the robot anywhere along a polyline (1 mm samples)."""
    offsets, radii = robot_circle_offsets(CFG, yaw)
    seg = np.hypot(*np.diff(route, axis=0).T)
    run = np.concatenate([[0.0], np.cumsum(seg)])
    at = np.linspace(0.0, run[-1], int(np.ceil(run[-1] / 0.001)) + 1)  # both ends too
    xy = np.column_stack([np.interp(at, run, route[:, 0]), np.interp(at, run, route[:, 1])])
    centres = (xy[:, 0] + 1j * xy[:, 1])[:, None] + offsets[None, :]
    obs = obstacles[:, 0] + 1j * obstacles[:, 1]
    d = np.abs(centres[:, :, None] - obs[None, None, :]) - radii[None, :, None] - obstacles[:, 2]
    return float(d.min())


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), yaw=st.floats(-3.2, 3.2))
def test_gates_and_their_links_are_exactly_free(seed: int, yaw: float) -> None:
    rng = np.random.default_rng(seed)
    obstacles = np.column_stack(
        [rng.uniform(-3, 3, 25), rng.uniform(-3, 3, 25), rng.uniform(0.05, 0.4, 25)]
    )
    offsets, radii = robot_circle_offsets(CFG, yaw)
    centres, reach = blocked_discs(obstacles, offsets, radii, CLEARANCE)
    gates = find_gates(centres, reach, 0.3)
    # A gate is outside every disc: the robot there keeps the clearance from every obstacle.
    for g in gates:
        d = np.abs(g + offsets[:, None] - (obstacles[:, 0] + 1j * obstacles[:, 1])[None, :])
        assert (d - radii[:, None] - obstacles[None, :, 2]).min() > CLEARANCE
    if len(gates) == 0:
        return
    # Links judged free keep the clearance all along (checked by sampling); the others don't.
    which = rng.integers(0, len(gates), 60)
    q = gates[which] + rng.uniform(-0.4, 0.4, 60) + 1j * rng.uniform(-0.4, 0.4, 60)
    ok = free_links(gates, which, q, centres, reach)
    for i in range(60):
        line = np.array([[gates[which[i]].real, gates[which[i]].imag], [q[i].real, q[i].imag]])
        sampled = _clearance_along(line, obstacles, yaw)  # 1 mm samples: ≤ 0.5 mm too high
        assert sampled > CLEARANCE if ok[i] else sampled < CLEARANCE + 5e-4


@settings(max_examples=25, deadline=None)
@given(door=st.floats(1.05, 1.4), x=st.floats(-1.0, 1.0), wall_y=st.floats(2.0, 4.0))
def test_a_door_the_fine_reference_passes_is_found(door: float, x: float, wall_y: float) -> None:
    # A wall of touching circles across the way with one door `door` m wide (free gap).
    r = 0.1
    left = np.arange(x - door / 2 - r, -8.0, -2 * r)
    right = np.arange(x + door / 2 + r, 8.0, 2 * r)
    wall = np.array([[c, wall_y, r] for c in np.concatenate([left, right])])
    start, goal = np.zeros(2), np.array([0.0, wall_y + 3.0])
    offsets, radii = robot_circle_offsets(CFG, np.pi / 2)
    # The shortest-path reference of `octonav eval planner`: one 5 cm grid, no coarse level.
    reference = plan_route(start, goal, wall, offsets, radii, clearance=CLEARANCE,
                           resolution=0.05, coarse=0.05, max_cells=800)  # fmt: skip
    nav = CFG.navigator
    field = route_field(start, goal, wall, offsets, radii, clearance=CLEARANCE,
                        resolution=nav.route_resolution_m, prefer=nav.route_margin_m)  # fmt: skip
    if reference is not None:
        assert field is not None
    if field is not None:
        route = field.route_from(start)
        assert route is not None
        # Through the door, not round the wall's 8 m ends.
        assert np.abs(route[:, 0]).max() < 3.0
        # The route's corners (cells, gates) keep the clearance; the pulled lines between
        # them are checked on the grid's cells (a third of a cell apart) and may dip below
        # d_min by centimetres, never into an obstacle. The walks along them keep d_min: they
        # are checked exactly (tests/octonav/test_hard_worlds.py, the walk properties).
        assert _clearance_along(route, wall, np.pi / 2) > 0.0
