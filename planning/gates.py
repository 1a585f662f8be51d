"""Gates: the narrow gaps between blocked discs that a coarse route grid cannot see.

At a fixed heading the robot (its envelope circles) is blocked inside one disc per robot
circle and obstacle: centre o − offset_k, radius r + r_k + clearance. Where two such discs
leave a gap narrower than the coarse grid can resolve, the gap's middle (on the line between
their centres, where the gap is narrowest) is a gate: an exact free point that the route's
graph gets as an extra node, linked by exactly free straight segments to the coarse cells and
gates around it. A door that only a fine grid would show costs a few nodes, not a fine grid.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree


def blocked_discs(
    obstacles: NDArray[np.float64],
    offsets: NDArray[np.complex128],
    radii: NDArray[np.float64],
    clearance: float,
) -> tuple[NDArray[np.complex128], NDArray[np.float64]]:
    """Centres (complex) and radii of the discs where the robot's position keeps less than
    `clearance` (eq. 1) from some obstacle."""
    centres = ((obstacles[None, :, 0] + 1j * obstacles[None, :, 1]) - offsets[:, None]).ravel()
    reach = (obstacles[None, :, 2] + radii[:, None]).ravel() + clearance
    return centres, reach


def find_gates(
    centres: NDArray[np.complex128],
    reach: NDArray[np.float64],
    width: float,
    maybe: Callable[[NDArray[np.complex128]], NDArray[np.bool_]] | None = None,
) -> NDArray[np.complex128]:
    """The middles of the gaps 0 < gap < `width` between two discs that no disc covers.

    `maybe`: a cheap test that rules out points (most middles lie deep inside other discs),
    before the exact one against every disc.
    """
    if len(centres) < 2:
        return np.zeros(0, dtype=np.complex128)
    tree = cKDTree(np.column_stack([centres.real, centres.imag]))
    pairs = tree.query_pairs(2.0 * float(reach.max()) + width, output_type="ndarray")
    if len(pairs) == 0:
        return np.zeros(0, dtype=np.complex128)
    a, b = pairs[:, 0], pairs[:, 1]
    span = centres[b] - centres[a]
    d = np.abs(span)
    gap = d - reach[a] - reach[b]
    keep = (gap > 0.0) & (gap < width)
    a, span, d, gap = a[keep], span[keep], d[keep], gap[keep]
    middles = centres[a] + (reach[a] + gap / 2.0) * span / d
    if maybe is not None:
        middles = middles[maybe(middles)]
    return middles[free_points(middles, centres, reach, tree)]


def free_points(
    points: NDArray[np.complex128],
    centres: NDArray[np.complex128],
    reach: NDArray[np.float64],
    tree: cKDTree | None = None,
) -> NDArray[np.bool_]:
    """Whether each point lies outside every disc (exact).

    With `tree` (a KD-tree of the centres), only the (point, disc) pairs it finds within the
    largest reach (and a margin for its rounding) are tested, exactly, instead of all of them.
    """
    if len(points) == 0 or len(centres) == 0:
        return np.ones(len(points), dtype=bool)
    if tree is None:
        return np.all(np.abs(points[:, None] - centres[None, :]) > reach[None, :], axis=1)
    # Most points lie inside one of their nearest discs: those are settled at once.
    xy = np.column_stack([points.real, points.imag])
    k = min(_NEAREST, len(centres))
    _, nearest = tree.query(xy, k=k)
    nearest = nearest.reshape(len(points), k)
    free = ~(np.abs(points[:, None] - centres[nearest]) <= reach[nearest]).any(axis=1)
    rest = np.nonzero(free)[0]
    if len(rest) == 0:
        return free
    near = cKDTree(xy[rest]).sparse_distance_matrix(
        tree, float(reach.max()) + 1e-6, output_type="ndarray"
    )
    i, j = near["i"], near["j"]
    inside = np.abs(points[rest[i]] - centres[j]) <= reach[j]
    free[rest] = np.bincount(i[inside], minlength=len(rest)) == 0
    return free


_NEAREST = 4  # discs tested first for each point in `free_points`


def free_links(
    gates: NDArray[np.complex128],
    which: NDArray[np.int64],
    q: NDArray[np.complex128],
    centres: NDArray[np.complex128],
    reach: NDArray[np.float64],
) -> NDArray[np.bool_]:
    """Whether each straight segment gates[which[i]]–q[i] keeps outside every disc (exact).

    Only a disc within its reach plus the longest segment of a gate can touch that gate's
    segments: each segment is tested against those discs of its gate alone (a flat list of
    segment–disc pairs: no padding to the most crowded gate, no test against every disc).
    """
    if len(q) == 0 or len(centres) == 0:
        return np.ones(len(q), dtype=bool)
    p = gates[which]
    longest = np.zeros(len(gates))
    np.maximum.at(longest, which, np.abs(q - p))
    # (gate, disc) pairs that may touch: every point of a segment lies within `longest` of
    # its gate, so a disc farther than reach + longest from the gate cannot come within reach.
    gi, dj = np.nonzero(
        np.abs(gates[:, None] - centres[None, :]) - reach[None, :] - longest[:, None] <= 0.0
    )
    count = np.bincount(gi, minlength=len(gates))
    first = np.cumsum(count) - count  # each gate's first pair (gi is sorted)
    per_segment = count[which]
    segment = np.repeat(np.arange(len(q)), per_segment)
    within = np.arange(len(segment)) - np.repeat(np.cumsum(per_segment) - per_segment,
                                                   per_segment)  # fmt: skip
    disc = dj[np.repeat(first[which], per_segment) + within]
    hit = _hits(p[segment], q[segment], centres[disc], reach[disc])
    return np.bincount(segment[hit], minlength=len(q)) == 0


def _hits(
    p: NDArray[np.complex128],
    q: NDArray[np.complex128],
    centres: NDArray[np.complex128],
    reach: NDArray[np.float64],
) -> NDArray[np.bool_]:
    """Whether segment p–q comes within reach of each centre (broadcast)."""
    seg = q - p
    length2 = np.maximum(np.abs(seg) ** 2, 1e-18)
    u = np.clip(((centres - p) * np.conj(seg)).real / length2, 0.0, 1.0)
    return np.asarray(np.abs(p + u * seg - centres) <= reach)
