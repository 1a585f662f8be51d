"""The obstacle memory's static layer: wall chains kept in the map frame, the rest tracked."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from perception.errors import PerceptionError
from perception.memory import (
    ObstacleMemory,
    StaticConfig,
    ViewLimits,
    observe,
    static_config_for,
    wall_links,
)
from perception.tracking import Tracker, gate_pairs

ALL_ROUND = ViewLimits(near_edge_m=0.5, far_edge_m=15.0, half_fov_deg=180.0, sigma_m=0.03,
                       sigma_per_m2=0.001)  # fmt: skip
AHEAD = ViewLimits(near_edge_m=0.5, far_edge_m=6.0, half_fov_deg=28.0, sigma_m=0.02,
                   sigma_per_m2=0.01)  # fmt: skip


def wall(x0: float, y0: float, x1: float, y1: float, step: float = 0.15) -> np.ndarray:
    """A wall chain: circles of 0.08 m every `step` m from (x0, y0) to (x1, y1)."""
    n = max(2, int(np.hypot(x1 - x0, y1 - y0) / step) + 1)
    t = np.linspace(0.0, 1.0, n)
    return np.column_stack([x0 + t * (x1 - x0), y0 + t * (y1 - y0), np.full(n, 0.08)])


def test_wall_links_are_small_circles_next_to_each_other() -> None:
    chain = wall(2.0, -1.0, 2.0, 1.0)
    pole = np.array([[4.0, 3.0, 0.06]])  # small but alone: a thin pole, tracked
    person = np.array([[3.0, 0.0, 0.25]])  # compact: tracked (it may walk)
    circles = np.vstack([chain, pole, person])
    links = wall_links(circles, StaticConfig())
    assert links[: len(chain)].all() and not links[len(chain) :].any()


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 10_000), walls=st.integers(0, 4), loose=st.integers(0, 30),
       shuffled=st.booleans())  # fmt: skip
def test_wall_links_are_every_small_circle_with_a_small_neighbour(
    seed: int, walls: int, loose: int, shuffled: bool
) -> None:
    """In chain order or shuffled: exactly the small circles with another small one within
    `neighbour_m` (every pair tested)."""
    rng = np.random.default_rng(seed)
    parts = [wall(*rng.uniform(-5, 5, 4), step=rng.uniform(0.1, 0.4)) for _ in range(walls)]
    parts.append(np.column_stack([rng.uniform(-5, 5, (loose, 2)), rng.uniform(0.02, 0.3, loose)]))
    circles = np.vstack(parts)
    if shuffled:
        circles = circles[rng.permutation(len(circles))]
    config = StaticConfig()
    small = circles[:, 2] <= config.link_radius_m + 1e-6
    gap = circles[:, None, :2] - circles[None, :, :2]
    close = gap[..., 0] ** 2 + gap[..., 1] ** 2 <= config.neighbour_m**2
    close &= ~np.eye(len(circles), dtype=bool)
    want = small & (close & small[None, :]).any(axis=1)
    np.testing.assert_array_equal(wall_links(circles, config), want)


def test_walls_stay_out_of_view_are_replaced_in_view_and_dropped_when_gone() -> None:
    memory = ObstacleMemory()
    chain = wall(3.0, -1.0, 3.0, 1.0)
    mover = np.array([[1.5, 0.0, 0.25]])
    observe(memory, AHEAD, np.vstack([chain, mover]), np.zeros(2), 0.0, 0.0)
    assert len(memory.static) == len(chain) and len(memory.tracker) == 1
    # The same wall seen again, shifted a little (another pose's chain): replaced, not doubled.
    for k in range(1, 11):
        shifted = chain + [0.02 * np.sin(k), 0.03 * np.cos(k), 0.0]
        moved = mover + [0.1 * k, 0.0, 0.0]  # 1 m/s along x, toward the wall
        out = observe(memory, AHEAD, np.vstack([shifted, moved]), np.zeros(2), 0.0, 0.1 * k)
    assert len(memory.static) == len(chain)
    np.testing.assert_allclose(memory.static.circles, shifted)
    # The mover is a track with its velocity; the walls come after the tracks, at rest.
    assert len(memory.tracker) == 1 and out[0, 3] == pytest.approx(1.0, abs=0.2)
    assert (out[1:, 3:] == 0.0).all() and len(out) == 1 + len(chain)
    # Turned away (yaw π): the wall is out of the narrow view and kept as it was.
    for k in range(11, 17):
        observe(memory, AHEAD, np.zeros((0, 3)), np.zeros(2), np.pi, 0.1 * k)
    np.testing.assert_allclose(memory.static.circles, shifted)
    # Facing it again and it is gone: dropped after max_misses + 1 frames in view.
    misses = StaticConfig().max_misses
    for k in range(misses + 1):
        observe(memory, AHEAD, np.zeros((0, 3)), np.zeros(2), 0.0, 1.7 + 0.1 * k)
        assert len(memory.static) == (len(chain) if k < misses else 0)


def test_a_wall_behind_a_nearer_wall_is_not_missed() -> None:
    memory = ObstacleMemory()
    far = wall(5.0, -1.0, 5.0, 1.0)
    observe(memory, ALL_ROUND, far, np.zeros(2), 0.0, 0.0)
    near = wall(2.0, -2.0, 2.0, 2.0)  # now hides the far wall
    for k in range(1, 6):
        observe(memory, ALL_ROUND, near, np.zeros(2), 0.0, 0.1 * k)
    assert len(memory.static) == len(far) + len(near)


def test_walls_far_behind_are_forgotten_and_time_never_goes_back() -> None:
    memory = ObstacleMemory(static=StaticConfig(forget_beyond_m=10.0))
    observe(memory, AHEAD, wall(3.0, -1.0, 3.0, 1.0), np.zeros(2), 0.0, 0.0)
    observe(memory, AHEAD, np.zeros((0, 3)), np.array([-20.0, 0.0]), np.pi, 1.0)
    assert len(memory.static) == 0
    with pytest.raises(PerceptionError, match="time went back"):
        observe(memory, AHEAD, np.zeros((0, 3)), np.zeros(2), 0.0, 0.5)
    with pytest.raises(PerceptionError, match="replace_m"):
        StaticConfig(replace_m=0.0)


def test_the_preset_sets_the_link_size() -> None:
    from octonav.config import load_sensor

    config = load_sensor("vlp16")
    assert static_config_for(config).link_radius_m == pytest.approx(
        config.circles.max_bulge_m + config.circles.margin_m
    )


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), walls=st.integers(0, 4), poles=st.integers(0, 8),
       repeats=st.integers(1, 6))  # fmt: skip
def test_the_split_keeps_every_circle_once(seed: int, walls: int, poles: int, repeats: int) -> None:
    """Repeating a frame: each wall circle once in the static layer, each pole once a track,
    and the memory's output the tracks then the walls, nothing else."""
    rng = np.random.default_rng(seed)
    chains = [wall(*rng.uniform(-6, 6, 4)) for _ in range(walls)]
    chain = np.vstack(chains) if chains else np.zeros((0, 3))
    pole = np.column_stack([rng.uniform(-6, 6, (poles, 2)), rng.uniform(0.15, 0.4, poles)])
    pole = pole[np.hypot(*pole[:, :2].T) > 1.0]
    if len(chain):  # poles well clear of the walls (a pole on a wall may merge with it)
        gap = np.hypot(*(pole[:, None, :2] - chain[None, :, :2]).transpose(2, 0, 1))
        pole = pole[(gap > 1.0).all(axis=1)]
    if len(pole) > 1:  # ... and of each other: one track each
        apart = np.hypot(*(pole[:, None, :2] - pole[None, :, :2]).transpose(2, 0, 1))
        pole = pole[~np.triu(apart < 1.5, 1).any(axis=0)]
    frame = np.vstack([chain, pole])
    links = wall_links(frame, StaticConfig())
    memory = ObstacleMemory()
    for k in range(repeats):
        out = observe(memory, ALL_ROUND, frame, np.zeros(2), 0.0, 0.1 * k)
    assert len(memory.static) == int(links.sum()) and len(memory.tracker) == int((~links).sum())
    np.testing.assert_allclose(out[len(memory.tracker) :, :3], frame[links])
    np.testing.assert_allclose(np.sort(out[: len(memory.tracker), 0]), np.sort(frame[~links, 0]),
                               atol=1e-9)  # fmt: skip
    np.testing.assert_allclose(memory.tracked(), out)


@settings(max_examples=100, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(0, 40), m=st.integers(0, 40),
       side=st.floats(0.5, 8.0), offset=st.floats(-500.0, 500.0), dense=st.booleans())  # fmt: skip
def test_gate_pairs_are_every_pair_inside_the_gate(
    seed: int, n: int, m: int, side: float, offset: float, dense: bool
) -> None:
    """Both ways (all pairs measured, or the x sweep), anywhere in the plane."""
    from unittest import mock

    from perception import tracking

    rng = np.random.default_rng(seed)
    a, b = rng.uniform(0, side, (n, 2)) + offset, rng.uniform(0, side, (m, 2)) - offset / 3
    if rng.random() < 0.3 and n and m:  # pairs exactly on the gate and on band edges
        b[: min(n, m)] = a[: min(n, m)] + [0.6, 0.0]
        a[0, 1] = 0.6 * np.floor(a[0, 1] / 0.6)
    with mock.patch.object(tracking, "_DENSE_PAIRS", 10**9 if dense else -1):
        rows, cols, distance = gate_pairs(a, b, 0.6)
    full = np.hypot(a[:, None, 0] - b[None, :, 0], a[:, None, 1] - b[None, :, 1])
    want = set(zip(*np.nonzero(full <= 0.6), strict=True))
    assert set(zip(rows.tolist(), cols.tolist(), strict=True)) == want
    assert len(rows) == len(want)
    np.testing.assert_allclose(distance, full[rows, cols])


def test_a_plain_tracker_still_tracks_every_circle() -> None:
    """`observe` with a bare Tracker (the simulator's memory): chains are tracks there."""
    tracker = Tracker()
    chain = wall(3.0, -1.0, 3.0, 1.0)
    out = observe(tracker, ALL_ROUND, chain, np.zeros(2), 0.0, 0.0)
    assert len(tracker) == len(chain) == len(out)


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 10_000), k=st.integers(0, 30), m=st.integers(0, 60),
       yaw=st.floats(-4.0, 4.0))  # fmt: skip
def test_in_view_equals_every_pair_tested(seed: int, k: int, m: int, yaw: float) -> None:
    """The bearing sweep's shadow test against the plain (K, M) one, wrap-around included."""
    from perception.memory import in_view, polar

    rng = np.random.default_rng(seed)
    sensor = rng.uniform(-1, 1, 2)
    remembered = np.column_stack([rng.uniform(-8, 8, (k, 2)), rng.uniform(0.02, 0.6, k)])
    seen = np.column_stack([rng.uniform(-8, 8, (m, 2)), rng.uniform(0.02, 0.6, m)])
    for view in (ALL_ROUND, AHEAD):
        got = in_view(view, remembered, sensor, yaw, seen)
        d, b, h = polar(remembered, sensor, yaw)
        want = (d - remembered[:, 2] >= view.near_edge_m) & (
            d + remembered[:, 2] <= view.far_edge_m
        )
        want &= np.abs(b) + h <= view.half_fov_deg
        sd, sb, sh = polar(seen, sensor, yaw)
        apart = np.abs((b[:, None] - sb[None, :] + 180.0) % 360.0 - 180.0)
        shadow = (d[:, None] > sd[None, :]) & (apart < sh[None, :] + h[:, None])
        np.testing.assert_array_equal(got, want & ~shadow.any(axis=1))
