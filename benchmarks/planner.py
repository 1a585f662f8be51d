"""Direction planner: decisions, route searches and world success, beside the previous code.

    python benchmarks/planner.py [--quick]      # --quick: about 2 minutes on a busy 2-core machine

One core. The previous `planning` package (git PREVIOUS_COMMIT, loaded beside this one as
`planning_prev`) runs on the same scenes in the same run, so both see the same neighbours.
Every timing is reported as wall-clock and as the thread's CPU time (`time.thread_time`: what
a busy neighbour cannot add to, except by cache and memory contention). Route searches: the
fastest of a few repeats. Plan-cycle decisions over hard worlds in every navigator mode: each
decision repeated on copies of the navigator, the fastest kept (the raw wall-clock figures,
neighbours included, are `octonav eval planner`'s).
"""

from __future__ import annotations

import argparse
import copy
import importlib
import json
import os
import platform
import re
import subprocess
import sys
import tempfile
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

# The planner before this round of issue 18.4 (main when it began), timed beside this one.
PREVIOUS_COMMIT = "6eb0b16"

RESULTS = Path(__file__).resolve().parent / "results"


def median_ms(fn: Callable[[], object], *, number: int, repeat: int) -> float:
    """Median over `repeat` runs of the mean time of `number` calls, in milliseconds."""
    runs = timeit.repeat(fn, number=number, repeat=repeat)
    return float(np.median(runs) / number * 1e3)


def decision_times(quick: bool, prev: ModuleType | None = None) -> dict[str, float]:
    """One decision: experiment 1's 4 obstacles (all within reach), and 200 random ones; the
    4-obstacle one also with the previous code (the slowdown yardstick's)."""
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
    before: dict[str, float] = {}
    if prev is not None:
        before["decision_4_obstacles_previous_ms"] = median_ms(
            lambda: prev.choose_direction(position, yaw, target, obstacles4, cfg),
            number=number,
            repeat=repeat,
        )
    return {
        **before,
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


def previous_planning() -> ModuleType | None:
    """The `planning` package as of PREVIOUS_COMMIT, importable as `planning_prev` (None
    outside git)."""
    root = Path(__file__).resolve().parents[1]
    target = Path(tempfile.mkdtemp(prefix="planning_prev_"))
    try:
        archive = subprocess.run(
            ["git", "archive", PREVIOUS_COMMIT, "planning"], cwd=root, capture_output=True,
            check=True,
        ).stdout  # fmt: skip
        subprocess.run(["tar", "-x", "-C", str(target)], input=archive, check=True)
    except (OSError, subprocess.CalledProcessError):
        return None
    package = target / "planning_prev"
    (target / "planning").rename(package)
    for source in package.rglob("*.py"):
        text = re.sub(r"\bplanning\.", "planning_prev.", source.read_text())
        source.write_text(re.sub(r"from planning import", "from planning_prev import", text))
    sys.path.insert(0, str(target))
    return importlib.import_module("planning_prev")


def timed(fn: Callable[[], object], repeat: int) -> tuple[float, float]:
    """The fastest of `repeat` calls: (wall ms, CPU ms of this thread)."""
    wall = cpu = float("inf")
    for _ in range(repeat):
        t, c = time.perf_counter(), time.thread_time()
        fn()
        wall = min(wall, time.perf_counter() - t)
        cpu = min(cpu, time.thread_time() - c)
    return wall * 1e3, cpu * 1e3


def route_times(quick: bool, prev: ModuleType | None) -> dict[str, float]:
    """One route search from scratch, as the navigator asks for it: 4 obstacles (experiment
    1), 200 random ones, and the first search of each hard world; the previous code on the
    same scenes."""
    robot = load_robot()
    cfg = robot.planner
    rng = np.random.default_rng(1)
    clutter = np.column_stack(
        [rng.uniform(-6, 6, 200), rng.uniform(1, 12, 200), rng.uniform(0.1, 0.3, 200)]
    )
    scenes = {
        "4_obstacles": (np.zeros(2), np.array([0.0, 8.0]),
                        load_scenario("experiment1").circles_at(0.0)[:, :3]),
        "200_obstacles": (np.array([0.0, -1.5]), np.array([0.0, 13.5]), clutter),
    }  # fmt: skip
    # Seed 7: the eval's worlds (seed 5 never returns: door_world's clutter finds no place).
    hard = make_worlds(8 if quick else 40, seed=7, robot=robot, kinds=("hard",))
    repeat = 3 if quick else 5
    yaw = np.pi / 2

    def search(package: ModuleType, a: np.ndarray, b: np.ndarray, obs: np.ndarray) -> object:
        # The navigator's own call (a fresh navigator: nothing cached).
        nav = package.Navigator(cfg, b)
        return nav._route_field(a, yaw, obs)

    packages = {"": sys.modules["planning"]}
    if prev is not None:
        packages["_previous"] = prev
    out: dict[str, float] = {}
    for suffix, package in packages.items():
        for name, (a, b, obs) in scenes.items():
            wall, cpu = timed(partial(search, package, a, b, obs), repeat)
            out[f"route_{name}{suffix}_ms"] = wall
            out[f"route_{name}{suffix}_cpu_ms"] = cpu
        walls, cpus = [], []
        for _, world in hard:
            a, b, obs = np.array(world.start), np.array(world.target), static_circles(world)
            wall, cpu = timed(partial(search, package, a, b, obs), repeat)
            walls.append(wall)
            cpus.append(cpu)
        out[f"route_hard_worlds{suffix}_median_ms"] = float(np.median(walls))
        out[f"route_hard_worlds{suffix}_max_ms"] = float(np.max(walls))
        out[f"route_hard_worlds{suffix}_cpu_median_ms"] = float(np.median(cpus))
        out[f"route_hard_worlds{suffix}_cpu_max_ms"] = float(np.max(cpus))
    out["route_hard_worlds"] = len(hard)
    return out


class _BestOf:
    """Steps a navigator; each decision is also timed on `n` copies and the fastest kept.
    Between cycles the closed loop goes on with a pending route search (`advance_search`,
    once per 10 Hz frame, as every robot loop does): each such call is timed once, as it
    runs (wall and CPU), apart from the decisions."""

    def __init__(self, nav: Navigator, n: int) -> None:
        self.nav, self.n = nav, n
        self.times: list[tuple[float, float]] = []  # (wall ms, CPU ms)
        self.modes: list[str] = []
        self.background: list[tuple[float, float]] = []  # advance_search calls (wall, CPU)
        self.standing = 0  # cycles stood while a search went on

    def advance_search(self, budget: float | None = None) -> bool:
        t, c = time.perf_counter(), time.thread_time()
        pending = bool(self.nav.advance_search(budget))
        self.background.append(((time.perf_counter() - t) * 1e3, (time.thread_time() - c) * 1e3))
        return pending

    def step(self, position: np.ndarray, yaw: float, obstacles: np.ndarray) -> CyclePlan:
        wall = cpu = float("inf")
        for _ in range(self.n):
            # The (frozen) config is shared, not copied, as in the robot's own loop: a copied
            # config would miss every per-config cache (robot circles, candidate grids).
            twin = copy.deepcopy(self.nav, {id(self.nav.config): self.nav.config})
            t, c = time.perf_counter(), time.thread_time()
            twin.step(position, yaw, obstacles)
            wall = min(wall, time.perf_counter() - t)
            cpu = min(cpu, time.thread_time() - c)
        plan = self.nav.step(position, yaw, obstacles)
        if plan.status == "walking":  # a decision (not the final `reached` check)
            self.times.append((wall * 1e3, cpu * 1e3))
            self.modes.append(plan.mode)
            self.standing += plan.reason == "searching for a route"
        return plan


def hard_world_decisions(quick: bool, prev: ModuleType | None) -> dict[str, float]:
    """Plan-cycle decisions of the navigator over hard worlds, per mode (the plan's): median
    and max, wall-clock and CPU; the previous navigator on the same worlds."""
    robot = load_robot()
    worlds = make_worlds(10 if quick else 40, seed=9, robot=robot, kinds=("hard",))
    navigators = {"": Navigator}
    if prev is not None:
        navigators["_previous"] = prev.Navigator
    out: dict[str, float] = {"hard_worlds": len(worlds)}
    for suffix, make in navigators.items():
        times: dict[str, list[tuple[float, float]]] = {"direct": [], "route": []}
        reached = standing = 0
        background: list[tuple[float, float]] = []
        for _, world in worlds:
            rec = _BestOf(make(robot.planner, np.array(world.target),
                               max_cycles=world.max_cycles), 2 if quick else 3)  # fmt: skip
            result = run_closed_loop(world, robot, navigator=rec)
            reached += result.reached
            standing += rec.standing
            background += rec.background
            for mode, t in zip(rec.modes, rec.times, strict=True):
                times[mode].append(t)
        out[f"hard_reached{suffix}"] = reached / len(worlds)
        out[f"standing_cycles{suffix}"] = standing
        if background:
            wall, cpu = np.array(background).T
            out[f"background{suffix}_max_ms"] = float(np.max(wall))
            out[f"background{suffix}_cpu_max_ms"] = float(np.max(cpu))
            out[f"background{suffix}_median_ms"] = float(np.median(wall))
            out[f"background{suffix}_count"] = len(background)
        for mode, values in times.items():
            if values:
                wall, cpu = np.array(values).T
                out[f"decision_{mode}{suffix}_median_ms"] = float(np.median(wall))
                out[f"decision_{mode}{suffix}_max_ms"] = float(np.max(wall))
                out[f"decision_{mode}{suffix}_cpu_median_ms"] = float(np.median(cpu))
                out[f"decision_{mode}{suffix}_cpu_max_ms"] = float(np.max(cpu))
                out[f"decision_{mode}{suffix}_count"] = len(values)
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


def _pair(figures: dict[str, float | str], stem: str, stat: str = "") -> tuple[str, str]:
    """'wall (cpu) ms' of one figure now and with the previous code, as far as the run has."""
    tail = f"_{stat}" if stat else ""

    def one(suffix: str) -> str:
        wall = figures.get(f"{stem}{suffix}{tail}_ms")
        cpu = figures.get(f"{stem}{suffix}_cpu{tail}_ms")
        if wall is None:
            return "—"
        return f"{float(wall):.2f}" + (f" ({float(cpu):.2f})" if cpu is not None else "") + " ms"

    return one(""), one("_previous")


def main() -> None:
    """Run, print a table, write benchmarks/results/planner.json."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repetitions and worlds")
    args = parser.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})  # one core
    load_before = os.getloadavg()[0]
    started = time.perf_counter()
    prev = previous_planning()
    figures: dict[str, float | str] = {
        **decision_times(args.quick, prev),
        **route_times(args.quick, prev),
        **hard_world_decisions(args.quick, prev),
        **success_rates(40 if args.quick else 200),
    }
    figures["previous_commit"] = PREVIOUS_COMMIT if prev is not None else "unavailable"
    figures["machine"] = (
        f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, one used"
    )
    figures["load_average_1min"] = f"{load_before:.1f} before, {os.getloadavg()[0]:.1f} after"
    figures["run_s"] = round(time.perf_counter() - started, 1)
    # A yardstick for the neighbours' load: the same 4-obstacle decision took 0.088 ms on a
    # quiet machine (README); every figure of this run is slowed by about this factor. Timed
    # with the previous code where it is loaded (the code the 0.088 ms was measured with: the
    # current one is faster, which would read as a quieter machine).
    yardstick = figures.get("decision_4_obstacles_previous_ms", figures["decision_4_obstacles_ms"])
    figures["slowdown_vs_quiet"] = round(float(yardstick) / 0.088, 1)
    table = Table(title="octonav planner: wall ms (CPU ms), fastest of repeats, one core")
    table.add_column("measure")
    table.add_column("now", justify="right")
    table.add_column(f"previous ({PREVIOUS_COMMIT})", justify="right")
    table.add_column("target", justify="right")
    before = figures.get("decision_4_obstacles_previous_ms")
    table.add_row("decision, 4 obstacles", f"{figures['decision_4_obstacles_ms']:.3f} ms",
                  "—" if before is None else f"{float(before):.3f} ms",
                  "≤ 0.1 ms (paper ~5 ms)")  # fmt: skip
    table.add_row("decision, 200 obstacles", f"{figures['decision_200_obstacles_ms']:.3f} ms",
                  "", "≤ 1 ms")  # fmt: skip
    for name in ("4_obstacles", "200_obstacles"):
        table.add_row(f"route search from scratch, {name.replace('_', ' ')}",
                      *_pair(figures, f"route_{name}"), "≤ 5 ms")  # fmt: skip
    for stat in ("median", "max"):
        label = f"route search from scratch, {figures['route_hard_worlds']} hard worlds, {stat}"
        table.add_row(label, *_pair(figures, "route_hard_worlds", stat), "≤ 5 ms")
    for mode in ("direct", "route"):
        for stat, target in (("median", "≤ 1 ms"), ("max", "≤ 5 ms")):
            if f"decision_{mode}_{stat}_ms" in figures:
                count = figures.get(f"decision_{mode}_count", 0)
                label = f"plan-cycle decision, {mode} mode, {stat} ({count}, hard worlds)"
                table.add_row(label, *_pair(figures, f"decision_{mode}", stat), target)
    if "background_max_ms" in figures:
        label = (f"between-cycle search call, max ({figures.get('background_count', 0)},"
                 " hard worlds)")  # fmt: skip
        table.add_row(label, *_pair(figures, "background", "max"), "≤ 5 ms")
    table.add_row("cycles stood while searching (hard worlds)",
                  str(figures.get("standing_cycles", "—")),
                  str(figures.get("standing_cycles_previous", "—")), "few")  # fmt: skip
    previous = float(figures.get("hard_reached_previous", float("nan")))
    table.add_row(f"hard worlds reached ({figures['hard_worlds']})",
                  f"{figures['hard_reached']:.0%}", f"{previous:.0%}", "≥ 97 %")  # fmt: skip
    table.add_row(
        f"random worlds reached ({figures['worlds']})",
        f"navigator {figures['navigator_success_rate']:.0%}"
        f" / paper's optimiser {figures['faithful_success_rate']:.0%}", "", "≥ 90 %",
    )  # fmt: skip
    table.add_row(
        "d_min violations",
        f"navigator {figures['navigator_dmin_violations']}"
        f" / paper's optimiser {figures['faithful_dmin_violations']}", "", "0",
    )  # fmt: skip
    table.add_row("load average (other users)", str(figures["load_average_1min"]), "", "")
    table.add_row("slowdown vs a quiet machine (4-obstacle decision)",
                  f"{figures['slowdown_vs_quiet']}×", "", "1×")  # fmt: skip
    table.add_row("this run", f"{figures['run_s']} s", "", "")
    Console().print(table)
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / "planner.json").write_text(json.dumps(figures, indent=2) + "\n")


if __name__ == "__main__":
    main()
