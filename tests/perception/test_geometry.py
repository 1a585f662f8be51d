"""Back-projection, the height grid and the circle envelopes, against direct formulas."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from perception import GridConfig, Intrinsics, depth_to_points, transform_points
from perception.circles import bounding_circles, chain_circles, cover_radius, taubin_fit
from perception.config import MountConfig
from perception.grid import build_grid, cell_index, grid_shape


def test_back_projection_matches_the_pinhole_formula() -> None:
    intr = Intrinsics(8, 6, 5.0, 4.0, 3.5, 2.5)
    depth = np.linspace(0.5, 3.0, 48, dtype=np.float32).reshape(6, 8)
    depth[0, 0] = 0.0
    points = depth_to_points(depth, intr)
    v, u = 4, 6
    z = depth[v, u]
    assert points[v * 8 + u] == pytest.approx([(u - 3.5) * z / 5.0, (v - 2.5) * z / 4.0, z])
    assert np.isnan(points[0]).all()


def test_extrinsic_brings_optical_points_into_base_link() -> None:
    mount = MountConfig(xyz=(0.2, 0.0, 1.0), rpy_deg=(0.0, 30.0, 0.0), optical_frame=True)
    optical = np.array([[0.0, 0.0, 2.0]], np.float32)  # 2 m along the optical axis
    base = transform_points(optical, mount.matrix())[0]
    assert base == pytest.approx([0.2 + 2 * np.cos(np.radians(30)), 0.0, 1.0 - 1.0], abs=1e-6)


def test_grid_statistics_match_brute_force() -> None:
    rng = np.random.default_rng(0)
    config = GridConfig(resolution_m=0.5, x_range_m=(-2.0, 2.0), y_range_m=(-1.0, 3.0))
    x, y = rng.uniform(-3, 3, 5000).astype(np.float32), rng.uniform(-2, 4, 5000).astype(np.float32)
    z = rng.normal(0, 1, 5000).astype(np.float32)
    x[:10] = np.nan
    grid = build_grid(z, cell_index(x, y, config), config)
    assert grid.shape == grid_shape(config) == (8, 8)
    ix, iy = 3, 5
    lo_x, lo_y = -2.0 + ix * 0.5, -1.0 + iy * 0.5
    inside = (x >= lo_x) & (x < lo_x + 0.5) & (y >= lo_y) & (y < lo_y + 0.5)
    assert grid.count[ix, iy] == inside.sum()
    assert grid.mean[ix, iy] == pytest.approx(z[inside].mean(), rel=1e-5)
    assert grid.min[ix, iy] == z[inside].min() and grid.max[ix, iy] == z[inside].max()
    on_grid = (x >= -2) & (x < 2) & (y >= -1) & (y < 3)
    assert grid.count.sum() == on_grid.sum()
    empty = grid.count == 0
    assert np.isnan(grid.mean[empty]).all()


def test_taubin_recovers_a_partial_arc() -> None:
    rng = np.random.default_rng(3)
    angle = rng.uniform(-np.pi / 2, np.pi / 2, 200)  # the near half, as a LiDAR sees it
    xy = np.column_stack([4.0 - 0.2 * np.cos(angle), 1.0 + 0.2 * np.sin(angle)])
    xy += rng.normal(0, 0.003, xy.shape)
    cx, cy, r = taubin_fit(xy)
    assert (cx, cy, r) == pytest.approx((4.0, 1.0, 0.2), abs=0.01)
    bx, by, _ = bounding_circles(xy, np.zeros(len(xy), np.int64), 1)[0]
    assert np.hypot(bx - 4.0, by - 1.0) > 0.08  # an enclosing circle misplaces the pole


def test_chain_of_a_wall_hugs_it() -> None:
    xs = np.arange(0.0, 5.0, 0.05)
    wall = np.column_stack([np.concatenate([xs, xs]), np.repeat([0.0, 0.15], len(xs))])
    chain = chain_circles(wall, 0.1)
    assert len(chain) >= 25 and (chain[:, 2] <= 0.1 + 1e-4).all()
    distance = np.hypot(wall[:, None, 0] - chain[None, :, 0], wall[:, None, 1] - chain[None, :, 1])
    assert (distance <= chain[None, :, 2] + 1e-9).any(axis=1).all()  # every point covered
    # No circle reaches more than 0.1 m beyond the wall's points (its faces at y = 0, 0.15).
    assert (chain[:, 1] - chain[:, 2]).min() >= -0.1 - 1e-4
    assert (chain[:, 1] + chain[:, 2]).max() <= 0.25 + 1e-4


@settings(max_examples=60, deadline=None)
@given(
    st.lists(
        st.tuples(st.floats(-5, 5, width=32), st.floats(-5, 5, width=32)), min_size=1, max_size=40
    ),
    st.floats(0.02, 0.5),
    st.floats(0.05, 0.5),
)
def test_chain_circles_cover_their_points_within_the_bulge(
    points: list[tuple[float, float]], bulge: float, resolution: float
) -> None:
    xy = np.asarray(points, dtype=np.float64)
    chain = chain_circles(xy, bulge, resolution=resolution)
    distance = np.hypot(xy[:, None, 0] - chain[None, :, 0], xy[:, None, 1] - chain[None, :, 1])
    assert (distance <= chain[None, :, 2] + 1e-9).any(axis=1).all()
    assert (chain[:, 2] <= bulge + 1e-4).all()
    # Each circle is centred on points: within the bulge of one of them.
    assert (distance.min(axis=0) <= bulge + 1e-9).all()


@settings(max_examples=60, deadline=None)
@given(st.integers(1, 5), st.integers(0, 10_000))
def test_cover_radius_covers_every_point(groups: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    owner = rng.integers(0, groups, 50)
    xy = rng.normal(0, 1, (50, 2))
    circles = np.column_stack([rng.normal(0, 1, (groups, 2)), np.zeros(groups)])
    radius = cover_radius(circles, owner, xy)
    assert (np.hypot(*(xy - circles[owner, :2]).T) <= radius[owner] + 1e-12).all()
