"""Ground stage against closed forms: the plane's height, the least-squares refinement, and the
terrain-following surface on a ramp beside a wall (independent of test_ground.py's RANSAC)."""

from __future__ import annotations

import numpy as np
import pytest

from perception import GroundConfig
from perception.config import GridConfig
from perception.grid import build_grid, cell_index
from perception.ground import (
    fit_ground_plane,
    grid_candidates,
    ground_height_map,
    plane_height,
    search_ground,
)
from perception.results import GroundPlane


def test_plane_height_is_the_plane_equation() -> None:
    # z = 0.5 + 0.1 x - 0.2 y, i.e. n ∝ (-0.1, 0.2, 1), offset = -n·(0, 0, 0.5).
    n = np.array([-0.1, 0.2, 1.0]) / np.linalg.norm([-0.1, 0.2, 1.0])
    plane = GroundPlane(n, -0.5 * n[2], 1.0)
    x, y = np.array([0.0, 3.0, -2.5, 7.0]), np.array([0.0, 1.0, 4.0, -3.3])
    assert np.allclose(plane_height(plane, x, y), 0.5 + 0.1 * x - 0.2 * y, atol=1e-12)


def test_refined_plane_is_the_total_least_squares_fit_of_its_inliers() -> None:
    rng = np.random.default_rng(3)
    xy = rng.uniform(-10, 10, (3000, 2))
    z = 0.05 * xy[:, 0] + rng.normal(0, 0.02, 3000)
    z[2000:] += rng.uniform(0.3, 2.0, 1000)  # clutter above a third of the cells
    points = np.column_stack([xy, z])
    config = GroundConfig(distance_threshold_m=0.06, refine_iterations=5, expected_height_m=None)
    plane = fit_ground_plane(points, config)
    assert plane is not None
    inliers = points[np.abs(points @ plane.normal + plane.offset) < config.distance_threshold_m]
    centre = inliers.mean(axis=0)
    normal = np.linalg.svd(inliers - centre)[2][2]
    normal *= np.sign(normal[2])
    assert np.degrees(np.arccos(min(1.0, normal @ plane.normal))) < 1e-3
    assert plane.offset == pytest.approx(-normal @ centre, abs=1e-6)
    assert plane.inlier_fraction == pytest.approx(len(inliers) / len(points))


def test_terrain_follows_a_ramp_but_not_a_wall() -> None:
    # Floor z = 0 for x < 2 m, then a 10° ramp; a 2 m wall block at y = -3 whose cells hold
    # points from 0.3 m up only (its far slice: the lowest point is not the floor).
    grid_cfg = GridConfig(resolution_m=0.25, x_range_m=(0.0, 6.0), y_range_m=(-4.0, 4.0))
    rng = np.random.default_rng(0)
    x, y = rng.uniform(0.0, 6.0, 40_000), rng.uniform(-2.5, 4.0, 40_000)
    z = np.where(x > 2.0, np.tan(np.radians(10.0)) * (x - 2.0), 0.0) + rng.normal(0, 0.005, x.size)
    wx, wy = rng.uniform(0.0, 1.5, 4000), rng.uniform(-3.5, -3.0, 4000)
    wz = rng.uniform(0.3, 2.0, 4000)
    xs, ys = np.concatenate([x, wx]), np.concatenate([y, wy])
    zs = np.concatenate([z, wz]).astype(np.float32)
    grid = build_grid(
        zs, cell_index(xs.astype(np.float32), ys.astype(np.float32), grid_cfg), grid_cfg
    )
    flat = GroundPlane(np.array([0.0, 0.0, 1.0]), 0.0, 1.0)
    config = GroundConfig(distance_threshold_m=0.05, local_window_m=1.0, max_slope_deg=15.0)
    surface = ground_height_map(grid, flat, config)
    cx, cy = grid.cell_centres()
    ramp = (cx > 3.5) & (cx < 5.5) & (cy > -2.0)
    expected = np.tan(np.radians(10.0)) * (cx[ramp] - 2.0)
    assert np.abs(surface[ramp] - expected).max() < 0.05  # follows the ramp within 5 cm
    wall = (cx < 1.5) & (cy < -3.0)
    assert np.abs(surface[wall]).max() < 0.05  # the wall's lowest points do not lift it
    # Without terrain following the same grid keeps the plane everywhere.
    plane_only = ground_height_map(grid, flat, config.model_copy(update={"local_window_m": 0.0}))
    assert np.allclose(plane_only, 0.0)


def test_ransac_hypothesis_through_three_floor_points_is_the_floor() -> None:
    # Noise-free: any three floor points span the floor exactly, so without refinement the best
    # hypothesis is z = 0.05 x + 0.1 (2.9°, inside the ground's 5°) to rounding. 10 % of the
    # cells are clutter 0.3-2 m above it, so 6 hypotheses hold an all-floor triple with
    # probability 1 - (1 - 0.9^3)^6 > 0.999.
    rng = np.random.default_rng(5)
    xy = rng.uniform(-8, 8, (2000, 2))
    z = 0.05 * xy[:, 0] + 0.1
    z[1800:] += rng.uniform(0.3, 2.0, 200)
    config = GroundConfig(
        distance_threshold_m=0.01, refine_iterations=0, expected_height_m=0.1,
        hypotheses=6, max_hypotheses=6,
    )  # fmt: skip
    plane = fit_ground_plane(np.column_stack([xy, z]), config)
    assert plane is not None
    expected = np.array([-0.05, 0.0, 1.0]) / np.hypot(0.05, 1.0)
    assert np.abs(plane.normal - expected).max() < 1e-9
    assert plane_height(plane, np.array([3.0]), np.array([-2.0]))[0] == pytest.approx(0.25)
    assert plane.inlier_fraction == pytest.approx(0.9)


def test_terrain_window_is_the_configured_width() -> None:
    # One point per 0.25 m cell on a flat floor, one cell 0.15 m lower (still ground-like: the
    # band is 0.05 + tan 15° · 0.5 m = 0.18 m). A 1 m window is 5 cells (odd, centred), so the
    # surface is the plain mean -0.15/25 m within 2 cells of the pit and exactly 0 beyond.
    cfg = GridConfig(resolution_m=0.25, x_range_m=(0.0, 5.0), y_range_m=(0.0, 5.0))
    ix, iy = np.meshgrid(np.arange(20), np.arange(20), indexing="ij")
    x = ((ix + 0.5) * 0.25).ravel().astype(np.float32)
    y = ((iy + 0.5) * 0.25).ravel().astype(np.float32)
    z = np.where((ix == 10) & (iy == 10), -0.15, 0.0).ravel().astype(np.float32)
    grid = build_grid(z, cell_index(x, y, cfg), cfg)
    config = GroundConfig(distance_threshold_m=0.05, local_window_m=1.0, max_slope_deg=15.0)
    flat = GroundPlane(np.array([0.0, 0.0, 1.0]), 0.0, 1.0)
    surface = ground_height_map(grid, flat, config)
    ring = np.maximum(np.abs(ix - 10), np.abs(iy - 10))  # Chebyshev distance to the pit (cells)
    assert np.allclose(surface[ring <= 2], -0.15 / 25, atol=1e-6)
    assert np.allclose(surface[ring > 2], 0.0, atol=1e-6)


def test_candidates_are_the_filled_cells_lowest_points() -> None:
    cfg = GridConfig(resolution_m=0.5, x_range_m=(0.0, 2.0), y_range_m=(0.0, 2.0))
    x = np.array([0.1, 0.2, 1.7], dtype=np.float32)
    y = np.array([0.1, 0.3, 1.2], dtype=np.float32)
    z = np.array([0.3, -0.1, 0.5], dtype=np.float32)
    found = grid_candidates(build_grid(z, cell_index(x, y, cfg), cfg))
    # Two of the 16 cells hold points: their centres and lowest z, no empty (NaN) cell.
    assert found.tolist() == [[0.25, 0.25, pytest.approx(-0.1)], [1.75, 1.25, pytest.approx(0.5)]]


def test_search_without_a_height_limit_and_with_too_few_cells() -> None:
    rng = np.random.default_rng(9)
    xy = rng.uniform(-5, 5, (500, 2))
    points = np.column_stack([xy, rng.normal(0.0, 0.005, 500)])
    # max_height_m None (any height) with a search tolerance set: still the floor.
    config = GroundConfig(distance_threshold_m=0.03, max_height_m=None)
    found = search_ground(points, config)
    assert found.plane is not None and found.plane.tilt_deg < 0.5 and found.hypotheses > 0
    nothing = search_ground(points[:2], config)
    assert nothing.plane is None and nothing.hypotheses == 0 and "fewer than 3" in nothing.message
