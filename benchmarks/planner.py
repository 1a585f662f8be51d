"""Direction planner: one decision with 4 and 200 obstacles, and random-world success rates.

    python benchmarks/planner.py [--quick]

Median of repeated runs on one core. The paper quotes ~5 ms per decision.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import timeit
from collections.abc import Callable
from pathlib import Path

import numpy as np
from rich.console import Console
from rich.table import Table

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from octonav.config import load_robot  # noqa: E402
from octonav.runs.closed_loop import run_closed_loop  # noqa: E402
from octonav.sim.random_worlds import random_field  # noqa: E402
from octonav.sim.scenario import load_scenario  # noqa: E402
from planning import choose_direction  # noqa: E402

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
    figures: dict[str, float | str] = {
        **decision_times(args.quick),
        **success_rates(40 if args.quick else 200),
    }
    figures["machine"] = (
        f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, one used"
    )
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
