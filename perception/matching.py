"""Circles paired across two sets by centre distance: one gated assignment for tracks and scores."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import linear_sum_assignment

_GATED_OUT = 1e6  # cost of a pair beyond the gate (m): never preferred to a real pair


@dataclass(frozen=True)
class CircleMatch:
    """Pairs `(K, 2)` of row indices into `a` and `b`, their centre distances `(K,)` in metres."""

    pairs: NDArray[np.int64]
    distance_m: NDArray[np.float64]
    centre_distance_m: NDArray[np.float64]  # (A, B) every centre distance


def _centres(circles: NDArray[np.float64]) -> NDArray[np.float64]:
    array = np.asarray(circles, dtype=np.float64)
    return array[:, :2] if array.size else np.zeros((0, 2))


def match_centres(a: NDArray[np.float64], b: NDArray[np.float64], gate_m: float) -> CircleMatch:
    """Pair centres of `a` (A, 2+) and `b` (B, 2+) minimising the summed distance (Hungarian).

    Each centre is used at most once and no pair is farther apart than `gate_m`; a second
    candidate for an already paired centre stays unpaired.
    """
    a, b = _centres(a), _centres(b)
    distance = np.hypot(a[:, None, 0] - b[None, :, 0], a[:, None, 1] - b[None, :, 1])
    empty = CircleMatch(np.zeros((0, 2), np.int64), np.zeros(0), distance)
    if distance.size == 0:
        return empty
    # Only rows and columns with a candidate inside the gate take part: a much smaller problem
    # than the full matrix when the sets are large and mostly far apart.
    rows_in = np.flatnonzero((distance <= gate_m).any(axis=1))
    cols_in = np.flatnonzero((distance <= gate_m).any(axis=0))
    if rows_in.size == 0:
        return empty
    sub = distance[np.ix_(rows_in, cols_in)]
    rows, cols = linear_sum_assignment(np.where(sub <= gate_m, sub, _GATED_OUT))
    keep = sub[rows, cols] <= gate_m
    pairs = np.column_stack([rows_in[rows[keep]], cols_in[cols[keep]]]).astype(np.int64)
    return CircleMatch(pairs, distance[pairs[:, 0], pairs[:, 1]], distance)
