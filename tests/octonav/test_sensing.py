"""Closed loop with simulated sensors: experiments 1 (Kinect), 3 (moving chair), 4 (VLP-16)."""

from __future__ import annotations

import numpy as np
import pytest

from octonav.config import load_robot
from octonav.runs.closed_loop import run_closed_loop
from octonav.sim.scenario import load_scenario
from octonav.sim.sensing import Sensing, SensingError, make_sensing
from octonav.sim.world import build_world

TABLE_1 = np.array([[0.463, 1.338, 0.268], [-1.027, 3.236, 0.198], [0.538, 4.769, 0.224],
                    [-1.012, 6.366, 0.202]])  # fmt: skip


def _walk(name: str, mode: str):  # noqa: ANN202
    scenario = load_scenario(name)
    robot = load_robot()
    return run_closed_loop(scenario, robot, sensing=make_sensing(scenario, mode, robot))


def test_experiment1_kinect_reaches_target_and_finds_table_1() -> None:
    result = _walk("experiment1", "kinect")
    assert result.reached and not result.collided
    report = result.perception
    assert report["matched"] == 4
    detected = np.array([[d["x"], d["y"], d["r"]] for d in report["detected"]])
    for x, y, r in TABLE_1:
        nearest = detected[np.argmin(np.hypot(detected[:, 0] - x, detected[:, 1] - y))]
        assert np.hypot(nearest[0] - x, nearest[1] - y) < 0.05 and abs(nearest[2] - r) < 0.05
    assert set(report) == {"detected", "truth", "matched", "centre_error_m", "radius_error_m"}


def test_experiment3_moving_chair_is_avoided() -> None:
    result = _walk("experiment3", "kinect")
    assert result.reached and not result.collided


def test_experiment4_weaves_through_rods_with_vlp16() -> None:
    result = _walk("experiment4", "vlp16")
    assert result.reached and not result.collided
    assert result.perception["matched"] == 3
    xs = result.path[:, 0]
    assert xs.max() > 0.3  # it goes round the rods on the line x = 0 instead of through them


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_experiment4_for_other_noise_seeds(seed: int) -> None:
    # A short sweep of the simulated range noise (the long one: benchmarks/seed_sweep.py).
    scenario = load_scenario("experiment4")
    robot = load_robot()
    sensing = make_sensing(scenario, "vlp16", robot, seed=seed)
    result = run_closed_loop(scenario, robot, sensing=sensing)
    assert result.reached and result.min_clearance_m > robot.planner.d_min
    assert result.perception["matched"] == 3


def test_unknown_mode_raises() -> None:
    with pytest.raises(SensingError):
        Sensing(build_world(load_scenario("experiment1")), "sonar")  # type: ignore[arg-type]
