"""The vectorised RANSAC ground plane: outliers, slopes, walls, no ground."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from octonav.config import load_sensor
from perception import GroundConfig
from perception.ground import fit_ground_plane, hypotheses_needed, search_ground

RNG_SEED = 7


def _scene(ground_fraction: float, *, slope_deg: float = 0.0, n: int = 4000) -> np.ndarray:
    # Ground cells (z on a slope along x, 1 cm noise) mixed with clutter 0.2-2 m above it.
    rng = np.random.default_rng(RNG_SEED)
    n_ground = int(n * ground_fraction)
    xy = rng.uniform(-10, 10, (n, 2))
    z = np.tan(np.radians(slope_deg)) * xy[:, 0] + rng.normal(0, 0.01, n)
    z[n_ground:] += rng.uniform(0.2, 2.0, n - n_ground)
    return np.column_stack([xy, z])


def _seeded_scene(ground_fraction: float, seed: int, n: int = 4000) -> np.ndarray:
    # As _scene, a new scene per seed: level ground (1 cm noise) and clutter 0.2-2 m above.
    rng = np.random.default_rng(seed)
    n_ground = int(n * ground_fraction)
    xy = rng.uniform(-10, 10, (n, 2))
    z = rng.normal(0, 0.01, n)
    z[n_ground:] += rng.uniform(0.2, 2.0, n - n_ground)
    return np.column_stack([xy, z])


def _outcomes(fraction: float, seeds: int, config: GroundConfig) -> dict[str, int]:
    # right: within 1° and 3 cm of the true ground; wrong: any other plane; none: no plane.
    counts = {"right": 0, "wrong": 0, "none": 0}
    for seed in range(seeds):
        plane = fit_ground_plane(
            _seeded_scene(fraction, seed), config.model_copy(update={"seed": seed})
        )
        if plane is None:
            counts["none"] += 1
        elif plane.tilt_deg < 1.0 and abs(plane.height_m) < 0.03:
            counts["right"] += 1
        else:
            counts["wrong"] += 1
    return counts


@pytest.mark.parametrize("preset", ["vlp16", "kinect-v1"])
def test_little_ground_seed_sweep(preset: str) -> None:
    # 20 % ground cells: the case (a fixed 64 planes accepted a wrong one in 35 of 200
    # seeds). The adaptive count needs ~860 triples for 99.9 % confidence; the long sweep
    # (1000 seeds per preset) is benchmarks/ground_ransac.py.
    config = load_sensor(preset).ground
    counts = _outcomes(0.2, 100, config)
    assert counts["wrong"] == 0 and counts["right"] >= 99, counts
    # The same sweep with the count fixed at the first batch fails often: the sweep can see it.
    fixed = _outcomes(0.2, 100, config.model_copy(update={"max_hypotheses": config.hypotheses}))
    assert fixed["right"] <= 90, fixed


@pytest.mark.parametrize("fraction", [0.4, 0.6])
def test_more_ground_is_found_with_few_hypotheses(fraction: float) -> None:
    config = GroundConfig(distance_threshold_m=0.05)
    assert _outcomes(fraction, 50, config) == {"right": 50, "wrong": 0, "none": 0}
    search = search_ground(_seeded_scene(fraction, 0), config)
    # log(0.001) / log(1 - w³): 105 triples at w = 0.4, 31 at 0.6 (one or two batches of 64).
    assert search.hypotheses <= 2 * config.hypotheses


def _triples_bound(share: float, confidence: float) -> float:
    return np.log(1.0 - confidence) / np.log(1.0 - share**3)


@given(share=st.floats(0.02, 0.99), confidence=st.floats(0.5, 0.9999))
def test_hypotheses_needed_is_the_confidence_formula(share: float, confidence: float) -> None:
    n = hypotheses_needed(share, confidence, cap=10**9)
    # The least count whose miss probability (1 - w³)^n is at most 1 - p.
    assert (1.0 - share**3) ** n <= (1.0 - confidence) * (1 + 1e-9)
    assert n == 1 or (1.0 - share**3) ** (n - 1) > (1.0 - confidence) * (1 - 1e-9)
    assert hypotheses_needed(share, confidence, cap=50) == min(n, 50)


def test_hypotheses_needed_known_values() -> None:
    assert hypotheses_needed(0.2, 0.999, 10_000) == int(np.ceil(_triples_bound(0.2, 0.999)))
    assert hypotheses_needed(0.2, 0.999, 10_000) == 861
    assert hypotheses_needed(0.5, 0.999, 10_000) == 52
    assert hypotheses_needed(0.0, 0.999, 2048) == 2048 and hypotheses_needed(1.0, 0.999, 64) == 1


def test_a_floor_outside_the_mount_limits_is_not_the_ground() -> None:
    config = GroundConfig(distance_threshold_m=0.05)  # ground within 5° and 0.15 m
    low = _scene(0.6) - [0.0, 0.0, 0.3]  # the floor 0.3 m below the mount's
    search = search_ground(low, config)
    assert search.plane is None and search.rejected is not None
    assert "0.30 m below" in search.message and "octonav calibrate" in search.message
    tilted = _scene(0.6, slope_deg=9.0)
    search = search_ground(tilted, config)
    assert search.plane is None and "tilted 9.0°" in search.message
    # Within the limits it is the ground (4° and 0.1 m).
    near = _scene(0.6, slope_deg=4.0) + [0.0, 0.0, 0.1]
    plane = fit_ground_plane(near, config)
    assert plane is not None and plane.tilt_deg == pytest.approx(4.0, abs=0.3)
    assert plane.height_m == pytest.approx(0.1, abs=0.02)


def test_level_floor_beside_a_larger_ramp_is_the_ground() -> None:
    # 40 % of the cells a 12° ramp (x > 0), 25 % level floor (x < 0): the largest plane is
    # the ramp, outside the limits; the level floor it does not explain is the ground.
    rng = np.random.default_rng(RNG_SEED)
    ramp_xy = np.column_stack([rng.uniform(0, 8, 1600), rng.uniform(-8, 8, 1600)])
    ramp = np.column_stack([ramp_xy, np.tan(np.radians(12.0)) * ramp_xy[:, 0]])
    floor = np.column_stack([rng.uniform(-5, 0, (1000, 2)), rng.normal(0, 0.01, 1000)])
    clutter = np.column_stack([rng.uniform(-8, 8, (1400, 2)), rng.uniform(0.3, 2.0, 1400)])
    search = search_ground(np.vstack([ramp, floor, clutter]), GroundConfig())
    assert search.rejected is not None and search.rejected.tilt_deg == pytest.approx(12, abs=1)
    assert search.plane is not None and search.plane.tilt_deg < 1.0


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
