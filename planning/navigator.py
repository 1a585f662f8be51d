"""Plan cycles until the target: the paper's optimiser, made safe and freed from local minima.

Where the paper's greedy optimiser (§3.2) makes progress, the navigator does exactly what it
does. Beyond the paper: eq. (4) is a hard constraint (no candidate that breaks d_min is walked).
A route over the circle map of the static obstacles (for the robot's footprint at its fixed
heading) takes over when no progress is made for `stuck_cycles` cycles, when every candidate
breaks d_min, or when the straight line to the target is blocked and the way round is over
`detour_ratio` times the distance (a trap the greedy steps would walk into). It hands out
sub-goals: each cycle walks straight to the farthest route point one cycle reaches with d_min
kept, which cuts the corners the footprint allows. `blocked` only when no such route exists
(or the target stands within d_min), with the reason. Moving obstacles are predicted at
constant velocity over the cycle and the next one (the robot standing at its end): a walk that
a mover would come within d_min of is not taken; the navigator then waits, sidesteps or backs
off (whichever keeps it clear), and such cycles do not count as lack of progress. No progress
— along the route once routing — over `circling_cycles` → `circling`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from planning.angles import heading_to_paper_deg
from planning.config import PlannerConfig
from planning.direction import (
    Decision,
    choose_direction,
    direction_term,
    penalty,
    walking_capability,
)
from planning.geometry import as_circles, body_reach, min_clearance, min_gap, robot_circle_offsets
from planning.movers import evade, mover_gap, safe_choice, split_movers
from planning.route import RouteField, point_along, resample, route_field

WALKING = "walking"
REACHED = "reached"
BLOCKED = "blocked"
CIRCLING = "circling"
MAX_CYCLES = "max_cycles"
TERMINAL = (REACHED, BLOCKED, CIRCLING, MAX_CYCLES)

# When no full-length candidate is feasible, shorter cycles are tried before giving up.
_REACH_SCALES = (1.0, 0.5, 0.25)
# Sub-goals are tried every this many metres along the route.
_SUBGOAL_SPACING_M = 0.1
# The route keeps this much more than d_min (m): the grid's tolerance for straight walks.
ROUTE_SPARE_M = 0.01
# The route's coarse grid (m); the fine one is `route_resolution_m`.
_COARSE_M = 0.2
# Circles moved by no more than this (m) are the same map: the route field is kept.
_MAP_NOISE_M = 0.02
# A robot within this distance of its last route keeps the route (m).
_ON_ROUTE_M = 0.3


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
    _route_key: tuple[float, NDArray[np.float64]] | None = None  # what the field was made for
    _field: RouteField | None = None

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
        static, movers = split_movers(obstacles)

        def stop(status: str, reason: str, decision: Decision | None = None) -> CyclePlan:
            return CyclePlan(
                self.cycle, status, self.mode, decision, self.target, empty, dt, reason=reason
            )

        if min_clearance(self.target, yaw, static, self.config) <= self.config.d_min:
            return stop(
                BLOCKED, "the robot cannot stand at the target: an obstacle is within d_min of it"
            )
        nav = self.config.navigator
        decision = None
        goal = self.target
        if self.mode == "direct" and nav.enabled and nav.detour_ratio > 0.0:
            # Known obstacles: the field answers at once; new ones: only a blocked line asks.
            known = _same_map(self._route_key, yaw, static)
            if known or _line_blocked(position, self.target, yaw, static, self.config):
                field = self._route_field(position, yaw, static)
                if field is None:
                    return stop(BLOCKED, self._no_route(position, yaw, static))
                if field.length_from(position) > nav.detour_ratio * distance:
                    self.mode = "route"  # the way round is long: greedy steps lead into a trap
                    self.history = []
        if self.mode == "direct":
            self.history.append(distance)
            if nav.enabled and self._no_progress(nav.stuck_cycles):
                self.mode = "route"
                self.history = []  # progress is now measured along the route
            else:
                decision = self._decide(position, yaw, goal, obstacles, None)
                if decision.status == BLOCKED and len(movers):
                    decision = self._decide(position, yaw, goal, static, None)
                if decision.status == BLOCKED and nav.enabled:
                    self.mode = "route"  # every candidate breaks d_min: look for a way out
                    self.history = []
                    decision = None
        if self.mode == "route":
            route, _ = self._route(position, yaw, static)
            if route is None:
                return stop(BLOCKED, self._no_route(position, yaw, static))
            self.history.append(float(np.hypot(*np.diff(route, axis=0).T).sum()))
        if self._no_progress(nav.circling_cycles):
            return stop(
                CIRCLING, f"no progress of {nav.progress_m} m in {nav.circling_cycles} cycles"
            )
        if self.mode == "route":
            goal, decision = self._follow(position, yaw, self.route, static, movers)
            if decision is None and self._field is not None:
                # The reused route's first leg is not walkable from here: read a fresh one
                # off the field (via the robot's own grid cell).
                fresh = self._field.route_from(position)
                if fresh is not None:
                    self.route = fresh
                    goal, decision = self._follow(position, yaw, fresh, static, movers)
            if decision is None:
                decision = self._decide(position, yaw, goal, static, self._full_circle())
        if decision is None:
            raise RuntimeError("no decision was made")  # unreachable: every branch decides
        waiting = dodged = False
        if len(movers) and decision.status == "ok":
            safe = safe_choice(position, yaw, decision, movers, self.config)
            if safe is None:
                # Nothing walked toward the goal keeps clear of the movers: wait, or sidestep
                # or back off (whatever keeps the most room), keeping d_min from the rest.
                decision, waiting = evade(
                    position, yaw, goal, static, movers, self.config, self._full_circle(),
                    lambda: self._decide(position, yaw, goal, static, self._full_circle()),
                )  # fmt: skip
                dodged = True
            else:
                dodged = safe.index != decision.index
                decision = safe
        if decision.status == BLOCKED:
            return stop(
                BLOCKED,
                "the robot already stands within d_min of an obstacle"
                if min_clearance(position, yaw, static, self.config) <= self.config.d_min
                else "every candidate direction comes closer than d_min",
                decision,
            )
        if dodged and self.history:
            self.history.pop()  # a cycle spent on a mover is not a lack of progress
        self.cycle += 1
        if waiting:
            return CyclePlan(
                self.cycle, WALKING, self.mode, decision, goal, empty, dt,
                reason="waiting for a moving obstacle to pass", full_steps=self.config.n_t,
            )  # fmt: skip
        steps = self._walk(position, decision, goal)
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
        self, position: NDArray[np.float64], yaw: float, static: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64] | None, str]:
        """A route to the target around the static obstacles, keeping d_min (plus a margin
        where that costs little).

        While the static obstacles stay the same, the rest of the last route is reused while
        the robot stands near it, and a new one is read off the same route field otherwise.
        """
        field = self._route_field(position, yaw, static)
        if field is None:
            self.route = None
            return None, (
                "no route to the target keeps d_min from the obstacles"
                " for the robot's footprint at its heading"
            )
        if self.route is not None and len(self.route) >= 2:
            rest = _rest_of_route(self.route, position)
            if rest is not None:
                self.route = rest
                return self.route, ""
        self.route = field.route_from(position)
        if self.route is None:  # the robot left the field's reach: search from here
            self._route_key = None
            field = self._route_field(position, yaw, static)
            self.route = None if field is None else field.route_from(position)
        if self.route is None:
            return None, "no route to the target from here keeps d_min from the obstacles"
        return self.route, ""

    def _no_route(
        self, position: NDArray[np.float64], yaw: float, static: NDArray[np.float64]
    ) -> str:
        """Why no route exists."""
        reason = (
            "no route to the target keeps d_min from the obstacles"
            " for the robot's footprint at its heading"
        )
        if min_clearance(position, yaw, static, self.config) <= self.config.d_min:
            return f"the robot already stands within d_min of an obstacle; {reason}"
        return reason

    def _route_field(
        self, position: NDArray[np.float64], yaw: float, static: NDArray[np.float64]
    ) -> RouteField | None:
        """The route field of these static obstacles (searched once while they stay, or move
        by no more than perception noise: `_MAP_NOISE_M`)."""
        if _same_map(self._route_key, yaw, static):
            if self._field is None or np.isfinite(self._field.length_from(position)):
                return self._field
        nav = self.config.navigator
        offsets, radii = robot_circle_offsets(self.config, yaw)
        self._route_key = (round(yaw, 9), static[:, :3].copy())
        self.route = None
        # d_min kept (and ROUTE_SPARE: a straight walk between grid cells that keep exactly
        # d_min may dip below it by millimetres); the margin beyond kept where that costs little.
        self._field = route_field(
            position,
            self.target,
            static[:, :3],
            offsets,
            radii,
            clearance=self.config.d_min + ROUTE_SPARE_M,
            resolution=nav.route_resolution_m,
            coarse=_COARSE_M,
            prefer=nav.route_margin_m,
        )
        return self._field

    def _follow(
        self,
        position: NDArray[np.float64],
        yaw: float,
        route: NDArray[np.float64] | None,
        static: NDArray[np.float64],
        movers: NDArray[np.float64],
    ) -> tuple[NDArray[np.float64], Decision | None]:
        """The farthest route point one straight plan cycle reaches while keeping d_min.

        The cycle walks straight at it (u_T pointed at the sub-goal, its length cut to the
        sub-goal's distance); eq. (4) is checked over every time-step of that walk against the
        static obstacles, and the movers over this cycle and the stand after it. All route
        points within reach are checked at once.
        """
        if route is None:
            return self.target, None
        cfg = self.config
        points = resample(route, _SUBGOAL_SPACING_M)
        run = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(points, axis=0).T))])
        reach_max = float(max(m for _, m in cfg.walking_capability))
        points = points[(run <= reach_max * 1.5) & (run > 0.0)]
        delta = points - position[None, :]
        distance = np.hypot(delta[:, 0], delta[:, 1])
        headings = np.arctan2(delta[:, 1], delta[:, 0])
        reach = walking_capability(heading_to_paper_deg(headings, yaw), cfg)
        ok = (distance > 1e-6) & (distance <= reach)
        points, delta, distance, reach = points[ok], delta[ok], distance[ok], reach[ok]
        headings = headings[ok]
        if len(points) == 0:
            return point_along(route, cfg.navigator.lookahead_m), None
        steps = np.arange(1, cfg.n_t + 1, dtype=np.float64) / cfg.n_t
        walks = position[None, None, :] + steps[None, :, None] * delta[:, None, :]  # (K, n_t, 2)
        near = static[
            np.hypot(static[:, 0] - position[0], static[:, 1] - position[1]) - static[:, 2]
            < reach_max * 1.5 + body_reach(cfg) + cfg.d_max
        ]
        # Eq. (1) over every walk, time-step, robot circle and obstacle at once: the smallest
        # distance (eq. 4) and the penalty sum (eq. 5) — the paper's optimiser with u_T as its
        # only candidate, for every sub-goal in one pass instead of one call each.
        offsets, radii = robot_circle_offsets(cfg, yaw)
        if len(near):
            centres = (walks[..., 0] + 1j * walks[..., 1])[:, :, None, None] + offsets[:, None]
            d = np.abs(centres - (near[:, 0] + 1j * near[:, 1])) - radii[:, None] - near[:, 2]
            gap = d.min(axis=(1, 2, 3))
            pen = penalty(d, cfg.d_min, cfg.d_max, cfg.penalty).sum(axis=(1, 2, 3))
        else:
            gap, pen = np.full(len(points), np.inf), np.zeros(len(points))
        clear = gap > cfg.d_min
        if len(movers):
            clear &= mover_gap(walks, movers, yaw, cfg) > cfg.d_min
        if clear.any():
            k = int(np.nonzero(clear)[0][-1])  # the farthest
            toward = direction_term(np.ones(1), distance[k : k + 1], cfg.direction_term)
            decision = Decision(
                "ok", 0, heading_to_paper_deg(headings[k : k + 1], yaw), headings[k : k + 1],
                distance[k : k + 1], toward + pen[k], np.ones(1, dtype=bool), gap[k : k + 1],
                np.ones(1, dtype=bool),
            )  # fmt: skip
            return points[k], decision
        return point_along(route, cfg.navigator.lookahead_m), None


def _rest_of_route(
    route: NDArray[np.float64], position: NDArray[np.float64]
) -> NDArray[np.float64] | None:
    """The route from the robot's projection onto it, or None when the robot has left it."""
    a, b = route[:-1], route[1:]
    ab = b - a
    length2 = np.maximum((ab**2).sum(axis=1), 1e-12)
    u = np.clip(((position - a) * ab).sum(axis=1) / length2, 0.0, 1.0)
    foot = a + u[:, None] * ab
    gap = np.hypot(*(foot - position).T)
    k = int(np.argmin(gap))
    if gap[k] > _ON_ROUTE_M:
        return None
    return np.vstack([position[None, :], route[k + 1 :]])


def _same_map(
    known: tuple[float, NDArray[np.float64]] | None, yaw: float, static: NDArray[np.float64]
) -> bool:
    """Whether a route field made for `known` (heading, circles) serves these static circles:
    the same heading, as many circles, each within `_MAP_NOISE_M` (centre and radius) of its
    own known one. Walks are checked exactly against the circles of each cycle all the same;
    this only spares a new search for a map that hardly changed."""
    if known is None or known[0] != round(yaw, 9) or len(known[1]) != len(static):
        return False
    circles = static[:, :3]
    if len(circles) == 0 or np.array_equal(known[1], circles):
        return True
    gap, match = cKDTree(known[1][:, :2]).query(circles[:, :2])
    return bool(
        np.all(gap <= _MAP_NOISE_M)
        and np.all(np.abs(known[1][match, 2] - circles[:, 2]) <= _MAP_NOISE_M)
        and len(np.unique(match)) == len(match)
    )


def _line_blocked(
    position: NDArray[np.float64],
    target: NDArray[np.float64],
    yaw: float,
    static: NDArray[np.float64],
    config: PlannerConfig,
) -> bool:
    """True when the footprint, slid straight to the target, comes within d_min of an obstacle."""
    if len(static) == 0:
        return False
    delta = target - position
    n = max(2, int(np.ceil(np.hypot(*delta) / _SUBGOAL_SPACING_M)) + 1)
    line = position[None, :] + np.linspace(0.0, 1.0, n)[:, None] * delta[None, :]
    # Only obstacles near the segment's box can touch it.
    pad = body_reach(config) + config.d_min + static[:, 2]
    lo, hi = np.minimum(position, target), np.maximum(position, target)
    near = static[np.all((static[:, :2] > lo - pad[:, None]) & (static[:, :2] < hi + pad[:, None]),
                         axis=1)]  # fmt: skip
    return bool(min_gap(line[None, 1:], None, near, config, yaw)[0] <= config.d_min)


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
