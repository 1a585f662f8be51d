"""The paper's direction convention, converted in one place.

The paper measures walking directions from the robot's right side: 0° = right, 90° = forward,
180° = left (its ground frame has y forward). Inside octonav, directions are radians in base_link
(0 = forward, counter-clockwise positive) or in the map frame.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray


def paper_deg_to_base_link(paper_deg: ArrayLike) -> NDArray[np.float64]:
    """Paper direction (degrees, 90 = forward) → base_link direction (radians, 0 = forward)."""
    return np.radians(np.asarray(paper_deg, dtype=np.float64) - 90.0)


def base_link_to_paper_deg(angle_rad: ArrayLike) -> NDArray[np.float64]:
    """base_link direction (radians) → paper direction in degrees, wrapped to [0, 360)."""
    return np.mod(np.degrees(np.asarray(angle_rad, dtype=np.float64)) + 90.0, 360.0)


def paper_deg_to_heading(paper_deg: ArrayLike, yaw: float) -> NDArray[np.float64]:
    """Paper direction → map-frame heading (radians) for a robot with map yaw `yaw`."""
    return yaw + paper_deg_to_base_link(paper_deg)


def heading_to_paper_deg(heading: ArrayLike, yaw: float) -> NDArray[np.float64]:
    """Map-frame heading (radians) → paper direction (degrees, [0, 360)) for map yaw `yaw`."""
    return base_link_to_paper_deg(np.asarray(heading, dtype=np.float64) - yaw)


def fold_to_half_plane(paper_deg: ArrayLike) -> NDArray[np.float64]:
    """Map any paper direction onto [0, 180] by the body's fore-aft symmetry (backward = mirror)."""
    angle = np.mod(np.asarray(paper_deg, dtype=np.float64), 360.0)
    return np.where(angle > 180.0, 360.0 - angle, angle)
