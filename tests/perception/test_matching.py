"""perception/matching.py: the gated assignment against brute force over every pairing."""

from __future__ import annotations

import itertools

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from perception.matching import match_centres

coords = st.floats(-3.0, 3.0, allow_nan=False)
centres = st.lists(st.tuples(coords, coords), min_size=0, max_size=5)


def _best_by_brute_force(a: np.ndarray, b: np.ndarray, gate: float) -> tuple[int, float]:
    """The most pairs within the gate, then the least summed distance, over every pairing."""
    best = (0, 0.0)
    for k in range(min(len(a), len(b)), 0, -1):
        for rows in itertools.combinations(range(len(a)), k):
            for cols in itertools.permutations(range(len(b)), k):
                d = [float(np.hypot(*(a[i] - b[j]))) for i, j in zip(rows, cols, strict=True)]
                if max(d) <= gate and (k > best[0] or (k == best[0] and sum(d) < best[1])):
                    best = (k, sum(d))
        if best[0]:
            return best
    return best


@settings(max_examples=60, deadline=None)
@given(centres, centres, st.floats(0.1, 2.0))
def test_pairs_are_the_optimal_gated_assignment(a_list: list, b_list: list, gate: float) -> None:
    a = np.array(a_list, dtype=float).reshape(-1, 2)
    b = np.array(b_list, dtype=float).reshape(-1, 2)
    match = match_centres(a, b, gate)
    pairs = match.pairs
    assert len(set(pairs[:, 0])) == len(pairs) and len(set(pairs[:, 1])) == len(pairs)
    assert (match.distance_m <= gate).all()
    count, total = _best_by_brute_force(a, b, gate)
    assert len(pairs) == count
    assert abs(float(match.distance_m.sum()) - total) < 1e-9


def test_a_duplicate_stays_unpaired() -> None:
    detected = np.array([[0.0, 0.0, 0.3], [0.05, 0.0, 0.3]])
    truth = np.array([[0.0, 0.0, 0.3]])
    match = match_centres(detected, truth, 0.5)
    assert match.pairs.tolist() == [[0, 0]]
    assert match.centre_distance_m.shape == (2, 1)
