"""The closed loop: sense, plan a cycle, walk it, repeat; clearance checked against the truth."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from octonav.config import RobotConfig
from octonav.runs.safety import STOPPED, navigator_stop
from octonav.sim.scenario import Scenario
from planning import TERMINAL, CyclePlan, Navigator
from planning.geometry import robot_circle_offsets


class Stepper(Protocol):
    """Anything stepped like `planning.Navigator` (the paper's navigator or a baseline)."""

    def step(
        self, position: NDArray[np.float64], yaw: float, obstacles: NDArray[np.float64]
    ) -> CyclePlan: ...


class Sensing(Protocol):
    """What the robot perceives: map-frame circles `(M, 5)` from its pose at time t.

    A sensing may also have a `failure` attribute: after a call, why that frame cannot be
    planned on (perception not `ok`, no frame), else None. Such a cycle is stopped.
    """

    def __call__(self, x: float, y: float, yaw: float, t: float) -> NDArray[np.float64]: ...

    def report(self, truth: NDArray[np.float64]) -> dict[str, Any]: ...


@dataclass(frozen=True)
class WalkedCycle:
    """How one plan cycle was walked: positions and times at every time-step (map frame)."""

    positions: NDArray[np.float64]  # (n, 2)
    times: NDArray[np.float64]  # (n,) s since the start of the walk
    extras: dict[str, Any] = field(default_factory=dict)  # walker-specific (gait steps, joints...)


Walker = Callable[[CyclePlan, float, float, float, float], WalkedCycle]


def ideal_walker(plan: CyclePlan, x: float, y: float, yaw: float, t: float) -> WalkedCycle:
    """Walk the planned time-steps exactly (no legs)."""
    n = len(plan.steps)
    return WalkedCycle(plan.steps, t + plan.step_s * np.arange(1, n + 1, dtype=np.float64))


@dataclass
class WalkResult:
    """A whole walk: per-cycle plans and motion, status and clearance."""

    scenario: str
    status: str
    reason: str
    path: NDArray[np.float64]  # (C + 1, 2): start, then the position after every cycle
    plans: list[CyclePlan]
    walked: list[WalkedCycle]
    min_clearance_m: float
    decision_ms: list[float]
    sensing_ms: list[float]
    walking_ms: list[float]
    perception: dict[str, Any] | None = None
    final_plan: CyclePlan | None = None
    end_time_s: float = 0.0  # walked time when the navigator stopped
    # Plan cycles stopped because perception failed: t, x, y, reason, and `after` = how many
    # walked cycles came before it (where it goes among `plans` in plan.jsonl).
    stops: list[dict[str, Any]] = field(default_factory=list)
    # A pending route search's calls between cycles (one per sensor frame; not decisions).
    background_ms: list[float] = field(default_factory=list)

    @property
    def walked_path(self) -> NDArray[np.float64]:
        """Every walked time-step, the start first `(n, 2)`."""
        return np.vstack([self.path[:1], *[cycle.positions for cycle in self.walked]])

    @property
    def reached(self) -> bool:
        """The target was reached."""
        return self.status == "reached"

    @property
    def collided(self) -> bool:
        """The robot's envelope overlapped a true obstacle at some time-step."""
        return self.min_clearance_m < 0.0


def truth_clearance(
    positions: NDArray[np.float64],
    times: NDArray[np.float64],
    yaw: float,
    scenario: Scenario,
    robot: RobotConfig,
) -> float:
    """Smallest eq. (1) distance between the robot and the true obstacles over the given samples."""
    if len(positions) == 0 or not scenario.obstacles:
        return float("inf")
    # Obstacles move at constant velocity: their circles at every sample time in one array.
    c = scenario.circles_at(0.0)
    t = np.asarray(times, dtype=np.float64)[:, None]
    obs = (c[:, 0] + c[:, 3] * t) + 1j * (c[:, 1] + c[:, 4] * t)  # (S, M)
    offsets, radii = robot_circle_offsets(robot.planner, yaw)
    centres = (positions[:, 0] + 1j * positions[:, 1])[:, None] + offsets[None, :]  # (S, P)
    d = np.abs(centres[:, :, None] - obs[:, None, :]) - radii[None, :, None] - c[None, None, :, 2]
    return float(d.min())


def run_closed_loop(
    scenario: Scenario,
    robot: RobotConfig,
    *,
    sensing: Sensing | None = None,
    walker: Walker | None = None,
    navigator: Stepper | None = None,
) -> WalkResult:
    """Walk `scenario` until the navigator reports a terminal status.

    `navigator` defaults to the paper's; a cycle with no time-step (a baseline standing still)
    lasts one plan cycle.
    """
    walker = walker or ideal_walker
    nav = navigator or Navigator(
        robot.planner, np.array(scenario.target, dtype=np.float64), max_cycles=scenario.max_cycles
    )
    position = np.array(scenario.start, dtype=np.float64)
    yaw, t = scenario.yaw, 0.0
    path = [position.copy()]
    plans: list[CyclePlan] = []
    walked: list[WalkedCycle] = []
    decision_ms: list[float] = []
    sensing_ms: list[float] = []
    walking_ms: list[float] = []
    stops: list[dict[str, Any]] = []
    background_ms: list[float] = []
    clearance = truth_clearance(position[None, :], np.array([0.0]), yaw, scenario, robot)
    while True:
        tic = time.perf_counter()
        if sensing is None:
            seen = scenario.circles_at(t)
        else:
            seen = sensing(float(position[0]), float(position[1]), yaw, t)
        sensing_ms.append((time.perf_counter() - tic) * 1e3)
        failure = getattr(sensing, "failure", None)
        if failure is not None:
            # Fail-safe: the robot stands for one plan cycle and looks again.
            plan = navigator_stop(nav, robot.planner, scenario.target, str(failure))
            stops.append({"t": t, "x": float(position[0]), "y": float(position[1]),
                          "cycle": plan.cycle, "reason": plan.reason,
                          "after": len(plans)})  # fmt: skip
            if len(stops) >= scenario.max_cycles:
                break  # perception never came back: the walk ends stopped, not walked blind
            t += robot.planner.cycle_s
            continue
        tic = time.perf_counter()
        plan = nav.step(position, yaw, seen)
        decision_ms.append((time.perf_counter() - tic) * 1e3)
        if plan.status in TERMINAL:
            break
        _search_between_cycles(nav, robot.planner.cycle_s, background_ms)
        if len(plan.steps) == 0:
            t += robot.planner.cycle_s
            continue
        tic = time.perf_counter()
        cycle = walker(plan, float(position[0]), float(position[1]), yaw, t)
        walking_ms.append((time.perf_counter() - tic) * 1e3)
        clearance = min(
            clearance, truth_clearance(cycle.positions, cycle.times, yaw, scenario, robot)
        )
        plans.append(plan)
        walked.append(cycle)
        position = cycle.positions[-1].copy()
        t = float(cycle.times[-1])
        path.append(position.copy())
    report = sensing.report(scenario.circles_at(t)) if sensing is not None else None
    reason = plan.reason
    if plan.status == STOPPED:
        reason = f"perception failed for {len(stops)} plan cycles; last: {plan.reason}"
    return WalkResult(
        scenario=scenario.name,
        status=plan.status,
        reason=reason,
        path=np.array(path),
        plans=plans,
        walked=walked,
        min_clearance_m=clearance,
        decision_ms=decision_ms,
        sensing_ms=sensing_ms,
        walking_ms=walking_ms,
        perception=report,
        final_plan=plan,
        end_time_s=t,
        stops=stops,
        background_ms=background_ms,
    )


FRAME_HZ = 10.0  # the per-scan loop that goes on with a pending route search between cycles


def _search_between_cycles(nav: Stepper, cycle_s: float, times_ms: list[float]) -> None:
    """A pending route search goes on once per sensor frame while the cycle is walked (or
    stood), each call bounded like a decision's share; its times are kept apart from the
    decisions'."""
    advance = getattr(nav, "advance_search", None)
    if advance is None:
        return
    for _ in range(int(cycle_s * FRAME_HZ)):
        tic = time.perf_counter()
        pending = advance()
        times_ms.append((time.perf_counter() - tic) * 1e3)
        if not pending:
            return
