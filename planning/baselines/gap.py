"""Follow-the-gap (Sezer & Gokasan, RAS 2012) over obstacle circles, for an omnidirectional walker.

1. Every obstacle within view blocks the beams passing within r_o + R(θ) + margin of its centre
   (R(θ): the two-circle envelope's half-extent across the beam).
2. The free angular gaps within ±fov/2 of the goal direction; the widest is chosen.
3. The heading blends the gap's centre and the goal: φ = (α/d_min·φ_gap + β·φ_goal) /
   (α/d_min + β), d_min the nearest obstacle's clearance (m): near obstacles favour the gap.
   If the blend leaves the gap, it is clipped to the gap's nearer border.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planning.baselines.base import BaselineNavigator, blocked_directions
from planning.geometry import min_clearance


@dataclass
class FollowTheGap(BaselineNavigator):
    """The widest gap toward the goal, blended with the goal direction."""

    name: str = "ftg"
    view_m: float = 3.0  # obstacles farther than this (surface distance, m) are not seen
    fov_deg: float = 180.0  # gaps are searched within ±fov/2 of the goal direction
    margin_m: float = 0.20  # beyond the robot's half-width (the paper's d_max)
    alpha: float = 1.0  # m: weight of the gap centre (divided by d_min)
    beta: float = 1.0  # weight of the goal direction
    resolution_deg: float = 1.0

    def heading(
        self, position: NDArray[np.float64], yaw: float, obstacles: NDArray[np.float64]
    ) -> tuple[float, float] | None:
        """The blended gap heading, full speed."""
        goal = float(np.arctan2(*(self.target - position)[::-1]))
        half = np.radians(self.fov_deg / 2.0)
        rel = np.radians(np.arange(-self.fov_deg / 2, self.fov_deg / 2 + 1e-9, self.resolution_deg))
        weights = blocked_directions(
            position, yaw, obstacles, goal + rel, self.config,
            margin_m=self.margin_m, view_m=self.view_m,
            ahead_m=float(np.hypot(*(self.target - position))),
        )  # fmt: skip
        blocked = (weights > 0.0).any(axis=0)  # beams relative to the goal direction
        if blocked.all():
            return None  # no gap toward the goal
        # Widest run of free beams.
        padded = np.concatenate([[True], blocked, [True]])
        edges = np.flatnonzero(np.diff(padded.astype(int)))
        starts, ends = edges[::2], edges[1::2] - 1  # inclusive free runs
        k = int(np.argmax(ends - starts))
        lo, hi = rel[starts[k]], rel[ends[k]]
        if not blocked.any() or (lo <= 0.0 <= hi and hi - lo >= half):
            return goal, 1.0  # the goal direction lies in a wide-open gap
        d_min = max(min_clearance(position, yaw, obstacles, self.config), 1e-2)
        centre = 0.5 * (lo + hi)
        phi = (self.alpha / d_min * centre) / (self.alpha / d_min + self.beta)
        phi = float(np.clip(phi, lo, hi))
        return goal + phi, 1.0
