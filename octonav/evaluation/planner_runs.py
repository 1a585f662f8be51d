"""Closed-loop runs of any navigator (the paper's or a baseline) and the planner figures."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from octonav.config import RobotConfig
from octonav.runs.closed_loop import Stepper, run_closed_loop, truth_clearance
from octonav.sim.random_worlds import path_length, shortest_path
from octonav.sim.scenario import Scenario
from planning import CyclePlan, Navigator
from planning.baselines import BASELINES

DESIGN_SPEED_MPS = 0.3  # Octopus-III's design speed: OT = straight-line length / 0.3 m/s
PLANNERS = ("paper", *BASELINES)


NavigatorFactory = Callable[[Scenario, RobotConfig], Stepper]


def navigator_factory(name: str) -> NavigatorFactory:
    """A factory for the paper's navigator ("paper") or a baseline ("vfh+", "apf", "ftg")."""
    if name == "paper":
        return lambda s, robot: Navigator(
            robot.planner, np.array(s.target, dtype=np.float64), max_cycles=s.max_cycles
        )
    if name in BASELINES:
        cls = BASELINES[name]
        return lambda s, robot: cls(
            robot.planner, np.array(s.target, dtype=np.float64), max_cycles=s.max_cycles
        )
    raise ValueError(f"unknown planner '{name}' (choose from {', '.join(PLANNERS)})")


@dataclass(frozen=True)
class Run:
    """One planner's walk through one world."""

    planner: str
    world: str
    kind: str
    status: str
    collided: bool
    path: NDArray[np.float64]  # (n, 2) every walked time-step, start first
    time_s: float  # walked time (AT)
    min_clearance_m: float  # eq. (1) against the true obstacles, over every time-step
    decision_ms: list[float]
    straight_m: float  # start–target distance
    shortest_m: float | None = None  # the shortest path for the footprint (d_min kept), if any
    static_clearance_m: float = float("inf")  # eq. (1) against the static obstacles only
    modes: tuple[str, ...] = ()  # the navigator's mode at each decision ("" for baselines)

    @property
    def success(self) -> bool:
        """Reached without touching an obstacle."""
        return self.status == "reached" and not self.collided

    @property
    def length_m(self) -> float:
        """Walked path length (m)."""
        return float(np.hypot(*np.diff(self.path, axis=0).T).sum()) if len(self.path) > 1 else 0.0

    @property
    def barn_score(self) -> float:
        """BARN: success · OT / clip(AT, 2·OT, 8·OT), OT = straight length / design speed."""
        ot = self.straight_m / DESIGN_SPEED_MPS
        return float(self.success) * ot / float(np.clip(self.time_s, 2.0 * ot, 8.0 * ot))


@dataclass
class _Recorder:
    """Steps a navigator and notes the mode of each decision."""

    inner: Stepper
    modes: list[str]

    def step(
        self, position: NDArray[np.float64], yaw: float, obstacles: NDArray[np.float64]
    ) -> CyclePlan:
        plan = self.inner.step(position, yaw, obstacles)
        self.modes.append(plan.mode)
        return plan

    def __getattr__(self, name: str) -> Any:
        # The rest is the navigator's own: `advance_search` above all, which the closed loop
        # calls between cycles as the robot's loops do (a baseline has none).
        if name.startswith("__") or name in ("inner", "modes"):
            raise AttributeError(name)  # a copy being made has no `inner` yet
        return getattr(self.inner, name)


def reference_length(scenario: Scenario, robot: RobotConfig) -> float | None:
    """Length of the scenario's `reference_path`, else of the shortest path found now."""
    if scenario.reference_path is not None:
        return path_length(np.array(scenario.reference_path, dtype=np.float64))
    path = shortest_path(scenario, robot)
    return None if path is None else path_length(path)


def run_world(
    scenario: Scenario,
    robot: RobotConfig,
    planner: str,
    *,
    kind: str = "",
    shortest_m: float | None = None,
) -> Run:
    """The one closed loop (`run_closed_loop`) with ideal perception, for any navigator."""
    recorder = _Recorder(navigator_factory(planner)(scenario, robot), [])
    walk = run_closed_loop(scenario, robot, navigator=recorder)
    straight = float(np.hypot(*(np.array(scenario.target) - np.array(scenario.start))))
    static = scenario.model_copy(
        update={"obstacles": [o for o in scenario.obstacles
                              if getattr(o, "vx", 0.0) == 0.0 and getattr(o, "vy", 0.0) == 0.0]}
    )  # fmt: skip
    path = walk.walked_path
    static_gap = truth_clearance(path, np.zeros(len(path)), scenario.yaw, static, robot)
    return Run(planner, scenario.name, kind, walk.status, walk.collided, path,
               walk.end_time_s, walk.min_clearance_m, walk.decision_ms, straight, shortest_m,
               static_gap, tuple(recorder.modes))  # fmt: skip


def _mean(values: Sequence[float]) -> float | None:
    return float(np.mean(values)) if len(values) else None


def planner_figures(runs: Sequence[Run], d_min: float = 0.05) -> dict[str, Any]:
    """Success, collision and time-out rates, path length, clearance, decision time, BARN score.

    `path_length_m` is the mean over successful runs; `min_clearance_m` the smallest over all
    runs (its mean in `mean_min_clearance_m`); `decision_ms` the median decision (and p95);
    time-outs are `max_cycles` and `circling` (no progress), `blocked` is counted apart.
    `shortest_ratio_*`: walked length over the world's shortest path for the footprint (over
    successes); `dmin_violation_rate`: runs that came within d_min of a static obstacle;
    `decision_ms_by_mode`: median and max decision per navigator mode (direct / route).
    """
    n = len(runs)
    status = [r.status for r in runs]
    decisions = np.concatenate([r.decision_ms for r in runs]) if runs else np.zeros(0)
    modes: NDArray[np.object_] = (
        np.concatenate([np.array(r.modes, dtype=object) for r in runs])
        if runs
        else np.zeros(0, dtype=object)
    )
    finite = [r.min_clearance_m for r in runs if np.isfinite(r.min_clearance_m)]
    shortest = [r.length_m / r.shortest_m for r in runs if r.success and r.shortest_m]
    by_mode: dict[str, dict[str, float]] = {}
    for mode in ("direct", "route"):
        times = decisions[modes == mode] if len(decisions) == len(modes) else np.zeros(0)
        if len(times):
            by_mode[mode] = {"median": float(np.median(times)), "max": float(times.max()),
                             "decisions": len(times)}  # fmt: skip
    return {
        "runs": n,
        "success_rate": sum(r.success for r in runs) / n,
        "collision_rate": sum(r.collided for r in runs) / n,
        "timeout_rate": sum(s in ("max_cycles", "circling") for s in status) / n,
        "blocked_rate": sum(s == "blocked" for s in status) / n,
        "path_length_m": _mean([r.length_m for r in runs if r.success]),
        "path_ratio": _mean([r.length_m / r.straight_m for r in runs if r.success]),
        "min_clearance_m": float(min(finite)) if finite else None,
        "mean_min_clearance_m": _mean(finite),
        "decision_ms": float(np.median(decisions)) if len(decisions) else None,
        "decision_p95_ms": float(np.percentile(decisions, 95)) if len(decisions) else None,
        "decision_max_ms": float(decisions.max()) if len(decisions) else None,
        "decision_ms_by_mode": by_mode,
        "barn_score": _mean([r.barn_score for r in runs]),
        "shortest_ratio_median": float(np.median(shortest)) if shortest else None,
        "shortest_ratio_mean": _mean(shortest),
        "dmin_violation_rate": sum(r.static_clearance_m <= d_min for r in runs) / n,
        "min_static_clearance_m": float(min(r.static_clearance_m for r in runs)),
        "statuses": {s: status.count(s) for s in sorted(set(status))},
    }


def evaluate_planners(
    worlds: Sequence[tuple[str, Scenario]],
    robot: RobotConfig,
    *,
    planners: Sequence[str] = PLANNERS,
    progress: Callable[[], None] | None = None,
) -> tuple[dict[str, Any], list[Run]]:
    """Every planner on every world: `{"worlds", "planners": {name: figures}, "by_kind"}`."""
    runs = []
    d_min = robot.planner.d_min
    for _, (kind, scenario) in enumerate(worlds):
        shortest = reference_length(scenario, robot)
        for name in planners:
            runs.append(run_world(scenario, robot, name, kind=kind, shortest_m=shortest))
        if progress is not None:
            progress()
    report: dict[str, Any] = {
        "worlds": len(worlds),
        "design_speed_mps": DESIGN_SPEED_MPS,
        "planners": {
            p: planner_figures([r for r in runs if r.planner == p], d_min) for p in planners
        },
    }
    kinds = sorted({k for k, _ in worlds})
    report["by_kind"] = {
        kind: {
            p: planner_figures([r for r in runs if r.planner == p and r.kind == kind], d_min)
            for p in planners
        }
        for kind in kinds
    }
    return report, runs
