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

import copy
import math
from dataclasses import dataclass, field
from typing import Any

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
)
from planning.geometry import as_circles, body_reach, min_clearance, min_gap, robot_circle_offsets
from planning.movers import candidate_walks, evade, mover_gap, safe_choice, split_movers
from planning.route import RouteField, Search, fractions, point_along, route_search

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
# Route search work per plan cycle (`planning.route.Search` units, about a microsecond each on
# a quiet machine): a search that needs more goes on over the next cycles, so that no plan
# cycle's decision waits for a whole search (issue 18.4: ≤ 5 ms each).
SEARCH_WORK_PER_CYCLE = 500.0
# A search's first decision does none of it (0): it walks the paper's optimiser while the search
# runs between cycles (`Navigator.advance_search`), so that no decision waits for a search and
# the paper's experiments walk from their first cycle on (issue 18.4). inf: all at once.
SEARCH_WORK_FIRST_CYCLE = 0.0
# A route read off a finished field between cycles, for where the robot will stand at the next
# decision, serves a robot that stands within this of that place (m).
_READY_M = 0.05
# After a search that took more than this share of a cycle's budget, its route is read (and
# followed) in the next cycle.
_HAND_OVER = 0.5
# What `_route_field` answers while a search is still going on.
PENDING = "pending"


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
    # A search spread over cycles: what it is for, its stages, the next stage's work.
    _search: _PendingSearch | None = None
    _search_next: float | None = None
    search_budget: float = SEARCH_WORK_PER_CYCLE  # inf: every search in one cycle
    first_search_budget: float = SEARCH_WORK_FIRST_CYCLE
    _search_spent: float = 0.0  # search work done in this cycle
    # advance_search was called since the last decision: the search goes on between cycles,
    # so a decision leaves it to them.
    _background: bool = False
    # Where the robot will stand at the next decision (the end of this cycle's walk), and a
    # route read off the field from there between cycles: ((x, y), route or None), dropped
    # whenever a new field is installed.
    _expected: NDArray[np.float64] | None = None
    _circle: tuple[float, NDArray[np.float64]] | None = None  # `_full_circle`'s
    _ready: tuple[tuple[float, float], NDArray[np.float64] | None] | None = None
    _read_now: bool = False  # this cycle's route was read off the field at this position
    # (field, x, y, length): the field itself, not its id, so that a copy of the navigator
    # (with its field copied) keeps what was worked out between cycles.
    _length_memo: tuple[RouteField, float, float, float] | None = None
    _target_memo: tuple[tuple[float, bytes], float] | None = None
    _constants: (
        tuple[float, float, NDArray[np.float64], tuple[NDArray[np.float64], NDArray[np.float64]]]
        | None
    ) = None

    def __post_init__(self) -> None:
        self.target = np.asarray(self.target, dtype=np.float64)

    def __deepcopy__(self, memo: dict[int, object]) -> Navigator:
        # The config is frozen: a copy shares it (and with it every per-config cache:
        # `choose_direction`'s grid tables, the robot circles), the rest is copied.
        twin = object.__new__(Navigator)
        memo[id(self)] = twin
        memo[id(self.config)] = self.config
        for name, value in self.__dict__.items():
            setattr(twin, name, copy.deepcopy(value, memo))
        return twin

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
        self._search_spent = 0.0
        self._read_now = False
        background, self._background = self._background, False
        plan = self._step(position, yaw, obstacles, background)
        # Where the next decision will find the robot (the walk's end), so that the route it
        # may need can be read off the field between cycles.
        walking = plan.status == WALKING
        self._expected = (plan.steps[-1] if len(plan.steps) else position) if walking else None
        return plan

    def _step(
        self,
        position: NDArray[np.float64],
        yaw: float,
        obstacles: NDArray[np.float64],
        background: bool,
    ) -> CyclePlan:
        """`step`'s decision; `background`: the pending search went on between cycles."""
        dt = self.config.cycle_s / self.config.n_t
        empty = np.zeros((0, 2))
        distance = math.hypot(self.target[0] - position[0], self.target[1] - position[1])
        if distance <= self.config.target_tolerance_m:
            return CyclePlan(self.cycle, REACHED, self.mode, None, self.target, empty, dt)
        if self.cycle >= self.max_cycles:
            return CyclePlan(self.cycle, MAX_CYCLES, self.mode, None, self.target, empty, dt)
        static, movers = split_movers(obstacles)

        def stop(status: str, reason: str, decision: Decision | None = None) -> CyclePlan:
            return CyclePlan(
                self.cycle, status, self.mode, decision, self.target, empty, dt, reason=reason
            )

        if self._target_clearance(yaw, static) <= self.config.d_min:
            return stop(
                BLOCKED, "the robot cannot stand at the target: an obstacle is within d_min of it"
            )
        nav = self.config.navigator
        decision = full = None
        followed = False
        goal = self.target
        if self.mode == "direct" and nav.enabled and nav.detour_ratio > 0.0:
            # Known obstacles: the field answers at once; new ones: only a blocked line asks.
            known = _same_map(self._route_key, yaw, static) or self._search is not None
            if known or _line_blocked(position, self.target, yaw, static, self.config):
                field = self._route_field(position, yaw, static, self._share(background))
                if field == PENDING and self._too_close(position, yaw, static):
                    # The robot must not stand where it is: the whole search now.
                    field = self._route_field(position, yaw, static)
                if field is None:
                    return stop(BLOCKED, self._no_route(position, yaw, static))
                if (
                    field == PENDING
                    and self._search is not None
                    and (
                        self._search.seen > 1
                        or _crowded_line(position, self.target, static, self.config)
                    )
                ):
                    # The robot stands while the search goes on (a cycle or a few): walking
                    # the greedy optimiser meanwhile could lead it into the trap the check is
                    # for. Where only a few obstacles stand across the straight way (the
                    # paper's experiments: 1-3), the search's first decision walks the
                    # paper's optimiser instead, as it will where the detour is short; the
                    # search runs between cycles meanwhile.
                    return self._hold(position, yaw, static, movers)
                if isinstance(field, RouteField) and (
                    self._length_from(field, position) > nav.detour_ratio * distance
                ):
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
                if nav.enabled and self._no_progress(1):
                    # Progress is stalling: the route this may soon need is searched between
                    # cycles from now on (ready when `stuck_cycles` is reached).
                    if self._search is None and not _same_map(self._route_key, yaw, static):
                        self._start_search(position, yaw, static)
                if decision.status == BLOCKED and nav.enabled:
                    self.mode = "route"  # every candidate breaks d_min: look for a way out
                    self.history = []
                    decision = None
        if self.mode == "route":
            route, reason = self._route(position, yaw, static, background)
            if route is None and reason == PENDING and self._too_close(position, yaw, static):
                self._route_field(position, yaw, static)  # must not stand here: search now
                route, reason = self._route(position, yaw, static)
            if route is None and reason == PENDING:
                return self._hold(position, yaw, static, movers)
            if route is None:
                return stop(BLOCKED, self._no_route(position, yaw, static))
            self.history.append(_length(route))
        if self._no_progress(nav.circling_cycles):
            return stop(
                CIRCLING, f"no progress of {nav.progress_m} m in {nav.circling_cycles} cycles"
            )
        if self.mode == "route":
            goal, decision = self._follow(position, yaw, self.route, static, movers)
            if decision is None and self._field is not None and not self._read_now:
                # The reused route's first leg is not walkable from here: read a fresh one
                # off the field (via the robot's own grid cell).
                fresh = self._read_route(self._field, position)
                if fresh is not None:
                    self.route = fresh
                    goal, decision = self._follow(position, yaw, fresh, static, movers)
            # A sub-goal's walk was checked against the movers already (`_follow`).
            followed = decision is not None
            if decision is None:
                # The full circle toward the route point (at full reach: kept for `evade`,
                # which would work it out again), then shorter cycles.
                full = choose_direction(position, yaw, goal, static, self.config,
                                        grid_deg=self._full_circle())  # fmt: skip
                decision = full if full.status == "ok" else self._decide(
                    position, yaw, goal, static, self._full_circle()
                )  # fmt: skip
        if decision is None:
            raise RuntimeError("no decision was made")  # unreachable: every branch decides
        waiting = dodged = False
        if len(movers) and decision.status == "ok" and not followed:
            gap = mover_gap(
                candidate_walks(position, decision, self.config), movers, yaw, self.config
            )
            safe = safe_choice(position, yaw, decision, movers, self.config, gap)
            if safe is None:
                # Nothing walked toward the goal keeps clear of the movers: wait, or sidestep
                # or back off (whatever keeps the most room), keeping d_min from the rest.
                decision, waiting = evade(
                    position, yaw, goal, static, movers, self.config, self._full_circle(),
                    lambda: self._decide(position, yaw, goal, static, self._full_circle()),
                    known=full, known_gap=gap if decision is full else None,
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
        if self._circle is None or self._circle[0] != spacing:
            circle = np.arange(0.0, 360.0, spacing)
            circle.flags.writeable = False
            self._circle = (spacing, circle)
        return self._circle[1]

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
        step = float(decision.reach_m[decision.index]) / n_t
        heading = decision.heading
        r = _counts(n_t)
        steps = position[None, :] + r * step * np.array([math.cos(heading), math.sin(heading)])
        if decision.toward_goal[decision.index] and np.array_equal(goal, self.target):
            tx, ty = float(self.target[0]), float(self.target[1])
            before = math.hypot(float(position[0]) - tx, float(position[1]) - ty)
            for i, (x, y) in enumerate(steps.tolist()):
                now = math.hypot(x - tx, y - ty)
                if now > before:
                    return steps[: i + 1]
                before = now
        return steps

    def _route(
        self,
        position: NDArray[np.float64],
        yaw: float,
        static: NDArray[np.float64],
        background: bool = False,
    ) -> tuple[NDArray[np.float64] | None, str]:
        """A route to the target around the static obstacles, keeping d_min (plus a margin
        where that costs little), or (None, the reason); (None, PENDING) while a search goes on
        and no last route is near.

        While the static obstacles stay the same, the rest of the last route is reused while
        the robot stands near it, and a new one is read off the same route field otherwise.
        """
        if self.route is not None and len(self.route) >= 2 and self._search is None:
            if _same_map(self._route_key, yaw, static):
                rest = _rest_of_route(self.route, position)
                if rest is not None:  # the same map, the robot near its route: keep it
                    self.route = rest
                    return rest, ""
        field = self._route_field(position, yaw, static, self._share(background))
        if field == PENDING:
            # A new map is being searched: walk on along the last route while the robot is
            # near it (each walk is checked against this cycle's circles all the same).
            rest = None if self.route is None else _rest_of_route(self.route, position)
            self.route = rest
            return rest, PENDING if rest is None else ""
        if not isinstance(field, RouteField):
            self.route = None
            return None, (
                "no route to the target keeps d_min from the obstacles"
                " for the robot's footprint at its heading"
            )
        if self._search_spent > _HAND_OVER * self.search_budget:
            # Reading a route off the field (and following it) is work too: after a search
            # that took much of this cycle, it is read in the next one.
            self._search_spent = 0.0
            return None, PENDING
        if self.route is not None and len(self.route) >= 2:
            rest = _rest_of_route(self.route, position)
            if rest is not None:
                self.route = rest
                return self.route, ""
        self.route = self._read_route(field, position)
        self._read_now = True  # read off the field from here: reading again gives the same
        if self.route is None:  # the robot left the field's reach: search from here
            self._route_key = None
            again = self._route_field(position, yaw, static, self._share(background))
            if again == PENDING:
                return None, PENDING
            self.route = again.route_from(position) if isinstance(again, RouteField) else None
        if self.route is None:
            return None, "no route to the target from here keeps d_min from the obstacles"
        return self.route, ""

    def _hold(
        self,
        position: NDArray[np.float64],
        yaw: float,
        static: NDArray[np.float64],
        movers: NDArray[np.float64],
    ) -> CyclePlan:
        """A plan cycle spent standing while a route search goes on (it does not count as lack
        of progress); a mover that would come within d_min of the standing robot is evaded."""
        cfg = self.config
        dt = cfg.cycle_s / cfg.n_t
        heading = float(np.arctan2(*(self.target - position)[::-1]))
        decision = stand_still = Decision(
            "ok", 0, np.atleast_1d(heading_to_paper_deg(np.array([heading]), yaw)),
            np.array([heading]), np.zeros(1), np.full(1, np.nan), np.ones(1, dtype=bool),
            np.full(1, np.inf), np.ones(1, dtype=bool),
        )  # fmt: skip
        steps = np.zeros((0, 2))
        if len(movers):
            stand = np.repeat(position[None, None, :], cfg.n_t, axis=1)
            if float(mover_gap(stand, movers, yaw, cfg)[0]) <= cfg.d_max:
                decision, waiting = evade(
                    position, yaw, self.target, static, movers, cfg, self._full_circle(),
                    lambda: stand_still,
                )  # fmt: skip
                if not waiting:
                    steps = self._walk(position, decision, self.target)
        self.cycle += 1
        return CyclePlan(self.cycle, WALKING, self.mode, decision, self.target, steps, dt,
                         reason="searching for a route", full_steps=cfg.n_t)  # fmt: skip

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

    @property
    def searching(self) -> bool:
        """Route work is pending between cycles: a search (spread over cycles), or reading its
        route for the next decision."""
        return self._search is not None or self._read_key() is not None

    def advance_search(self, budget: float | None = None) -> bool:
        """Go on with a pending route search by about `budget` work (default: one cycle's), or,
        once it is done, read its route from where the next decision will find the robot;
        True while work is still pending. Between two plan cycles a robot calls this once per
        sensor frame, so a search is done by the next decision instead of in it; each call is
        as bounded as a decision's share of the search (one stage, or one route read)."""
        if self._search is not None:
            self._background = True
            done, field = self._search.advance(self.search_budget if budget is None else budget)
            if done:
                self._searched(field)
            return True  # done: its route is read in the next call
        key = self._read_key()
        if key is None or self._field is None or self._expected is None:
            return False
        field, at = self._field, self._expected
        needed = self.mode == "route" or (
            self.config.navigator.detour_ratio > 0.0
            and self._length_from(field, at)
            > self.config.navigator.detour_ratio * float(np.hypot(*(self.target - at)))
        )
        self._ready = (key, field.route_from(at) if needed else None)
        return False

    def _read_key(self) -> tuple[float, float] | None:
        """What a route read between cycles would be for (field, expected position), while
        it is not read yet; None when there is nothing to read."""
        if self._field is None or self._expected is None:
            return None
        key = (float(self._expected[0]), float(self._expected[1]))
        return None if self._ready is not None and self._ready[0] == key else key

    def _read_route(
        self, field: RouteField, position: NDArray[np.float64]
    ) -> NDArray[np.float64] | None:
        """`field.route_from(position)`, or the route read between cycles for about here."""
        if self._ready is not None and self._expected is not None and self._ready[1] is not None:
            key = (float(self._expected[0]), float(self._expected[1]))
            gap = float(np.hypot(*(position - self._expected)))
            if field is self._field and self._ready[0] == key and gap <= _READY_M:
                if gap == 0.0:
                    return self._ready[1]
                return np.vstack([position[None, :], self._ready[1][1:]])
        return field.route_from(position)

    def _share(self, background: bool) -> float:
        """A decision's share of a pending search: none where it runs between cycles."""
        return 0.0 if background else self.search_budget

    def _searched(self, field: RouteField | None) -> None:
        """The pending search is done: its field is the map's until the obstacles move."""
        if self._search is not None:
            self._route_key = self._search.key
        self._search = None
        self.route = None
        self._field = field
        self._ready = None

    def _route_field(
        self,
        position: NDArray[np.float64],
        yaw: float,
        static: NDArray[np.float64],
        budget: float = np.inf,
    ) -> RouteField | None | str:
        """The route field of these static obstacles (searched once while they stay, or move
        by no more than perception noise: `_MAP_NOISE_M`), or PENDING while its search, which
        does at most about `budget` work per call (`planning.route.Search`), goes on."""
        if _same_map(self._route_key, yaw, static):
            if self._field is None or np.isfinite(self._length_from(self._field, position)):
                return self._field
        search = self._start_search(position, yaw, static)
        search.seen += 1
        share = self.first_search_budget if search.seen == 1 else budget
        if budget == np.inf:
            share = budget  # the whole search now (a robot that must not stand)
        if share <= 0.0:
            return PENDING  # it runs between cycles
        done, field = search.advance(share)
        self._search_spent = search.spent
        if not done:
            return PENDING
        self._searched(field)
        return field

    def _start_search(
        self, position: NDArray[np.float64], yaw: float, static: NDArray[np.float64]
    ) -> _PendingSearch:
        """The pending search for these static obstacles, started (no work yet) unless one
        is."""
        if self._search is not None and _same_map(self._search.key, yaw, static):
            return self._search
        nav = self.config.navigator
        offsets, radii = robot_circle_offsets(self.config, yaw)
        # d_min kept (and ROUTE_SPARE: a straight walk between grid cells that keep exactly
        # d_min may dip below it by millimetres); the margin beyond kept where that costs
        # little.
        self._search = _PendingSearch(
            (round(yaw, 9), static[:, :3].copy()),
            (position.copy(), self.target, static[:, :3].copy(), offsets, radii),
            {"clearance": self.config.d_min + ROUTE_SPARE_M,
             "resolution": nav.route_resolution_m, "coarse": _COARSE_M,
             "prefer": nav.route_margin_m},
        )  # fmt: skip
        return self._search

    def _too_close(
        self, position: NDArray[np.float64], yaw: float, static: NDArray[np.float64]
    ) -> bool:
        """Whether the robot stands within d_min of a static obstacle."""
        return min_clearance(position, yaw, static, self.config) <= self.config.d_min

    def _target_clearance(self, yaw: float, static: NDArray[np.float64]) -> float:
        """`min_clearance` at the target, worked out once while the static circles stay."""
        key = (yaw, static.tobytes())
        if self._target_memo is None or self._target_memo[0] != key:
            self._target_memo = (key, min_clearance(self.target, yaw, static, self.config))
        return self._target_memo[1]

    def _follow_constants(
        self,
    ) -> tuple[float, float, NDArray[np.float64], tuple[NDArray[np.float64], NDArray[np.float64]]]:
        """What `_follow` reads off the config every cycle: the sub-goal horizon (m), the
        radius within which obstacles matter (m), the time-step fractions, |w(θ)|'s table."""
        if self._constants is None:
            cfg = self.config
            horizon = _reach_max(cfg) * 1.5
            table = np.asarray(cfg.walking_capability, dtype=np.float64).T
            self._constants = (
                horizon, horizon + body_reach(cfg) + cfg.d_max,
                np.arange(1, cfg.n_t + 1, dtype=np.float64) / cfg.n_t, (table[0], table[1]),
            )  # fmt: skip
        return self._constants

    def _length_from(self, field: RouteField, position: NDArray[np.float64]) -> float:
        """`field.length_from(position)`, asked for once per position (`advance_search` asks
        for it between cycles where the next decision will find the robot)."""
        x, y = float(position[0]), float(position[1])
        memo = self._length_memo
        if memo is None or memo[0] is not field or memo[1] != x or memo[2] != y:
            memo = self._length_memo = (field, x, y, field.length_from(position))
        return memo[3]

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
        horizon, near_m, steps, table = self._follow_constants()
        found = _subgoals(route, position, yaw, horizon, table)
        if found is None:
            return point_along(route, cfg.navigator.lookahead_m), None
        points, delta, distance, headings, paper = found
        ahead = np.hypot(static[:, 0] - position[0], static[:, 1] - position[1]) - static[:, 2]
        near = static[ahead < near_m]
        offsets, radii = robot_circle_offsets(cfg, yaw)
        near_c = near[:, 0] + 1j * near[:, 1]
        origin = complex(position[0], position[1])
        # The farthest sub-goals first (a few, then all the rest at once): the cycle walks the
        # farthest one whose walk keeps d_min, so nearer ones are checked only when the far
        # ones fail.
        end = len(points)
        while end > 0:
            # With movers about, all at once: their check is a pass of its own per chunk.
            first = end == len(points) and not len(movers)
            start = max(0, end - _SUBGOALS_AT_ONCE) if first else 0
            part = slice(start, end)
            walks = origin + steps[None, :] * (delta[part, 0] + 1j * delta[part, 1])[:, None]
            # Eq. (1) over every walk, time-step, robot circle and obstacle at once: the
            # smallest distance (eq. 4) and the penalty sum (eq. 5) — the paper's optimiser
            # with u_T as its only candidate, for several sub-goals in one pass.
            if len(near):
                centres = walks[:, :, None, None] + offsets[:, None]
                d = np.abs(centres - near_c) - radii[:, None] - near[:, 2]
                gap = d.min(axis=(1, 2, 3))
            else:
                d, gap = None, np.full(end - start, np.inf)
            clear = gap > cfg.d_min
            if len(movers) and clear.any():
                xy = np.stack([walks.real, walks.imag], axis=-1)
                clear &= mover_gap(xy, movers, yaw, cfg) > cfg.d_min
            if clear.any():
                j = int(np.nonzero(clear)[0][-1])  # the farthest
                k = start + j
                pen = (
                    0.0
                    if d is None
                    else float(penalty(d[j], cfg.d_min, cfg.d_max, cfg.penalty).sum())
                )
                toward = direction_term(np.ones(1), distance[k : k + 1], cfg.direction_term)
                decision = Decision(
                    "ok", 0, paper[k : k + 1], headings[k : k + 1],
                    distance[k : k + 1], toward + pen, np.ones(1, dtype=bool), gap[j : j + 1],
                    np.ones(1, dtype=bool),
                )  # fmt: skip
                return points[k], decision
            end = start
        return point_along(route, cfg.navigator.lookahead_m), None


_SUBGOALS_AT_ONCE = 4  # sub-goals checked in one pass of `_follow`


def _subgoals(
    route: NDArray[np.float64],
    position: NDArray[np.float64],
    yaw: float,
    horizon: float,
    table: tuple[NDArray[np.float64], NDArray[np.float64]],
) -> tuple[NDArray[np.float64], ...] | None:
    """The route's points every `_SUBGOAL_SPACING_M` (and its vertices) within `horizon`
    metres along it that one straight cycle reaches: (points, delta, distance, heading,
    paper degrees) as arrays, or None. A dozen points: plain floats, not numpy calls."""
    vertices = route[: _vertices_within(route, horizon) + 2].tolist()
    runs = [0.0]
    for a, b in zip(vertices, vertices[1:], strict=False):
        runs.append(runs[-1] + math.hypot(b[0] - a[0], b[1] - a[1]))
    # Distances along the route of the points: the even ones and the vertices (as `resample`),
    # after the start and within the horizon.
    count = math.ceil(runs[-1] / _SUBGOAL_SPACING_M) if runs[-1] > 0.0 else 0
    at = sorted({i * _SUBGOAL_SPACING_M for i in range(count)} | set(runs))
    degrees, metres = table[0].tolist(), table[1].tolist()
    px, py = float(position[0]), float(position[1])
    rows = []
    j = 0
    for s in at:
        if s <= 0.0 or s > horizon:
            continue
        while j < len(runs) - 2 and runs[j + 1] < s:
            j += 1
        (ax, ay), (bx, by) = vertices[j], vertices[j + 1]
        span = runs[j + 1] - runs[j]
        u = (s - runs[j]) / span if span > 0.0 else 0.0
        x, y = ax + u * (bx - ax), ay + u * (by - ay)
        dx, dy = x - px, y - py
        distance = math.hypot(dx, dy)
        heading = math.atan2(dy, dx)
        # |w(θ)| of the heading (`walking_capability` of `heading_to_paper_deg`, inline).
        paper = (math.degrees(heading - yaw) + 90.0) % 360.0
        folded = 360.0 - paper if paper > 180.0 else paper
        k = 1
        while k < len(degrees) - 1 and degrees[k] < folded:
            k += 1
        w = (folded - degrees[k - 1]) / (degrees[k] - degrees[k - 1])
        reach = metres[k - 1] + min(max(w, 0.0), 1.0) * (metres[k] - metres[k - 1])
        if 1e-6 < distance <= reach:
            rows.append((x, y, dx, dy, distance, heading, paper))
    if not rows:
        return None
    got = np.array(rows)
    return got[:, 0:2], got[:, 2:4], got[:, 4], got[:, 5], got[:, 6]


def _counts(n: int) -> NDArray[np.int64]:
    """`np.arange(1, n + 1)[:, None]`, made once per n (every plan cycle asks for it)."""
    known = _COUNTS.get(n)
    if known is None:
        known = _COUNTS[n] = np.arange(1, n + 1)[:, None]
        known.flags.writeable = False
    return known


_COUNTS: dict[int, NDArray[np.int64]] = {}


def _reach_max(config: PlannerConfig) -> float:
    """The longest walk of one plan cycle (m)."""
    return float(max(m for _, m in config.walking_capability))


@dataclass
class _PendingSearch:
    """A route search spread over plan cycles: `advance` runs its stages (`Search`) up to a
    budget of work per call. A copy replays the stages already run (the benchmark times a
    decision on copies of a navigator; a generator itself cannot be copied)."""

    key: tuple[float, NDArray[np.float64]]  # (heading, circles) the search is for
    args: tuple[Any, ...]  # route_search's: start, goal, circles, offsets, radii
    options: dict[str, float]
    calls: int = 0  # next() calls made so far
    seen: int = 0  # decisions that asked for it
    work: float | None = None  # the next stage's work, once announced
    stages: Search | None = None
    spent: float = 0.0  # work done in the last call

    def _stages(self) -> Search:
        if self.stages is None:
            self.stages = route_search(*self.args, **self.options)  # type: ignore[arg-type]
        return self.stages

    def advance(self, budget: float) -> tuple[bool, RouteField | None]:
        """Run stages while they fit in `budget` (at least one): (finished, field)."""
        stages = self._stages()
        spent = 0.0
        self.spent = 0.0
        try:
            if self.work is None:
                self.calls += 1
                self.work = next(stages)  # the preparation: no stage run yet
            while spent == 0.0 or spent + self.work <= budget:
                spent += self.work
                self.spent = spent
                self.calls += 1
                self.work = next(stages)
        except StopIteration as finished:
            return True, finished.value
        return False, None

    def __deepcopy__(self, memo: dict[int, object]) -> _PendingSearch:
        twin = _PendingSearch(self.key, self.args, self.options, work=self.work)
        stages = twin._stages()
        for _ in range(self.calls):
            next(stages)
        twin.calls, twin.seen, twin.spent = self.calls, self.seen, self.spent
        return twin


def _rest_of_route(
    route: NDArray[np.float64], position: NDArray[np.float64]
) -> NDArray[np.float64] | None:
    """The route from the robot's projection onto it, or None when the robot has left it."""
    # A pulled-straight route has a few vertices: plain floats beat numpy calls on them.
    px, py = float(position[0]), float(position[1])
    points = route.tolist()
    best, k = math.inf, 0
    ax, ay = points[0]
    for i in range(len(points) - 1):
        bx, by = points[i + 1]
        abx, aby = bx - ax, by - ay
        length2 = max(abx * abx + aby * aby, 1e-12)
        u = min(max(((px - ax) * abx + (py - ay) * aby) / length2, 0.0), 1.0)
        gap = math.hypot(ax + u * abx - px, ay + u * aby - py)
        if gap < best:
            best, k = gap, i
        ax, ay = bx, by
    if best > _ON_ROUTE_M:
        return None
    return np.vstack([position[None, :], route[k + 1 :]])


def _length(route: NDArray[np.float64]) -> float:
    """A polyline's length (m)."""
    points = route.tolist()
    pairs = zip(points, points[1:], strict=False)
    return sum(math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in pairs)


def _vertices_within(route: NDArray[np.float64], horizon: float) -> int:
    """How many of a polyline's vertices after its first lie within `horizon` metres along it."""
    points = route.tolist()
    run, n = 0.0, 0
    for a, b in zip(points, points[1:], strict=False):
        run += math.hypot(b[0] - a[0], b[1] - a[1])
        if run > horizon:
            break
        n += 1
    return n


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


def _crowded_line(
    position: NDArray[np.float64],
    target: NDArray[np.float64],
    static: NDArray[np.float64],
    config: PlannerConfig,
) -> bool:
    """More than `_CROWDED_LINE` obstacles stand across the footprint's straight way to the
    target (within its reach and d_min of the segment): a wall, a trap, a slalom of circles
    rather than a few posts."""
    ab = target - position
    length2 = max(float(ab @ ab), 1e-12)
    rel = static[:, :2] - position
    u = np.clip((rel @ ab) / length2, 0.0, 1.0)
    gap = np.hypot(*(rel - u[:, None] * ab).T) - static[:, 2]
    return int(np.count_nonzero(gap <= body_reach(config) + config.d_min)) > _CROWDED_LINE


# More obstacles than this across the straight way make it a wall or a trap (`_crowded_line`):
# the paper's experiments have 1-3, the hard worlds' walls 5-27.
_CROWDED_LINE = 4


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
    line = position[None, :] + fractions(n)[:, None] * delta[None, :]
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
