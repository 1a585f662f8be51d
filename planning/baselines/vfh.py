"""VFH+ (Ulrich & Borenstein, ICRA 1998) over obstacle circles, for an omnidirectional walker.

1. Primary polar histogram: each obstacle within the window adds m = a − b·d² (d: distance to
   its surface, m) to every sector whose ray passes within r_o + R(θ) + d_s of its centre
   (VFH+'s enlargement; R(θ) is the two-circle envelope's half-extent across θ).
2. Binary histogram with hysteresis thresholds τ_low < τ_high.
3. (The masked histogram models a car's turning radius; a hexapod walks in any direction
   without turning, so every sector stays reachable.)
4. Candidate directions from each free valley: its centre if narrow, else its two borders
   moved s_max/2 inwards, plus the target sector if it lies inside.
5. The candidate minimising g = μ1·Δ(c, target) + μ2·Δ(c, body axis) + μ3·Δ(c, previous) wins;
   the speed falls with the chosen sector's obstacle density, v = v_max·(1 − min(H, h_m)/h_m).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planning.baselines.base import BaselineNavigator, blocked_directions


def angle_diff(a: NDArray[np.float64] | float, b: float) -> NDArray[np.float64]:
    """Smallest absolute angle between headings (rad)."""
    return np.abs(np.angle(np.exp(1j * (np.asarray(a) - b))))


def free_valleys(blocked: NDArray[np.bool_]) -> list[tuple[int, int]]:
    """Runs of free sectors on the circle as (first, length); the whole circle if all free."""
    n = len(blocked)
    if not blocked.any():
        return [(0, n)]
    start = int(np.argmax(blocked))  # begin the scan at a blocked sector
    valleys, run_start, length = [], None, 0
    for i in range(1, n + 1):
        k = (start + i) % n
        if not blocked[k]:
            if run_start is None:
                run_start, length = k, 0
            length += 1
        elif run_start is not None:
            valleys.append((run_start, length))
            run_start = None
    if run_start is not None:
        valleys.append((run_start, length))
    return valleys


@dataclass
class VfhPlus(BaselineNavigator):
    """VFH+ with the paper's walking capability; sectors of `sector_deg`, map frame."""

    name: str = "vfh+"
    sector_deg: float = 5.0
    window_m: float = 3.0  # obstacles farther than this (surface distance) are not counted
    safety_m: float = 0.20  # d_s, beyond the robot's half-width (the paper's d_max)
    tau_low: float = 0.3
    tau_high: float = 0.6
    wide_sectors: int = 16  # s_max: a valley wider than this is "wide"
    mu: tuple[float, float, float] = (5.0, 1.0, 2.0)  # target, body axis, previous direction
    h_m: float = 2.0  # density at which the speed would fall to zero
    min_speed: float = 0.3  # speed fraction floor (a hexapod can creep)
    _previous: float | None = None
    _binary: NDArray[np.bool_] | None = None
    _yaw: float = 0.0

    def histogram(
        self, position: NDArray[np.float64], obstacles: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """Primary polar histogram: obstacle density per sector."""
        n = int(round(360.0 / self.sector_deg))
        centres = np.radians(np.arange(n) * self.sector_deg)
        weights = blocked_directions(
            position, self._yaw, obstacles, centres, self.config,
            margin_m=self.safety_m, view_m=self.window_m,
            ahead_m=float(np.hypot(*(self.target - position))),
        )  # fmt: skip
        return weights.sum(axis=0)

    def heading(
        self, position: NDArray[np.float64], yaw: float, obstacles: NDArray[np.float64]
    ) -> tuple[float, float] | None:
        """The VFH+ steering direction and its speed fraction."""
        self._yaw = yaw
        hist = self.histogram(position, obstacles)
        n = len(hist)
        binary = hist > self.tau_high
        if self._binary is not None:  # hysteresis: in between keeps the previous value
            between = (hist >= self.tau_low) & (hist <= self.tau_high)
            binary = np.where(between, self._binary, binary)
        self._binary = binary
        sector = np.radians(self.sector_deg)
        goal = float(np.arctan2(*(self.target - position)[::-1]))
        k_t = int(round(goal / sector)) % n
        candidates = []
        for first, length in free_valleys(binary):
            if length >= n:
                candidates.append(goal)
                continue
            if length <= self.wide_sectors:
                candidates.append((first + (length - 1) / 2.0) * sector)
                continue
            half = self.wide_sectors / 2.0
            candidates += [(first + half) * sector, (first + length - 1 - half) * sector]
            if (k_t - first) % n < length:
                candidates.append(goal)
        if not candidates:
            return None
        c = np.array(candidates)
        previous = goal if self._previous is None else self._previous
        cost = (
            self.mu[0] * angle_diff(c, goal)
            + self.mu[1] * angle_diff(c, yaw)
            + self.mu[2] * angle_diff(c, previous)
        )
        best = float(c[int(np.argmin(cost))])
        self._previous = best
        density = hist[int(round(best / sector)) % n]
        speed = max(self.min_speed, 1.0 - min(density, self.h_m) / self.h_m)
        return best, speed
