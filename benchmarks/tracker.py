"""Obstacle tracker: one `Tracker.update` (through `perception.memory.observe`) at 10/50/200 tracks.

    python benchmarks/tracker.py [--quick]

Static clutter plus a fifth moving, 10 % missed per frame, an all-round LiDAR view; the median
of many updates after the tracks have settled. Target (issue 16): ≤ 1 ms per update with 200.
Also times KISS-ICP (`octonav.runs.odometry.LidarOdometry`) per simulated VLP-16 scan.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
from rich.console import Console
from rich.table import Table

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from octonav.sim.sensing import VLP16_VIEW  # noqa: E402
from perception.memory import observe  # noqa: E402
from perception.tracking import Tracker  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results"


def tracker_ms(n: int, frames: int, seed: int = 0, make: Any = Tracker) -> dict[str, float]:
    """Median and p95 ms of one update with `n` obstacles in view (tracker from `make`)."""
    rng = np.random.default_rng(seed)
    side = max(3.0, np.sqrt(n) * 1.2)  # ≥ 1.2 m apart on average: distinct tracks
    truth = np.c_[rng.uniform(-side, side, (n, 2)), rng.uniform(0.1, 0.4, n)]
    speed = np.where(rng.random((n, 1)) < 0.2, rng.normal(0, 0.1, (n, 2)), 0.0)
    tracker = make()
    times, cpu = [], []
    for k in range(frames):
        t = 0.1 * k
        seen = rng.random(n) > 0.1
        circles = truth[seen].copy()
        circles[:, :2] += speed[seen] * t + rng.normal(0, 0.02, (int(seen.sum()), 2))
        tic, tic_cpu = time.perf_counter(), time.thread_time()
        observe(tracker, VLP16_VIEW, circles, np.zeros(2), 0.0, t)
        times.append(time.perf_counter() - tic)
        cpu.append(time.thread_time() - tic_cpu)
    settled = np.array(times[frames // 5 :]) * 1e3
    on_cpu = np.array(cpu[frames // 5 :]) * 1e3  # this thread's CPU time: less load-sensitive
    return {"tracks": len(tracker.tracked()), "median_ms": round(float(np.median(settled)), 4),
            "p95_ms": round(float(np.percentile(settled, 95)), 4),
            "cpu_median_ms": round(float(np.median(on_cpu)), 4)}  # fmt: skip


def kiss_icp_ms(scans: int) -> dict[str, float]:
    """KISS-ICP per simulated VLP-16 scan of the hall scenario, walking 0.02 m per scan."""
    from octonav.config import load_sensor
    from octonav.runs.odometry import LidarOdometry
    from octonav.sim.scenario import load_scenario
    from octonav.sim.sensors import Lidar, pose_matrix
    from octonav.sim.world import build_world

    world = build_world(load_scenario("hall"))
    mount = load_sensor("vlp16").extrinsic
    lidar, odometry, rng = Lidar(), LidarOdometry(), np.random.default_rng(0)
    times, points = [], 0
    for k in range(scans):
        cloud = lidar.scan(world, pose_matrix(0.02 * k, 0.0, 0.0, 0.0) @ mount, 0.1 * k, rng=rng)
        xyz = cloud.points()
        points = len(xyz)
        tic = time.perf_counter()
        odometry.update(xyz, mount)
        times.append(time.perf_counter() - tic)
    ms = np.array(times[2:]) * 1e3
    return {"scans": scans, "points_per_scan": points,
            "median_ms": round(float(np.median(ms)), 2),
            "p95_ms": round(float(np.percentile(ms, 95)), 2)}  # fmt: skip


def main() -> None:
    """Time the tracker at 10/50/200 tracks and KISS-ICP per scan; print and save."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="Fewer frames (a smoke run).")
    args = parser.parse_args()
    frames = 60 if args.quick else 200
    # The per-track loop it replaced (kept as the tests' oracle), timed alongside: the ratio
    # holds on a busy machine where the absolute figures do not.
    from tests.perception.reference_tracker import Tracker as Loop

    rows = [{"obstacles": n, **tracker_ms(n, frames),
             "loop_median_ms": tracker_ms(n, frames, make=Loop)["median_ms"]}
            for n in (10, 50, 200)]  # fmt: skip
    icp = kiss_icp_ms(10 if args.quick else 40)
    table = Table(title="Tracker.update via memory.observe (ms)")
    columns = ("obstacles", "tracks", "median_ms", "p95_ms", "cpu_median_ms", "loop_median_ms")
    for col in columns:
        table.add_column(col, justify="right")
    for row in rows:
        table.add_row(*(str(row[c]) for c in columns))
    console = Console()
    console.print(table)
    console.print(f"KISS-ICP per VLP-16 scan: {icp}")
    report = {"tracker": rows, "kiss_icp_vlp16": icp, "frames": frames,
              "load_average": os.getloadavg(), "cpus": os.cpu_count(),
              "python": platform.python_version(),
              "note": "shared 2-core machine, other jobs running: figures are noisy"}  # fmt: skip
    if not args.quick:
        RESULTS.mkdir(exist_ok=True)
        (RESULTS / "tracker.json").write_text(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()
