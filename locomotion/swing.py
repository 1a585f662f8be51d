"""Time laws and the swing foot's semi-ellipse in the ground frame (paper Fig. 13)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


def cycloid(fraction: Array) -> Array:
    """Progress 0 -> 1 with zero velocity at both ends: s(f) = f - sin(2 pi f) / (2 pi)."""
    f = np.asarray(fraction, dtype=float)
    return f - np.sin(2.0 * np.pi * f) / (2.0 * np.pi)


def semi_ellipse(start: Array, end: Array, lift_m: float, fraction: Array) -> Array:
    """Swing path (T, N, 3) of feet from `start` to `end` (N, 2) on the ground, lifted `lift_m`.

    The foot runs round the upper half of the ellipse whose major axis is the stride and whose
    semi-minor axis is the lift height: theta = pi * cycloid(f), horizontal progress
    (1 - cos theta) / 2, height lift * sin theta. It leaves and lands with zero velocity.
    """
    theta = np.pi * cycloid(fraction)[:, None]  # (T, 1), rad
    progress = 0.5 * (1.0 - np.cos(theta))
    xy = start[None] + progress[..., None] * (end - start)[None]  # (T, N, 2)
    z = lift_m * np.sin(theta)  # (T, 1), m above the ground
    return np.concatenate([xy, np.broadcast_to(z[..., None], xy.shape[:2] + (1,))], axis=-1)
