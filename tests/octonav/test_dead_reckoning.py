"""The commanded motion that brings a lagging odometry pose up to a frame's time."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from octonav.config import load_robot, load_sensor
from octonav.runs.dead_reckoning import CommandedPath, compose
from octonav.runs.odometry import LIDAR, NONE, Odometry, PoseEstimate
from octonav.runs.processing import Pipeline
from octonav.sources import Frame


def _line(length: float, seconds: float, heading: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    times = np.linspace(0.0, seconds, 11)
    s = times / seconds * length
    return times, np.column_stack([s * math.cos(heading), s * math.sin(heading)])


def test_walks_queue_and_a_stop_halts() -> None:
    """A walk commanded during another starts when it ends; a stop ends it; queued ones drop."""
    path = CommandedPath()
    path.walk(0.0, *_line(1.0, 2.0))
    path.walk(1.0, *_line(1.0, 2.0, math.pi / 2))  # commanded early: walked from t = 2
    np.testing.assert_allclose(path.offset(1.0), [0.5, 0.0])
    np.testing.assert_allclose(path.offset(3.0), [1.0, 0.5])
    np.testing.assert_allclose(path.between(1.0, 4.0), [0.5, 1.0])
    np.testing.assert_allclose(path.offset(10.0), [1.0, 1.0])  # both walked, then it stands
    path.walk(10.0, *_line(2.0, 4.0))
    path.walk(11.0, *_line(2.0, 4.0))  # queued: starts at 14
    path.halt(12.0)
    np.testing.assert_allclose(path.offset(20.0), [2.0, 1.0])  # half of one, none of the queued


@settings(max_examples=50, deadline=None)
@given(
    walks=st.lists(
        st.tuples(
            st.floats(0.0, 3.0),
            st.floats(0.05, 1.0),
            st.floats(0.2, 3.0),
            st.floats(-math.pi, math.pi),
        ),
        min_size=1,
        max_size=6,
    ),  # fmt: skip
    t=st.lists(st.floats(0.0, 30.0), min_size=3, max_size=3),
)
def test_displacements_add_up(walks: list[tuple[float, ...]], t: list[float]) -> None:
    """between(a, b) + between(b, c) == between(a, c), and no faster than the walks' speed."""
    path, stamp, top = CommandedPath(), 0.0, 0.0
    for gap, length, seconds, heading in walks:
        stamp += gap
        path.walk(stamp, *_line(length, seconds, heading))
        top = max(top, length / seconds)
    a, b, c = sorted(t)
    np.testing.assert_allclose(path.between(a, b) + path.between(b, c), path.between(a, c),
                               atol=1e-9)  # fmt: skip
    assert np.hypot(*path.between(a, c)) <= top * (c - a) + 1e-9


def test_compose_moves_in_the_pose_heading() -> None:
    """A body step is turned by the pose's yaw; the heading is kept."""
    pose = np.eye(4)
    pose[:2, :2] = [[0.0, -1.0], [1.0, 0.0]]  # yaw 90°
    pose[:2, 3] = [1.0, 2.0]
    out = compose(pose, np.array([0.5, 0.0]))
    np.testing.assert_allclose(out[:2, 3], [1.0, 2.5], atol=1e-12)
    np.testing.assert_allclose(out[:3, :3], pose[:3, :3])


def _pipeline() -> Pipeline:
    return Pipeline(load_robot("octopus3"), load_sensor("vlp16"), (5.0, 0.0),
                    odometry=Odometry(NONE))  # fmt: skip


def _frame(stamp: float, index: int) -> Frame:
    return Frame(stamp=stamp, source="test", topic="", frame_id="velodyne", index=index)


def test_a_lagging_pose_is_brought_up_to_the_frame() -> None:
    """Registered on scan 3 at t = 1 s, used at scan 8 (t = 1.5 s): moved by the walk since."""
    pipeline = _pipeline()
    pipeline.commanded.walk(0.0, *_line(1.0, 2.0))
    registered = PoseEstimate(np.eye(4), LIDAR, scan=3, stamp=1.0)
    fresh = pipeline.fresh(registered, _frame(1.5, 8))
    assert fresh.pose is not None and not fresh.failure
    np.testing.assert_allclose(fresh.pose[:2, 3], [0.25, 0.0])
    assert fresh.lag_scans == 5 and fresh.lag_s == pytest.approx(0.5)
    assert fresh.predicted_m == pytest.approx(0.25)
    report = pipeline.odometry.report() if pipeline.odometry else {}
    assert report["source"] == NONE  # no lidar: no lag fields in the report


def test_a_pose_older_than_the_bound_is_an_odometry_failure() -> None:
    """Past `max_lag_s` the pose is refused: the plan stops, never walks on it."""
    pipeline = _pipeline()
    assert pipeline.odometry is not None
    limit = pipeline.odometry.config.max_lag_s
    registered = PoseEstimate(np.eye(4), LIDAR, scan=0, stamp=0.0)
    fresh = pipeline.fresh(registered, _frame(limit + 0.05, 30))  # standing: age alone
    assert fresh.pose is None and "odometry failed" in fresh.failure and "30 scans" in fresh.failure
    assert pipeline.odometry.lag_failures == 1


def test_too_much_predicted_motion_is_an_odometry_failure() -> None:
    """A pose young enough but a walk of more than `max_predicted_m` behind: refused too."""
    pipeline = _pipeline()
    assert pipeline.odometry is not None
    config = pipeline.odometry.config
    seconds = config.max_lag_s / 2
    pipeline.commanded.walk(0.0, *_line(4 * config.max_predicted_m, seconds))
    fresh = pipeline.fresh(PoseEstimate(np.eye(4), LIDAR, scan=0, stamp=0.0), _frame(seconds, 5))
    assert fresh.pose is None and "m of commanded motion behind" in fresh.failure
