"""The vectorised RANSAC ground plane: outliers, slopes, walls, no ground."""

from __future__ import annotations

import numpy as np
import pytest

from perception import GroundConfig
from perception.ground import fit_ground_plane

RNG_SEED = 7


def _scene(ground_fraction: float, *, slope_deg: float = 0.0, n: int = 4000) -> np.ndarray:
    # Ground cells (z on a slope along x, 1 cm noise) mixed with clutter 0.2-2 m above it.
    rng = np.random.default_rng(RNG_SEED)
    n_ground = int(n * ground_fraction)
    xy = rng.uniform(-10, 10, (n, 2))
    z = np.tan(np.radians(slope_deg)) * xy[:, 0] + rng.normal(0, 0.01, n)
    z[n_ground:] += rng.uniform(0.2, 2.0, n - n_ground)
    return np.column_stack([xy, z])


@pytest.mark.parametrize("fraction", [0.2, 0.4, 0.6])
def test_plane_found_with_little_ground(fraction: float) -> None:
    plane = fit_ground_plane(_scene(fraction), GroundConfig(distance_threshold_m=0.05))
    assert plane is not None
    assert plane.tilt_deg < 0.5 and abs(plane.offset) < 0.01


def test_twenty_degree_slope() -> None:
    config = GroundConfig(distance_threshold_m=0.05, max_tilt_deg=25.0)
    plane = fit_ground_plane(_scene(0.4, slope_deg=20.0), config)
    assert plane is not None and plane.tilt_deg == pytest.approx(20.0, abs=0.5)


def test_slope_beyond_the_tilt_limit_is_not_ground() -> None:
    config = GroundConfig(distance_threshold_m=0.05, max_tilt_deg=10.0, expected_height_m=None)
    assert fit_ground_plane(_scene(1.0, slope_deg=30.0), config) is None


def test_a_wall_larger_than_the_ground_is_not_chosen() -> None:
    rng = np.random.default_rng(RNG_SEED)
    ground = np.column_stack([rng.uniform(0, 6, (900, 2)), rng.normal(0, 0.01, 900)])
    wall = np.column_stack(
        [
            np.full(2100, 6.0) + rng.normal(0, 0.01, 2100),
            rng.uniform(0, 6, 2100),
            rng.uniform(0, 4, 2100),
        ]
    )
    plane = fit_ground_plane(np.vstack([wall, ground]), GroundConfig(distance_threshold_m=0.05))
    assert plane is not None and plane.tilt_deg < 1.0
    assert plane.inlier_fraction == pytest.approx(0.3, abs=0.02)


def test_expected_height_rejects_a_table_top() -> None:
    rng = np.random.default_rng(RNG_SEED)
    table = np.column_stack([rng.uniform(0, 2, (3000, 2)), rng.normal(0.75, 0.005, 3000)])
    floor = np.column_stack([rng.uniform(-5, 5, (1000, 2)), rng.normal(0.0, 0.005, 1000)])
    config = GroundConfig(distance_threshold_m=0.03, expected_height_m=0.0, height_tolerance_m=0.3)
    plane = fit_ground_plane(np.vstack([table, floor]), config)
    assert plane is not None and abs(plane.offset) < 0.01


def test_too_few_or_scattered_points_give_none() -> None:
    config = GroundConfig()
    assert fit_ground_plane(np.zeros((2, 3)), config) is None
    rng = np.random.default_rng(RNG_SEED)
    cloud = rng.uniform(-5, 5, (3000, 3))
    cloud[:, 2] += 3.0  # nothing near the expected ground height
    assert fit_ground_plane(cloud, config) is None
