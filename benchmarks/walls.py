"""Planner with walls made of chains of small circles: decisions and route searches, 300 circles.

    python benchmarks/walls.py [--quick]

The doorway scenario's walls are turned into the circle chains perception makes of them
(`perception.circles.chain_circles` on points along each wall's faces, max_bulge 0.1 m), plus
its pillars and crates; the robot stands 1.5 m before the doorway, facing it. Median of
repeated runs on one core (planner.py's style). Writes benchmarks/results/walls.json.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import timeit
from pathlib import Path

import numpy as np
from rich.console import Console
from rich.table import Table

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from octonav.config import load_robot  # noqa: E402
from octonav.sim.scenario import Box, Cylinder, Wall, load_scenario  # noqa: E402
from perception.circles import chain_circles  # noqa: E402
from planning import choose_direction  # noqa: E402
from planning.geometry import robot_circle_offsets  # noqa: E402
from planning.route import plan_route  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results" / "walls.json"


def wall_chains(count: int, *, seed: int = 0) -> np.ndarray:
    """About `count` circles: the doorway's walls as chains (noisy face points), its other
    obstacles as their true circles; the chains are thinned or extended to `count` exactly."""
    rng = np.random.default_rng(seed)
    scenario = load_scenario("doorway")
    parts = []
    for obstacle in scenario.obstacles:
        if isinstance(obstacle, Wall):
            a, b = np.array(obstacle.start), np.array(obstacle.end)
            n = int(np.hypot(*(b - a)) / 0.02)
            s = rng.uniform(0.0, 1.0, n)[:, None]
            normal = np.array([-(b - a)[1], (b - a)[0]]) / np.hypot(*(b - a))
            side = rng.choice([-1.0, 1.0], n)[:, None] * obstacle.thickness / 2
            xy = a + s * (b - a) + side * normal + rng.normal(0.0, 0.01, (n, 2))
            parts.append(chain_circles(xy, 0.1))
        elif isinstance(obstacle, (Cylinder, Box)):
            parts.append(obstacle.circles_at(0.0)[:, :3])
    circles = np.vstack(parts)
    order = rng.permutation(len(circles))
    return circles[np.sort(order[:count])] if len(circles) >= count else circles


def main() -> None:
    """Time, print, write the JSON."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args()
    robot = load_robot()
    cfg = robot.planner
    position, yaw, target = np.array([0.0, 2.5]), np.pi / 2, np.array([0.0, 8.0])
    every = wall_chains(10_000)
    keep = np.hypot(every[:, 0] - position[0], every[:, 1] - position[1]) - every[:, 2] > 0.9
    every = every[keep]
    near = np.argsort(np.hypot(every[:, 0] - position[0], every[:, 1] - position[1]))
    circles300 = every[np.sort(near[:300])]  # the 300 nearest, as a memory would hold them
    offsets, radii = robot_circle_offsets(cfg, yaw)
    number, repeat = (50, 5) if args.quick else (400, 15)
    load_before = os.getloadavg()

    def timed(fn, n: int) -> float:  # noqa: ANN001
        return float(np.median(timeit.repeat(fn, number=n, repeat=repeat)) / n * 1e3)

    decision = timed(lambda: choose_direction(position, yaw, target, circles300, cfg), number)
    # The same decision with 300 random circles of planner.py's kind, in the same run: the load
    # of this shared machine scales both alike.
    rng = np.random.default_rng(0)
    spread = np.column_stack([rng.uniform(-6, 6, 3000), rng.uniform(-4, 10, 3000),
                              rng.uniform(0.1, 0.4, 3000)])  # fmt: skip
    spread = spread[np.hypot(*(spread[:, :2] - position).T) - spread[:, 2] > 0.9][:300]
    reference = timed(lambda: choose_direction(position, yaw, target, spread, cfg), number)
    clearance = cfg.d_min + cfg.navigator.route_margin_m
    resolution = cfg.navigator.route_resolution_m

    def search(circles: np.ndarray) -> np.ndarray | None:
        return plan_route(position, target, circles, offsets, radii, clearance=clearance,
                          resolution=resolution)  # fmt: skip

    route = search(circles300)
    route_ms = timed(lambda: search(circles300), max(1, number // 20))
    route_all_ms = timed(lambda: search(every), max(1, number // 40))
    through = None
    if route is not None:
        k = int(np.argmax(route[:, 1] > 4.0))
        through = bool(route[k, 1] > 4.0 and abs(route[k, 0]) < 1.0)
    report = {
        "benchmark": "walls",
        "quick": args.quick,
        "machine": {
            "python": platform.python_version(),
            "cpu_count": os.cpu_count(),
            "load_average_before": load_before,
            "load_average_after": os.getloadavg(),
        },  # fmt: skip
        "circles": len(circles300),
        "max_radius_m": float(circles300[:, 2].max()),
        "decision_300_circles_ms": decision,
        "decision_300_random_circles_ms": reference,
        "route_search_300_circles_ms": route_ms,
        "route_search_all_circles_ms": route_all_ms,
        "all_circles": len(every),
        "route_found": route is not None,
        "route_through_doorway": through,
        "targets_ms": {"decision": 1.0, "route_search": 5.0},
    }
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(report, indent=2) + "\n")
    table = Table(title="planner with wall chains (median, one core)")
    for col in ("figure", "value", "target"):
        table.add_column(col, justify="right")
    table.add_row("decision, 300 circles", f"{decision:.3f} ms", "≤ 1 ms")
    table.add_row("decision, 300 random circles (same run)", f"{reference:.3f} ms", "≤ 1 ms")
    table.add_row("route search, 300 circles", f"{route_ms:.2f} ms", "≤ 5 ms")
    table.add_row(f"route search, {len(every)} circles", f"{route_all_ms:.2f} ms", "≤ 5 ms")
    table.add_row("route through the doorway", str(through), "True")
    Console().print(table)
    print(
        f"wrote {RESULTS.relative_to(RESULTS.parents[2])}; load {load_before} → {os.getloadavg()}"
    )


if __name__ == "__main__":
    main()
