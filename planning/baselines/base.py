"""What every baseline shares: terminal statuses, the walking capability and the d_min guard."""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from planning.angles import heading_to_paper_deg
from planning.config import PlannerConfig
from planning.direction import walking_capability
from planning.geometry import as_circles, min_clearance
from planning.navigator import BLOCKED, CIRCLING, MAX_CYCLES, REACHED, WALKING, CyclePlan


def blocked_directions(
    position: NDArray[np.float64],
    yaw: float,
    obstacles: NDArray[np.float64],
    directions: NDArray[np.float64],
    config: PlannerConfig,
    *,
    margin_m: float,
    view_m: float,
    ahead_m: float = np.inf,
) -> NDArray[np.float64]:
    """`(Q, K)` weight in [0, 1] with which each obstacle blocks each map direction (0 = free).

    VFH+'s enlargement γ = asin(R/d) for a round robot of radius R is "the ray passes within R
    of the obstacle's centre". With the paper's two-circle envelope, R depends on the direction:
    the envelope's half-extent across it plus r_o and a margin. The weight is VFH's
    a − b·d² (a = 1, b = 1/view²), d the distance to the obstacle's surface. Obstacles that
    begin farther along a ray than `ahead_m` (the target's distance) do not block it.
    """
    if len(obstacles) == 0:
        return np.zeros((0, len(directions)))
    rel = directions - yaw  # direction in the body frame
    local = np.array([[c.x, c.y, c.r] for c in config.robot_circles])
    # Half-extent of the envelope across each direction (m): max |offset × u| + r.
    across = np.max(
        np.abs(local[:, 0:1] * np.sin(rel)[None, :] - local[:, 1:2] * np.cos(rel)[None, :])
        + local[:, 2:3],
        axis=0,
    )
    dx = obstacles[:, 0:1] - position[0]
    dy = obstacles[:, 1:2] - position[1]
    along = dx * np.cos(directions)[None, :] + dy * np.sin(directions)[None, :]
    perp = np.abs(dx * np.sin(directions)[None, :] - dy * np.cos(directions)[None, :])
    reach = obstacles[:, 2:3] + across[None, :] + margin_m
    surface = np.maximum(np.hypot(dx, dy) - obstacles[:, 2:3], 0.0)
    hit = (perp < reach) & (along > 0.0) & (along - reach < ahead_m) & (surface < view_m)
    return np.where(hit, 1.0 - (surface / view_m) ** 2, 0.0)


@dataclass
class BaselineNavigator(ABC):
    """Cycle-by-cycle navigator; subclasses choose a map heading and a speed fraction.

    Shared with the paper's navigator: the walking capability |w(θ)| per plan cycle, n_T
    time-steps per cycle, the target tolerance, `max_cycles` and `circling` (no progress of
    `progress_m` over `circling_cycles`). With `guard` (the default) a cycle is cut before the
    first time-step that would come within d_min (eq. 4) of a seen obstacle, as the paper's
    navigator refuses such candidates; a cut to nothing means standing still for one cycle.
    """

    config: PlannerConfig
    target: NDArray[np.float64]
    max_cycles: int = 100
    guard: bool = True
    cycle: int = 0
    history: list[float] = field(default_factory=list)
    name: str = "baseline"

    def __post_init__(self) -> None:
        self.target = np.asarray(self.target, dtype=np.float64)

    @abstractmethod
    def heading(
        self, position: NDArray[np.float64], yaw: float, obstacles: NDArray[np.float64]
    ) -> tuple[float, float] | None:
        """Map heading (rad) and speed fraction in (0, 1], or None when nothing is free."""

    def step(
        self,
        position: NDArray[np.float64],
        yaw: float,
        obstacles: NDArray[np.float64],
    ) -> CyclePlan:
        """Decide the next plan cycle from the robot's map position and heading.

        Moving obstacles carry their velocities (`(M, 5)`: x, y, r, vx, vy at this moment).
        """
        position = np.asarray(position, dtype=np.float64)
        obstacles = as_circles(obstacles)
        cfg = self.config
        dt = cfg.cycle_s / cfg.n_t
        empty = np.zeros((0, 2))
        distance = float(np.hypot(*(self.target - position)))
        if distance <= cfg.target_tolerance_m:
            return CyclePlan(self.cycle, REACHED, self.name, None, self.target, empty, dt)
        if self.cycle >= self.max_cycles:
            return CyclePlan(self.cycle, MAX_CYCLES, self.name, None, self.target, empty, dt)
        self.history.append(distance)
        k = cfg.navigator.circling_cycles
        if len(self.history) > k and min(self.history[-k:]) > (
            min(self.history[:-k]) - cfg.navigator.progress_m
        ):
            reason = f"no progress of {cfg.navigator.progress_m} m in {k} cycles"
            return CyclePlan(
                self.cycle, CIRCLING, self.name, None, self.target, empty, dt, reason=reason
            )
        self.cycle += 1
        steps = self.walk(position, yaw, obstacles)
        reason = "" if len(steps) else "no safe step: standing for one cycle"
        return CyclePlan(
            self.cycle, WALKING, self.name, None, self.target, steps, dt,
            reason=reason, full_steps=cfg.n_t,
        )  # fmt: skip

    def walk(
        self, position: NDArray[np.float64], yaw: float, obstacles: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """Time-step positions, the heading re-decided at every time-step (a reactive planner
        runs fast; the obstacles are those seen at the cycle's start, moving ones predicted).

        Each time-step walks |w(θ)|·speed/n_T; the cycle ends at the target, when no direction
        is free, or (with the guard) before coming within d_min of an obstacle.
        """
        cfg = self.config
        dt = cfg.cycle_s / cfg.n_t
        steps = []
        p = position.copy()
        for k in range(cfg.n_t):
            seen = obstacles.copy()
            if seen.shape[1] >= 5:  # moving obstacles at this time-step
                seen[:, :2] += seen[:, 3:5] * dt * k
            choice = self.heading(p, yaw, seen)
            if choice is None:
                break
            heading, speed = choice
            reach = float(walking_capability(heading_to_paper_deg(heading, yaw), cfg)) * speed
            length = min(reach / cfg.n_t, float(np.hypot(*(self.target - p))))  # m
            nxt = p + length * np.array([np.cos(heading), np.sin(heading)])
            if self.guard and len(seen):
                if seen.shape[1] >= 5:
                    seen[:, :2] += seen[:, 3:5] * dt
                if min_clearance(nxt, yaw, seen, cfg) <= cfg.d_min:
                    break
            steps.append(nxt)
            p = nxt
            if float(np.hypot(*(self.target - p))) <= cfg.target_tolerance_m:
                break
        return np.array(steps, dtype=np.float64).reshape(-1, 2)


__all__ = ["BLOCKED", "BaselineNavigator", "blocked_directions"]
