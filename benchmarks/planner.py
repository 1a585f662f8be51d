"""Direction planner: decisions, route searches (vs the previous route code), world success.

    python benchmarks/planner.py [--quick]

Median of repeated runs on one core. The paper quotes ~5 ms per decision. Route searches are
timed against the previous `planning/route.py` (from git `main~` history, loaded beside the new
one) on the same scenes. Plan-cycle decisions are timed over hard worlds in every navigator
mode, each decision repeated on copies of the navigator and the fastest kept (the machine is
shared; the raw wall-clock figures, neighbours included, are `octonav eval planner`'s).
"""

from __future__ import annotations

import argparse
import copy
import importlib.util
import json
import os
import platform
import subprocess
import sys
import time
import timeit
from collections.abc import Callable
from functools import partial
from pathlib import Path
from types import ModuleType

import numpy as np
from rich.console import Console
from rich.table import Table

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from octonav.config import load_robot  # noqa: E402
from octonav.runs.closed_loop import run_closed_loop  # noqa: E402
from octonav.sim.random_worlds import make_worlds, random_field, static_circles  # noqa: E402
from octonav.sim.scenario import load_scenario  # noqa: E402
from planning import CyclePlan, Navigator, choose_direction  # noqa: E402
from planning.geometry import robot_circle_offsets  # noqa: E402
from planning.route import plan_route  # noqa: E402

# The route code before issue 17/18's rewrite, timed beside the new one.
PREVIOUS_ROUTE_COMMIT = "7c3bbef"

RESULTS = Path(__file__).resolve().parent / "results"


def median_ms(fn: Callable[[], object], *, number: int, repeat: int) -> float:
    """Median over `repeat` runs of the mean time of `number` calls, in milliseconds."""
    runs = timeit.repeat(fn, number=number, repeat=repeat)
    return float(np.median(runs) / number * 1e3)


def decision_times(quick: bool) -> dict[str, float]:
    """One decision: experiment 1's 4 obstacles (all within reach), and 200 random ones."""
    robot = load_robot()
    cfg = robot.planner
    scenario = load_scenario("experiment1")
    obstacles4 = scenario.circles_at(0.0)[:, :3]
    # At cycle 6's start every Table 1 obstacle is within a cycle's reach of the robot.
    position, yaw, target = np.array([-0.014, 2.920]), np.pi / 2, np.array([0.0, 8.0])
    rng = np.random.default_rng(0)
    obstacles200 = np.column_stack(
        [rng.uniform(-6, 6, 200), rng.uniform(-4, 10, 200), rng.uniform(0.1, 0.4, 200)]
    )
    # Keep the start free so that the decision is a real one, not "blocked".
    gap = (
        np.hypot(obstacles200[:, 0] - position[0], obstacles200[:, 1] - position[1])
        - obstacles200[:, 2]
    )
    obstacles200 = obstacles200[gap > 0.9]
    while len(obstacles200) < 200:
        extra = np.column_stack(
            [rng.uniform(-6, 6, 1), rng.uniform(-4, 10, 1), rng.uniform(0.1, 0.4, 1)]
        )
        if np.hypot(*(extra[0, :2] - position)) - extra[0, 2] > 0.9:
            obstacles200 = np.vstack([obstacles200, extra])
    number, repeat = (200, 5) if quick else (2000, 15)
    return {
        "decision_4_obstacles_ms": median_ms(
            lambda: choose_direction(position, yaw, target, obstacles4, cfg),
            number=number,
            repeat=repeat,
        ),
        "decision_200_obstacles_ms": median_ms(
            lambda: choose_direction(position, yaw, target, obstacles200, cfg),
            number=number // 4,
            repeat=repeat,
        ),
    }


def previous_route() -> ModuleType | None:
    """`planning/route.py` as of PREVIOUS_ROUTE_COMMIT, loaded as a module (None outside git)."""
    root = Path(__file__).resolve().parents[1]
    try:
        source = subprocess.run(
            ["git", "show", f"{PREVIOUS_ROUTE_COMMIT}:planning/route.py"],
            cwd=root, capture_output=True, text=True, check=True,
        ).stdout  # fmt: skip
    except (OSError, subprocess.CalledProcessError):
        return None
    spec = importlib.util.spec_from_loader("route_previous", loader=None)
    assert spec is not None
    module = importlib.util.module_from_spec(spec)
    exec(compile(source, "route_previous.py", "exec"), module.__dict__)  # noqa: S102
    return module


def route_times(quick: bool) -> dict[str, float]:
    """One route search from scratch: 4 obstacles (experiment 1), 200 random ones, and the
    first search of each hard world; the previous route code on the same scenes."""
    cfg = load_robot().planner
    offsets, radii = robot_circle_offsets(cfg, np.pi / 2)
    rng = np.random.default_rng(1)
    clutter = np.column_stack(
        [rng.uniform(-6, 6, 200), rng.uniform(1, 12, 200), rng.uniform(0.1, 0.3, 200)]
    )
    scenes = {
        "4_obstacles": (np.zeros(2), np.array([0.0, 8.0]),
                        load_scenario("experiment1").circles_at(0.0)[:, :3]),
        "200_obstacles": (np.array([0.0, -1.5]), np.array([0.0, 13.5]), clutter),
    }  # fmt: skip
    hard = make_worlds(5 if quick else 20, seed=5, robot=load_robot(), kinds=("hard",))
    old = previous_route()
    out: dict[str, float] = {}
    repeat = 3 if quick else 7

    def best_ms(fn: Callable[[], object]) -> float:
        return min(timeit.repeat(fn, number=1, repeat=repeat)) * 1e3

    nav = cfg.navigator

    def new_search(a: np.ndarray, b: np.ndarray, obs: np.ndarray) -> object:
        return plan_route(a, b, obs, offsets, radii, clearance=cfg.d_min,
                          resolution=nav.route_resolution_m, prefer=nav.route_margin_m)  # fmt: skip

    def old_search(a: np.ndarray, b: np.ndarray, obs: np.ndarray) -> object:
        # As the navigator called it: with the margin in the box, then d_min, widened.
        assert old is not None
        route = old.plan_route(a, b, obs, offsets, radii, clearance=cfg.d_min + nav.route_margin_m,
                               resolution=0.05, widen=False)  # fmt: skip
        if route is None:
            route = old.plan_route(a, b, obs, offsets, radii, clearance=cfg.d_min, resolution=0.05)
        return route

    for name, (a, b, obs) in scenes.items():
        out[f"route_{name}_ms"] = best_ms(partial(new_search, a, b, obs))
        if old is not None:
            out[f"route_{name}_previous_ms"] = best_ms(partial(old_search, a, b, obs))
    new_hard, old_hard = [], []
    for _, world in hard:
        a, b, obs = np.array(world.start), np.array(world.target), static_circles(world)
        new_hard.append(best_ms(partial(new_search, a, b, obs)))
        if old is not None:
            old_hard.append(best_ms(partial(old_search, a, b, obs)))
    out["route_hard_worlds_median_ms"] = float(np.median(new_hard))
    out["route_hard_worlds_max_ms"] = float(np.max(new_hard))
    if old_hard:
        out["route_hard_worlds_previous_median_ms"] = float(np.median(old_hard))
        out["route_hard_worlds_previous_max_ms"] = float(np.max(old_hard))
    return out


class _BestOf:
    """Steps a navigator; each decision is also timed on `n` copies and the fastest kept."""

    def __init__(self, nav: Navigator, n: int) -> None:
        self.nav, self.n = nav, n
        self.times: list[float] = []
        self.modes: list[str] = []

    def step(self, position: np.ndarray, yaw: float, obstacles: np.ndarray) -> CyclePlan:
        best = float("inf")
        for _ in range(self.n):
            twin = copy.deepcopy(self.nav)
            tic = time.perf_counter()
            twin.step(position, yaw, obstacles)
            best = min(best, time.perf_counter() - tic)
        plan = self.nav.step(position, yaw, obstacles)
        self.times.append(best * 1e3)
        self.modes.append(plan.mode)
        return plan


def hard_world_decisions(quick: bool) -> dict[str, float]:
    """Plan-cycle decisions of the navigator over hard worlds, per mode: median and max."""
    robot = load_robot()
    worlds = make_worlds(10 if quick else 40, seed=9, robot=robot, kinds=("hard",))
    times: dict[str, list[float]] = {"direct": [], "route": []}
    reached = 0
    for _, world in worlds:
        rec = _BestOf(Navigator(robot.planner, np.array(world.target), max_cycles=world.max_cycles),
                      2 if quick else 3)  # fmt: skip
        result = run_closed_loop(world, robot, navigator=rec)
        reached += result.reached
        for mode, t in zip(rec.modes, rec.times, strict=True):
            times[mode].append(t)
    out: dict[str, float] = {"hard_worlds": len(worlds), "hard_reached": reached / len(worlds)}
    for mode, values in times.items():
        if values:
            out[f"decision_{mode}_median_ms"] = float(np.median(values))
            out[f"decision_{mode}_max_ms"] = float(np.max(values))
            out[f"decision_{mode}_count"] = len(values)
    return out


def success_rates(worlds: int) -> dict[str, float]:
    """Reached fraction of random cluttered worlds: the paper's optimiser alone vs the navigator."""
    robot = load_robot()
    nav = robot.planner.navigator
    faithful = robot.model_copy(
        update={
            "planner": robot.planner.model_copy(
                update={"navigator": nav.model_copy(update={"enabled": False})}
            )
        }
    )
    rng = np.random.default_rng(12345)
    scenarios = [random_field(rng, robot) for _ in range(worlds)]
    out: dict[str, float] = {"worlds": worlds}
    for key, cfg in (("faithful", faithful), ("navigator", robot)):
        results = [run_closed_loop(s, cfg) for s in scenarios]
        out[f"{key}_success_rate"] = float(np.mean([r.reached for r in results]))
        out[f"{key}_dmin_violations"] = int(
            sum(r.min_clearance_m <= robot.planner.d_min for r in results)
        )
        out[f"{key}_collisions"] = int(sum(r.collided for r in results))
    return out


def main() -> None:
    """Run, print a table, write benchmarks/results/planner.json."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repetitions and worlds")
    args = parser.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})  # one core
    load_before = os.getloadavg()[0]
    figures: dict[str, float | str] = {
        **decision_times(args.quick),
        **route_times(args.quick),
        **hard_world_decisions(args.quick),
        **success_rates(40 if args.quick else 200),
    }
    figures["machine"] = (
        f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, one used"
    )
    figures["load_average_1min"] = f"{load_before:.1f} before, {os.getloadavg()[0]:.1f} after"
    # A yardstick for the neighbours' load: the same 4-obstacle decision took 0.088 ms on a
    # quiet machine (README); every figure of this run is slowed by about this factor.
    figures["slowdown_vs_quiet"] = round(float(figures["decision_4_obstacles_ms"]) / 0.088, 1)
    table = Table(title="octonav planner (median of repeated runs, one core)")
    table.add_column("measure")
    table.add_column("octonav", justify="right")
    table.add_column("target / paper", justify="right")
    table.add_row(
        "decision, 4 obstacles",
        f"{figures['decision_4_obstacles_ms']:.3f} ms",
        "≤ 0.1 ms (paper ~5 ms)",
    )
    table.add_row(
        "decision, 200 obstacles", f"{figures['decision_200_obstacles_ms']:.3f} ms", "≤ 1 ms"
    )
    for name in ("4_obstacles", "200_obstacles"):
        prev = figures.get(f"route_{name}_previous_ms")
        table.add_row(
            f"route search, {name.replace('_', ' ')}",
            f"{figures[f'route_{name}_ms']:.2f} ms"
            + (f" (previous code {prev:.1f} ms)" if prev is not None else ""),
            "≤ 5 ms",
        )
    prev_h = figures.get("route_hard_worlds_previous_median_ms")
    table.add_row(
        "route search, hard worlds (median / max)",
        f"{figures['route_hard_worlds_median_ms']:.2f} / {figures['route_hard_worlds_max_ms']:.2f}"
        " ms" + (f" (previous {prev_h:.1f} / {figures['route_hard_worlds_previous_max_ms']:.1f})"
                 if prev_h is not None else ""),
        "≤ 5 ms",
    )  # fmt: skip
    for mode in ("direct", "route"):
        if f"decision_{mode}_median_ms" in figures:
            table.add_row(
                f"plan-cycle decision, {mode} mode (median / max, hard worlds)",
                f"{figures[f'decision_{mode}_median_ms']:.2f} / "
                f"{figures[f'decision_{mode}_max_ms']:.2f} ms",
                "≤ 1 / ≤ 5 ms",
            )
    table.add_row(
        f"hard worlds reached ({figures['hard_worlds']})",
        f"{figures['hard_reached']:.0%}",
        "≥ 97 %",
    )
    table.add_row("load average (other users)", str(figures["load_average_1min"]), "")
    table.add_row("slowdown vs a quiet machine (4-obstacle decision)",
                  f"{figures['slowdown_vs_quiet']}×", "1×")  # fmt: skip
    table.add_row(
        f"random worlds reached ({figures['worlds']})",
        f"navigator {figures['navigator_success_rate']:.0%}"
        f" / paper's optimiser {figures['faithful_success_rate']:.0%}",
        "≥ 90 %",
    )
    table.add_row(
        "d_min violations",
        f"navigator {figures['navigator_dmin_violations']}"
        f" / paper's optimiser {figures['faithful_dmin_violations']}",
        "0",
    )
    Console().print(table)
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / "planner.json").write_text(json.dumps(figures, indent=2) + "\n")


if __name__ == "__main__":
    main()
