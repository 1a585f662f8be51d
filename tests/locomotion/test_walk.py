"""walk_cycle: exact distance, and at every 1 ms sample stability, workspace, strokes, speeds."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from locomotion import (
    CycleMotion,
    GaitState,
    LocomotionError,
    RobotModel,
    initial_state,
    walk_cycle,
)
from locomotion.stability import stability_margin, support_polygon

SETTINGS = settings(
    max_examples=12, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
angles = st.floats(min_value=-math.pi, max_value=math.pi, allow_nan=False)
distances = st.floats(min_value=0.01, max_value=0.8, allow_nan=False)


def _start_stance(model: RobotModel, warmup: list[tuple[float, float]]) -> GaitState:
    """A stance reached by walking some earlier cycles from the neutral one."""
    state = initial_state(model)
    for direction, distance in warmup:
        state = walk_cycle(model, state, direction, distance).state
    return state


def _check_motion(
    model: RobotModel, motion: CycleMotion, direction: float, distance: float
) -> None:
    """Every invariant of a walked cycle, recomputed from the sampled feet and body."""
    u = np.array([math.cos(direction), math.sin(direction)])
    dt = 1.0 / model.rate_hz
    # 1 kHz sampling; the body ends exactly `distance` along the direction and stays on the line.
    assert np.allclose(np.diff(motion.times), dt, atol=1e-9)
    assert np.allclose(motion.body_xy[-1], distance * u, atol=1e-9)
    along = motion.body_xy @ u
    across = motion.body_xy @ np.array([-u[1], u[0]])
    assert np.abs(across).max() < 1e-9
    assert np.all(np.diff(along) >= -1e-12)  # never steps back
    # Supporting feet stay put and inside their annulus; the CoG stays delta_S inside.
    margins = []
    for t in range(len(motion.times) - 1):
        sup = motion.support[t]
        feet_xy = motion.feet[t, sup, :2]
        assert np.allclose(motion.feet[t, sup, 2], 0.0)
        rel = feet_xy - motion.body_xy[t] - model.hips[sup, :2]
        dist = np.linalg.norm(rel, axis=1)
        assert np.all(dist >= model.omega_min_m - 1e-9) and np.all(dist <= model.omega_max_m + 1e-9)
        cog = motion.body_xy[t] + model.cog_xy
        margins.append(float(stability_margin(support_polygon(feet_xy), cog)))
    assert min(margins) >= model.stability_margin_m - 1e-9
    assert min(margins) == pytest.approx(motion.min_stability_margin_m, abs=1e-9)
    # Strokes and actuator speeds of all 18 joints.
    lo = np.tile(model.strokes[:, 0], 6)
    hi = np.tile(model.strokes[:, 1], 6)
    assert np.all(motion.joints >= lo - 1e-12) and np.all(motion.joints <= hi + 1e-12)
    speed = np.abs(np.diff(motion.joints, axis=0)) / dt
    assert speed.max() <= model.max_speed_m_s * (1 + 1e-9)
    # The stance handed on matches the last sample.
    end_rel = motion.feet[-1, :, :2] - motion.body_xy[-1]
    assert np.allclose(end_rel, motion.state.feet_xy, atol=1e-12)


@SETTINGS
@given(
    direction=angles,
    distance=distances,
    warmup=st.lists(st.tuples(angles, distances), min_size=0, max_size=2),
)
def test_walk_cycle_properties(
    model: RobotModel, direction: float, distance: float, warmup: list[tuple[float, float]]
) -> None:
    state = _start_stance(model, warmup)
    motion = walk_cycle(model, state, direction, distance)
    assert motion.gait_steps >= 1
    assert motion.joints.shape == (len(motion.times), 18)
    _check_motion(model, motion, direction, distance)


def test_experiment1_cycles(model: RobotModel) -> None:
    """Typical plan cycles: 0.75 m forward, 0.525 m at 45 deg, the short last one of 0.548 m."""
    state = initial_state(model)
    for direction_deg, distance in [(0.0, 0.75), (0.0, 0.75), (45.0, 0.525), (0.0, 0.548)]:
        motion = walk_cycle(model, state, math.radians(direction_deg), distance)
        _check_motion(model, motion, math.radians(direction_deg), distance)
        state = motion.state
    assert walk_cycle(model, state, 0.0, 0.75).gait_steps == 2  # steady forward: two stages


def test_steps_are_equal_and_alternate_tripods(model: RobotModel) -> None:
    motion = walk_cycle(model, initial_state(model), 0.0, 0.25)
    n = motion.gait_steps
    per_step = round(model.step_time_s * model.rate_hz)
    ends = motion.body_xy[per_step::per_step, 0]
    assert n == 2 and np.allclose(np.diff(np.concatenate([[0.0], ends])), 0.25 / n)
    first = motion.support[0]
    assert set(np.array(model.leg_names)[first]) == {"FRF", "MLF", "RRF"}  # WS-I
    assert np.array_equal(motion.support[per_step], ~first)  # WS-II
    assert motion.state.stage == n % 2


def test_steps_in_place_when_the_stance_blocks_the_direction(model: RobotModel) -> None:
    """After a long walk forward the stance is stretched; walking back first re-places the feet."""
    state = walk_cycle(model, initial_state(model), 0.0, 0.75).state
    motion = walk_cycle(model, state, math.pi, 0.6)
    per_step = round(model.step_time_s * model.rate_hz)
    moved = np.diff(motion.body_xy[::per_step, 0])
    assert moved[0] == 0.0 and np.allclose(moved[1:], -0.6 / (motion.gait_steps - 1))
    _check_motion(model, motion, math.pi, 0.6)


def test_zero_distance_stands_still(model: RobotModel) -> None:
    state = initial_state(model)
    motion = walk_cycle(model, state, 0.3, 0.0)
    assert motion.gait_steps == 0 and len(motion.times) == 1
    assert np.array_equal(motion.state.feet_xy, state.feet_xy)
    assert motion.min_stability_margin_m > model.stability_margin_m


@pytest.mark.parametrize(
    ("direction", "distance", "match"),
    [(0.0, -0.1, "distance"), (math.nan, 0.5, "direction"), (0.0, math.inf, "finite")],
)
def test_bad_input(model: RobotModel, direction: float, distance: float, match: str) -> None:
    with pytest.raises(LocomotionError, match=match):
        walk_cycle(model, initial_state(model), direction, distance)


def test_bad_state_and_rate(model: RobotModel) -> None:
    with pytest.raises(LocomotionError, match="feet_xy"):
        GaitState(feet_xy=np.zeros((5, 2)))
    with pytest.raises(LocomotionError, match="rate_hz"):
        walk_cycle(model, initial_state(model), 0.0, 0.3, rate_hz=0.0)


def test_other_rate(model: RobotModel) -> None:
    motion = walk_cycle(model, initial_state(model), 0.0, 0.3, rate_hz=200.0)
    assert np.allclose(np.diff(motion.times), 1 / 200.0)
