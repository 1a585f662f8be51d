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
    return middles[free_points(middles, centres, reach)]


def free_points(
    points: NDArray[np.complex128], centres: NDArray[np.complex128], reach: NDArray[np.float64]
) -> NDArray[np.bool_]:
    """Whether each point lies outside every disc (exact)."""
    if len(points) == 0 or len(centres) == 0:
        return np.ones(len(points), dtype=bool)
    return np.all(np.abs(points[:, None] - centres[None, :]) > reach[None, :], axis=1)


def free_links(
    gates: NDArray[np.complex128],
    which: NDArray[np.int64],
    q: NDArray[np.complex128],
    centres: NDArray[np.complex128],
    reach: NDArray[np.float64],
    k: int = 48,
) -> NDArray[np.bool_]:
    """Whether each straight segment gates[which[i]]–q[i] keeps outside every disc (exact).

    Only a disc within its reach plus the longest segment of a gate can touch that gate's
    segments: each gate's `k` nearest discs are tested (all discs where more lie that near).
    """
    if len(q) == 0 or len(centres) == 0:
        return np.ones(len(q), dtype=bool)
    p = gates[which]
    bound = reach + float(np.abs(q - p).max())
    gap = np.abs(gates[:, None] - centres[None, :]) - bound[None, :]  # (G, D)
    k = min(k, len(centres))
    near = np.argpartition(gap, k - 1, axis=1)[:, :k] if k < len(centres) else (
        np.broadcast_to(np.arange(len(centres)), gap.shape))  # fmt: skip
    ok: NDArray[np.bool_] = ~np.asarray(
        _hits(p[:, None], q[:, None], centres[near[which]], reach[near[which]]).any(axis=1)
    )
    crowded = (gap < 0.0).sum(axis=1) > k  # more discs near this gate than were tested
    if crowded.any():
        many = crowded[which]
        ok[many] = ~_hits(p[many, None], q[many, None], centres[None, :],
                          reach[None, :]).any(axis=1)  # fmt: skip
    return ok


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
