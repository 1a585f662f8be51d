"""Tracks: ids kept, constant-velocity velocities, memory out of view, clipped views."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from perception import PerceptionError
from perception.tracking import Tracker


def test_moving_obstacle_gets_its_velocity_and_static_ones_stay_put() -> None:
    rng = np.random.default_rng(0)
    tracker = Tracker()
    for k in range(8):
        t = 0.5 * k
        moving = [1.6 - 0.15 * t, 3.2, 0.3]
        static = [0.0, 5.0, 0.2]
        noisy = np.array([moving, static]) + np.r_[rng.normal(0, 0.01, 2), 0.0]
        out = tracker.update(noisy, t)
    ids = tracker.ids()
    assert len(out) == 2 and sorted(ids.tolist()) == [0, 1]
    assert out[0, 3] == pytest.approx(-0.15, abs=0.03) and abs(out[0, 4]) < 0.03
    assert out[1, 3:].tolist() == [0.0, 0.0]
    assert np.hypot(out[1, 0], out[1, 1] - 5.0) < 0.02


def test_memory_keeps_out_of_view_and_drops_missed_in_view() -> None:
    tracker = Tracker()
    tracker.update(np.array([[1.0, 1.0, 0.2], [2.0, 2.0, 0.2]]), 0.0)
    in_view = lambda c: c[:, 0] > 1.5  # noqa: E731 — only the second is still in view
    for k in range(1, 4):
        out = tracker.update(np.zeros((0, 3)), float(k), visible=in_view)
    assert out[:, :3].tolist() == [[1.0, 1.0, 0.2]]


def test_clipped_views_do_not_move_a_track_seen_whole() -> None:
    tracker = Tracker()
    tracker.update(np.array([[1.0, 2.0, 0.25]]), 0.0)
    out = tracker.update(np.array([[0.8, 2.1, 0.1]]), 1.0, partial=np.array([True]))
    assert out[0, :3].tolist() == [1.0, 2.0, 0.25]
    assert tracker.tracks[0].misses == 0


def test_bad_input_raises() -> None:
    tracker = Tracker()
    with pytest.raises(PerceptionError):
        tracker.update(np.array([[np.nan, 0.0, 0.1]]), 0.0)
    tracker.update(np.zeros((0, 3)), 1.0)
    with pytest.raises(PerceptionError, match="time went back"):
        tracker.update(np.zeros((0, 3)), 0.5)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(0, 12), frames=st.integers(1, 12))
def test_vectorised_tracker_matches_the_per_track_loop(seed: int, n: int, frames: int) -> None:
    """Same tracks, states and ids as the loop it replaced, on random clutter with movers,
    misses, clipped views and an out-of-view region (walks shorter than `max_coast_s`)."""
    from tests.perception.reference_tracker import Tracker as Loop

    rng = np.random.default_rng(seed)
    truth = np.c_[rng.uniform(-5, 5, (n, 2)), rng.uniform(0.1, 0.5, n)]
    speed = np.where(rng.random((n, 1)) < 0.3, rng.normal(0, 0.3, (n, 2)), 0.0)
    fast, slow = Tracker(), Loop()
    for k in range(frames):
        t = 0.5 * k
        seen = rng.random(n) > 0.2
        circles = truth[seen] + np.c_[speed[seen] * t + rng.normal(0, 0.02, (seen.sum(), 2)),
                                      np.zeros(seen.sum())]  # fmt: skip
        partial = rng.random(len(circles)) < 0.2
        sigma = rng.uniform(0.02, 0.1, len(circles))
        view = lambda c: c[:, 0] > -2.0  # noqa: E731
        a = fast.update(circles, t, visible=view, partial=partial, sigma=sigma)
        b = slow.update(circles, t, visible=view, partial=partial, sigma=sigma)
        np.testing.assert_allclose(a, b, atol=1e-9)
        assert fast.ids().tolist() == slow.ids().tolist()
        assert [tr.misses for tr in fast.tracks] == [tr.misses for tr in slow.tracks]
        # The per-axis covariance is the loop's full 4 × 4 one.
        np.testing.assert_allclose(fast.covariance.reshape(-1, 16),
                                   np.array([tr.covariance for tr in slow.tracks]).reshape(-1, 16),
                                   atol=1e-12)  # fmt: skip


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(0, 30), m=st.integers(0, 30))
def test_association_equals_the_full_assignment(seed: int, n: int, m: int) -> None:
    """Pairing the unambiguous pairs first gives the full Hungarian's summed distance."""
    from perception.matching import match_centres
    from perception.tracking import associate

    rng = np.random.default_rng(seed)
    a, b = rng.uniform(0, 4, (n, 2)), rng.uniform(0, 4, (m, 2))
    fast = associate(a, b, 0.6)
    full = match_centres(a, b, 0.6)
    assert len(fast) == len(full.pairs)
    assert len(set(fast[:, 0])) == len(fast) == len(set(fast[:, 1]))
    cost = np.hypot(*(a[fast[:, 0]] - b[fast[:, 1]]).T).sum()
    assert cost == pytest.approx(full.distance_m.sum(), abs=1e-9)
    assert (np.hypot(*(a[fast[:, 0]] - b[fast[:, 1]]).T) <= 0.6).all()


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(0, 60), frames=st.integers(2, 15),
       narrow=st.booleans(), dt=st.sampled_from([0.0, 0.05, 0.1, 0.5, 3.0]))  # fmt: skip
def test_observed_scenes_match_the_per_track_loop(
    seed: int, n: int, frames: int, narrow: bool, dt: float
) -> None:
    """Through `memory.observe` (the view test, clipping and σ from range) on random scenes —
    clutter dense enough for ambiguous pairs, movers, misses, a sensor that walks and turns,
    repeated stamps, walks past `max_coast_s` — the tracker keeps the same matches, ids,
    births and deaths, positions, radii and velocities as the per-track loop it replaced."""
    from perception.memory import ViewLimits, observe
    from tests.perception.reference_tracker import Tracker as Loop

    rng = np.random.default_rng(seed)
    view = ViewLimits(near_edge_m=0.5, far_edge_m=6.0 if narrow else 12.0,
                      half_fov_deg=35.0 if narrow else 180.0, sigma_m=0.03,
                      sigma_per_m2=0.01)  # fmt: skip
    side = max(2.0, np.sqrt(n))  # ~1 obstacle per m²: some within one gate of each other
    truth = np.c_[rng.uniform(-side, side, (n, 2)), rng.uniform(0.1, 0.4, n)]
    speed = np.where(rng.random((n, 1)) < 0.3, rng.normal(0, 0.5, (n, 2)), 0.0)
    fast, slow = Tracker(), Loop()
    for k in range(frames):
        t = dt * k
        seen = rng.random(n) > 0.15
        circles = truth[seen] + np.c_[speed[seen] * t + rng.normal(0, 0.03, (seen.sum(), 2)),
                                      np.zeros(seen.sum())]  # fmt: skip
        sensor, yaw = rng.normal(0.0, 0.5, 2), float(rng.uniform(-np.pi, np.pi))
        a = observe(fast, view, circles, sensor, yaw, t)
        b = observe(slow, view, circles, sensor, yaw, t)
        assert fast.ids().tolist() == slow.ids().tolist()  # matches, births and deaths
        np.testing.assert_allclose(a, b, atol=1e-9)  # x, y, r, vx, vy
        want = np.reshape([tr.state for tr in slow.tracks], (-1, 4))
        np.testing.assert_allclose(fast.state, want, atol=1e-9)
        got = [(tr.hits, tr.misses, tr.whole) for tr in fast.tracks]
        assert got == [(tr.hits, tr.misses, tr.whole) for tr in slow.tracks]


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(0, 40), m=st.integers(0, 40))
def test_one_assignment_and_the_sweep_pair_alike(seed: int, n: int, m: int) -> None:
    """A small problem takes one assignment on every pair, a larger one the x sweep, the
    unambiguous pairs and an assignment on the rest: the same pairs, on clutter dense enough
    for many ambiguous ones."""
    from unittest import mock

    from perception import tracking
    from perception.tracking import associate

    rng = np.random.default_rng(seed)
    a, b = rng.uniform(0, 3, (n, 2)), rng.uniform(0, 3, (m, 2))
    with mock.patch.object(tracking, "_DENSE_ASSIGNMENT", 10**9):
        one = associate(a, b, 0.6)
    with (
        mock.patch.object(tracking, "_DENSE_ASSIGNMENT", -1),
        mock.patch.object(tracking, "_DENSE_PAIRS", -1),
    ):
        swept = associate(a, b, 0.6)
    assert sorted(map(tuple, one.tolist())) == sorted(map(tuple, swept.tolist()))


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(0, 40), frames=st.integers(2, 15))
def test_uneven_frame_times_match_the_per_track_loop(seed: int, n: int, frames: int) -> None:
    """Frames at uneven times (the predict step is rebuilt for each dt, repeated stamps
    included): the same tracks, states, covariances and ids as the per-track loop."""
    from tests.perception.reference_tracker import Tracker as Loop

    rng = np.random.default_rng(seed)
    truth = np.c_[rng.uniform(-4, 4, (n, 2)), rng.uniform(0.1, 0.4, n)]
    speed = np.where(rng.random((n, 1)) < 0.3, rng.normal(0, 0.4, (n, 2)), 0.0)
    fast, slow = Tracker(), Loop()
    t = 0.0
    for _ in range(frames):
        t += float(rng.choice([0.0, 0.05, 0.1, 0.33, 1.7]))
        seen = rng.random(n) > 0.15
        circles = truth[seen] + np.c_[speed[seen] * t + rng.normal(0, 0.02, (seen.sum(), 2)),
                                      np.zeros(seen.sum())]  # fmt: skip
        view = lambda c: c[:, 0] > -1.0  # noqa: E731
        a = fast.update(circles, t, visible=view)
        b = slow.update(circles, t, visible=view)
        np.testing.assert_allclose(a, b, atol=1e-9)
        assert fast.ids().tolist() == slow.ids().tolist()
        np.testing.assert_allclose(fast.covariance.reshape(-1, 16),
                                   np.array([tr.covariance for tr in slow.tracks]).reshape(-1, 16),
                                   atol=1e-12)  # fmt: skip
