"""Closed-loop runs of any navigator (the paper's or a baseline) and the planner figures."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from octonav.config import RobotConfig
from octonav.runs.closed_loop import Stepper, run_closed_loop
from octonav.sim.scenario import Scenario
from planning import Navigator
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


def run_world(scenario: Scenario, robot: RobotConfig, planner: str, *, kind: str = "") -> Run:
    """The one closed loop (`run_closed_loop`) with ideal perception, for any navigator."""
    walk = run_closed_loop(scenario, robot, navigator=navigator_factory(planner)(scenario, robot))
    straight = float(np.hypot(*(np.array(scenario.target) - np.array(scenario.start))))
    return Run(planner, scenario.name, kind, walk.status, walk.collided, walk.walked_path,
               walk.end_time_s, walk.min_clearance_m, walk.decision_ms, straight)  # fmt: skip


def _mean(values: Sequence[float]) -> float | None:
    return float(np.mean(values)) if len(values) else None


def planner_figures(runs: Sequence[Run]) -> dict[str, Any]:
    """Success, collision and time-out rates, path length, clearance, decision time, BARN score.

    `path_length_m` is the mean over successful runs; `min_clearance_m` the smallest over all
    runs (its mean in `mean_min_clearance_m`); `decision_ms` the median decision (and p95);
    time-outs are `max_cycles` and `circling` (no progress), `blocked` is counted apart.
    """
    n = len(runs)
    status = [r.status for r in runs]
    decisions = np.concatenate([r.decision_ms for r in runs]) if runs else np.zeros(0)
    finite = [r.min_clearance_m for r in runs if np.isfinite(r.min_clearance_m)]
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
        "barn_score": _mean([r.barn_score for r in runs]),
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
    for _, (kind, scenario) in enumerate(worlds):
        for name in planners:
            runs.append(run_world(scenario, robot, name, kind=kind))
        if progress is not None:
            progress()
    report: dict[str, Any] = {
        "worlds": len(worlds),
        "design_speed_mps": DESIGN_SPEED_MPS,
        "planners": {p: planner_figures([r for r in runs if r.planner == p]) for p in planners},
    }
    kinds = sorted({k for k, _ in worlds})
    report["by_kind"] = {
        kind: {
            p: planner_figures([r for r in runs if r.planner == p and r.kind == kind])
            for p in planners
        }
        for kind in kinds
    }
    return report, runs
