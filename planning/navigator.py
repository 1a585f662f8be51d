"""Plan cycles until the target: the paper's optimiser, made safe and freed from local minima.

Where the paper's greedy optimiser (§3.2) makes progress, the navigator does exactly what it
does. Beyond the paper: eq. (4) is a hard constraint (no candidate that breaks d_min is walked;
none left → `blocked`); when no progress is made for `stuck_cycles` cycles, a route over the
circle map hands out sub-goals: each cycle walks straight to the farthest route point one cycle
reaches with d_min kept (the optimiser over the full circle when none is); no progress — along
the route once routing — over `circling_cycles` → `circling`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from planning.angles import heading_to_paper_deg
from planning.config import PlannerConfig
from planning.direction import Decision, choose_direction, walking_capability
from planning.geometry import as_circles, min_clearance, robot_circle_offsets
from planning.route import plan_route, point_along

WALKING = "walking"
REACHED = "reached"
BLOCKED = "blocked"
CIRCLING = "circling"
MAX_CYCLES = "max_cycles"
TERMINAL = (REACHED, BLOCKED, CIRCLING, MAX_CYCLES)

# When no full-length candidate is feasible, shorter cycles are tried before giving up.
_REACH_SCALES = (1.0, 0.5, 0.25)


@dataclass(frozen=True)
class CyclePlan:
    """What to walk in one plan cycle (or why not to)."""

    cycle: int
    status: str  # walking | reached | blocked | circling | max_cycles
    mode: str  # direct (the paper's optimiser) | route (sub-goals from the route)
    decision: Decision | None
    goal: NDArray[np.float64]  # what u_T pointed at: the target or a sub-goal
    steps: NDArray[np.float64]  # (n, 2) map positions after each walked time-step
    step_s: float  # duration of one time-step
    reason: str = ""
    full_steps: int = 15  # n_T: time-steps of a full cycle

    @property
    def distance_m(self) -> float:
        """Length walked in this cycle (metres)."""
        if len(self.steps) == 0 or self.decision is None:
            return 0.0
        reach = self.decision.reach_m[self.decision.index]  # metres in a full cycle
        return float(len(self.steps) * reach / self.full_steps)


@dataclass
class Navigator:
    """Cycle-by-cycle navigator toward a fixed target. Call `step` once per plan cycle."""

    config: PlannerConfig
    target: NDArray[np.float64]
    max_cycles: int = 100
    cycle: int = 0
    mode: str = "direct"
    history: list[float] = field(default_factory=list)  # distance to target at each cycle start
    route: NDArray[np.float64] | None = None
    _route_key: tuple[float, bytes] | None = None

    def __post_init__(self) -> None:
        self.target = np.asarray(self.target, dtype=np.float64)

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
        dt = self.config.cycle_s / self.config.n_t
        empty = np.zeros((0, 2))
        distance = float(np.hypot(*(self.target - position)))
        if distance <= self.config.target_tolerance_m:
            return CyclePlan(self.cycle, REACHED, self.mode, None, self.target, empty, dt)
        if self.cycle >= self.max_cycles:
            return CyclePlan(self.cycle, MAX_CYCLES, self.mode, None, self.target, empty, dt)
        static = (
            obstacles[np.hypot(obstacles[:, 3], obstacles[:, 4]) == 0.0]
            if obstacles.shape[1] >= 5
            else obstacles
        )
        if min_clearance(self.target, yaw, static, self.config) <= self.config.d_min:
            return CyclePlan(
                self.cycle,
                BLOCKED,
                self.mode,
                None,
                self.target,
                empty,
                dt,
                reason="the robot cannot stand at the target: an obstacle is within d_min of it",
            )
        nav = self.config.navigator
        if self.mode == "direct":
            self.history.append(distance)
            if nav.enabled and self._no_progress(nav.stuck_cycles):
                self.mode = "route"
                self.history = []  # progress is now measured along the route
        route = None
        if self.mode == "route":
            route, reason = self._route(position, yaw, obstacles)
            if route is None:
                return CyclePlan(
                    self.cycle, BLOCKED, self.mode, None, self.target, empty, dt, reason=reason
                )
            self.history.append(float(np.hypot(*np.diff(route, axis=0).T).sum()))
        if self._no_progress(nav.circling_cycles):
            return CyclePlan(
                self.cycle,
                CIRCLING,
                self.mode,
                None,
                self.target,
                empty,
                dt,
                reason=f"no progress of {nav.progress_m} m in {nav.circling_cycles} cycles",
            )

        goal = self.target
        decision = None
        if route is not None:
            goal, decision = self._follow(position, yaw, route, obstacles)
        if decision is None or decision.status == BLOCKED:
            grid = self._full_circle() if self.mode == "route" else None
            decision = self._decide(position, yaw, goal, obstacles, grid)
        if decision.status == BLOCKED:
            return CyclePlan(
                self.cycle,
                BLOCKED,
                self.mode,
                decision,
                goal,
                empty,
                dt,
                reason=(
                    "the robot already stands within d_min of an obstacle"
                    if min_clearance(position, yaw, obstacles, self.config) <= self.config.d_min
                    else "every candidate direction comes closer than d_min"
                ),
            )
        steps = self._walk(position, decision, goal)
        self.cycle += 1
        return CyclePlan(
            self.cycle, WALKING, self.mode, decision, goal, steps, dt, full_steps=self.config.n_t
        )

    def _no_progress(self, cycles: int) -> bool:
        """True when the best distance of the last `cycles` cycles is no better than before them."""
        if len(self.history) <= cycles:
            return False
        before = min(self.history[:-cycles])
        return min(self.history[-cycles:]) > before - self.config.navigator.progress_m

    def _full_circle(self) -> NDArray[np.float64]:
        spacing = self.config.navigator.route_candidates_deg
        return np.arange(0.0, 360.0, spacing)

    def _decide(
        self,
        position: NDArray[np.float64],
        yaw: float,
        goal: NDArray[np.float64],
        obstacles: NDArray[np.float64],
        grid: NDArray[np.float64] | None,
    ) -> Decision:
        """The paper's candidates; if all break d_min, the full circle; then shorter cycles."""
        grids: list[NDArray[np.float64] | None] = [grid] if grid is not None else [None]
        if self.config.navigator.enabled and grid is None:
            grids.append(self._full_circle())
        scales = _REACH_SCALES if self.config.navigator.enabled else (1.0,)
        decision = None
        for scale in scales:
            for g in grids:
                decision = choose_direction(
                    position, yaw, goal, obstacles, self.config, grid_deg=g, reach_scale=scale
                )
                if decision.status == "ok":
                    return decision
        if decision is None:  # the loop above runs at least once
            raise RuntimeError("navigator: no candidate grid was tried")
        return decision

    def _walk(
        self, position: NDArray[np.float64], decision: Decision, goal: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """Time-step positions along the chosen direction.

        Walking straight at the target, the cycle stops after the first time-step that takes
        the robot farther from it (this reproduces Table 2's short last cycle).
        """
        n_t = self.config.n_t
        step = decision.reach_m[decision.index] / n_t
        heading = decision.heading
        r = np.arange(1, n_t + 1)[:, None]
        steps = position[None, :] + r * step * np.array([np.cos(heading), np.sin(heading)])[None, :]
        if decision.toward_goal[decision.index] and np.array_equal(goal, self.target):
            d = np.hypot(*(steps - self.target).T)
            d_prev = np.concatenate([[np.hypot(*(position - self.target))], d[:-1]])
            farther = np.nonzero(d > d_prev)[0]
            if len(farther):
                steps = steps[: farther[0] + 1]
        return steps

    def _route(
        self, position: NDArray[np.float64], yaw: float, obstacles: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64] | None, str]:
        """A route to the target keeping d_min (plus a margin where there is room).

        While the obstacles stay the same and the robot stands on the last route, the rest of
        that route is reused instead of searching again.
        """
        nav = self.config.navigator
        key = (round(yaw, 9), obstacles.tobytes())
        if self.route is not None and self._route_key == key:
            gaps = np.hypot(*(self.route - position).T)
            nearest = int(np.argmin(gaps))
            if gaps[nearest] <= 2.0 * nav.route_resolution_m:
                self.route = np.vstack([position[None, :], self.route[nearest + 1 :]])
                if len(self.route) >= 2:
                    return self.route, ""
        offsets, radii = robot_circle_offsets(self.config, yaw)
        self._route_key = key
        # With the margin where there is room, else d_min; the wide area only at d_min.
        for clearance, widen in (
            (self.config.d_min + nav.route_margin_m, False),
            (self.config.d_min, True),
        ):
            self.route = plan_route(
                position,
                self.target,
                obstacles,
                offsets,
                radii,
                clearance=clearance,
                resolution=nav.route_resolution_m,
                widen=widen,
            )
            if self.route is not None:
                return self.route, ""
        return None, "no route to the target keeps d_min from the obstacles"

    def _follow(
        self,
        position: NDArray[np.float64],
        yaw: float,
        route: NDArray[np.float64],
        obstacles: NDArray[np.float64],
    ) -> tuple[NDArray[np.float64], Decision | None]:
        """The farthest route point one straight plan cycle reaches while keeping d_min.

        The cycle walks straight at it (u_T pointed at the sub-goal, its length cut to the
        sub-goal's distance); eq. (4) is checked over every time-step of that walk.
        """
        run = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(route, axis=0).T))])
        reach_max = float(max(m for _, m in self.config.walking_capability))
        ahead = np.nonzero(run <= reach_max * 1.5)[0][::-1]  # farthest first
        for k in ahead:
            goal = route[k]
            delta = goal - position
            distance = float(np.hypot(*delta))
            if distance < 1e-6:
                continue
            heading = float(np.arctan2(delta[1], delta[0]))
            reach = float(walking_capability(heading_to_paper_deg(heading, yaw), self.config))
            if distance > reach:
                continue
            decision = choose_direction(
                position,
                yaw,
                goal,
                obstacles,
                self.config,
                grid_deg=np.zeros(0),
                include_goal=True,
                reach_scale=distance / reach,
            )
            if decision.status == "ok":
                return goal, decision
        return point_along(route, self.config.navigator.lookahead_m), None


__all__ = [
    "BLOCKED",
    "CIRCLING",
    "MAX_CYCLES",
    "REACHED",
    "TERMINAL",
    "WALKING",
    "CyclePlan",
    "Navigator",
]
