"""The foot workspace annulus omega_min <= d(foot, L) <= omega_max (eqs. 10-12, 16-18)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


def in_annulus(rel_xy: Array, omega_min: float, omega_max: float, *, tol: float = 1e-9) -> Array:
    """Boolean (...,) whether hip-relative foot positions (..., 2) lie in the annulus."""
    d = np.linalg.norm(rel_xy, axis=-1)
    return (d >= omega_min - tol) & (d <= omega_max + tol)


def max_travel_in_annulus(
    rel_xy: Array, direction: Array, omega_min: float, omega_max: float
) -> Array:
    """Per foot (N,): largest t >= 0 keeping rel + s*direction in the annulus for all s in [0, t].

    rel_xy (N, 2) hip-relative positions, direction (2,) unit vector. |r(t)|^2 = |r|^2 + 2bt + t^2.
    A foot that starts outside the annulus gets -inf.
    """
    r2 = np.einsum("ni,ni->n", rel_xy, rel_xy)
    b = rel_xy @ direction
    inside = in_annulus(rel_xy, omega_min, omega_max)
    # Outer circle: the forward root of t^2 + 2bt + (|r|^2 - omega_max^2) = 0.
    t_out = -b + np.sqrt(np.maximum(b * b - r2 + omega_max**2, 0.0))
    # Inner circle: forbidden between the roots; it stops the foot only if still ahead (t1 >= 0).
    disc_in = b * b - r2 + omega_min**2
    t1 = -b - np.sqrt(np.maximum(disc_in, 0.0))
    blocks = (disc_in > 0.0) & (t1 >= -1e-12)
    t_in = np.where(blocks, np.maximum(t1, 0.0), np.inf)
    return np.where(inside, np.minimum(t_out, t_in), -np.inf)


def farthest_in_annulus(
    rel_xy: Array, direction: Array, omega_min: float, omega_max: float
) -> Array:
    """Per point (N,): largest t with rel + t*direction in the annulus (the far outer crossing).

    Points whose line misses the outer circle get -inf.
    """
    r2 = np.einsum("ni,ni->n", rel_xy, rel_xy)
    b = rel_xy @ direction
    disc = b * b - r2 + omega_max**2
    t = -b + np.sqrt(np.maximum(disc, 0.0))
    return np.where(disc >= 0.0, t, -np.inf)
