"""The numpy grid filters equal the scipy.ndimage calls they replace; the RANSAC reach test
never drops an inlier of an acceptable plane."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import ndimage

from perception.filters import box_sum, label_cells, minimum_filter
from perception.ground import _Limits, _within_reach

shapes = st.tuples(st.integers(1, 30), st.integers(1, 30))
sizes = st.sampled_from([1, 3, 5, 7, 9, 11])


@settings(max_examples=60, deadline=None)
@given(shape=shapes, density=st.floats(0.0, 1.0), seed=st.integers(0, 2**31 - 1))
def test_label_cells_equals_ndimage_label(
    shape: tuple[int, int], density: float, seed: int
) -> None:  # noqa: E501
    mask = np.random.default_rng(seed).random(shape) < density
    four, eight = ndimage.generate_binary_structure(2, 1), np.ones((3, 3), dtype=bool)
    for connectivity, structure in ((4, four), (8, eight)):
        expected, count = ndimage.label(mask, structure=structure)
        labels, n = label_cells(mask, connectivity)
        assert n == count
        np.testing.assert_array_equal(labels, expected)  # same numbering too


@settings(max_examples=60, deadline=None)
@given(shape=shapes, size=sizes, seed=st.integers(0, 2**31 - 1))
def test_minimum_filter_equals_ndimage(shape: tuple[int, int], size: int, seed: int) -> None:
    values = np.random.default_rng(seed).normal(size=shape).astype(np.float32)
    values[values > 1.5] = np.inf  # empty cells
    expected = ndimage.minimum_filter(values, size=size, mode="nearest")
    np.testing.assert_array_equal(minimum_filter(values, size), expected)


@settings(max_examples=60, deadline=None)
@given(shape=shapes, size=sizes, seed=st.integers(0, 2**31 - 1))
def test_box_sum_equals_uniform_filter(shape: tuple[int, int], size: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    values = rng.normal(size=shape).astype(np.float32)
    mask = rng.random(shape) < 0.5
    scale = size * size
    expected = ndimage.uniform_filter(values, size=size, mode="constant") * scale
    np.testing.assert_allclose(box_sum(values, size), expected, atol=1e-4)
    counts = ndimage.uniform_filter(mask.astype(np.float64), size=size, mode="constant") * scale
    np.testing.assert_array_equal(box_sum(mask, size), np.rint(counts).astype(np.int64))


@settings(max_examples=100, deadline=None)
@given(
    tilt=st.floats(0.0, 4.99),
    azimuth=st.floats(0.0, 2 * np.pi),
    height=st.floats(-0.149, 0.149),
    seed=st.integers(0, 2**31 - 1),
)
def test_within_reach_keeps_every_inlier_of_an_acceptable_plane(
    tilt: float, azimuth: float, height: float, seed: int
) -> None:
    # A plane within 5° and 0.15 m of the floor; points up to the threshold off it, 30 m round:
    # the level-floor search may be skipped when too few cells pass, so none may be lost.
    limits, threshold = _Limits(5.0, 0.15, 0.0), 0.12
    rng = np.random.default_rng(seed)
    t, a = np.radians(tilt), azimuth
    normal = np.array([np.sin(t) * np.cos(a), np.sin(t) * np.sin(a), np.cos(t)])
    offset = -height * normal[2]
    assert limits.accept(normal[None], np.array([offset]))[0]
    xy = rng.uniform(-30, 30, (200, 2))
    on_plane = -(offset + xy @ normal[:2]) / normal[2]
    points = np.column_stack([xy, on_plane]) + rng.uniform(-1, 1, (200, 1)) * threshold * normal
    assert (np.abs(points @ normal + offset) <= threshold + 1e-9).all()
    assert _within_reach(points, limits, threshold).all()
