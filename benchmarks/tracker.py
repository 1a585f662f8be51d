"""Obstacle tracker: one `Tracker.update` (through `perception.memory.observe`) at 10/50/200 tracks.

    python benchmarks/tracker.py [--quick]      (about 1 min; --quick about 20 s)

Static clutter plus a fifth moving, 10 % missed per frame, an all-round LiDAR view; the median
of many updates after the tracks have settled. Target (issue 16): ≤ 1 ms per update with 200.
In the same run: the tracker and memory as they were before (`BEFORE`, read from git), and
the per-track loop it replaced (the tests' oracle); wall-clock and this thread's CPU-time
medians. Then the memory on the real VLP-16 bag's frames (hundreds of wall-chain circles each):
every circle a track (before / now) against `ObstacleMemory` (chains in the static layer). Also
times KISS-ICP (`octonav.runs.odometry.LidarOdometry`) per simulated VLP-16 scan, with the live
preset.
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
REPO = Path(__file__).resolve().parents[1]
SHARED = Path(os.environ.get("OCTONAV_SHARED_DATA", REPO.parent / "shared" / "data"))
REAL_BAG = SHARED / "velodyne_vlp16_rosbag2" / "1673400471837873222"
BEFORE = "6eb0b16"  # main before the fields × tracks tracker (issue 16 item 3): the "before"


def before_modules() -> tuple[Any, Any] | None:
    """`perception.tracking` and `perception.memory` as of BEFORE (git show), or None."""
    import importlib.util
    import subprocess
    import tempfile

    modules = []
    folder = Path(tempfile.mkdtemp(prefix="tracker-before-"))
    for name in ("tracking", "memory"):
        try:
            show = ["git", "-C", str(REPO), "show", f"{BEFORE}:perception/{name}.py"]
            text = subprocess.run(show, check=True, capture_output=True, text=True).stdout
        except (OSError, subprocess.CalledProcessError):
            return None
        path = folder / f"before_{name}.py"
        path.write_text(text)
        spec = importlib.util.spec_from_file_location(f"before_{name}", path)
        if spec is None or spec.loader is None:
            return None
        module = importlib.util.module_from_spec(spec)
        sys.modules[spec.name] = module  # dataclasses look their module up there
        spec.loader.exec_module(module)
        modules.append(module)
    return modules[0], modules[1]


def tracker_ms(
    n: int, frames: int, ways: dict[str, tuple[Any, Any]], seed: int = 0
) -> dict[str, dict[str, float]]:
    """Median and p95 ms of one update with `n` obstacles in view, for each way (a tracker
    maker and `memory.observe`'s like), interleaved frame by frame: the same load for all."""
    rng = np.random.default_rng(seed)
    side = max(3.0, np.sqrt(n) * 1.2)  # ≥ 1.2 m apart on average: distinct tracks
    truth = np.c_[rng.uniform(-side, side, (n, 2)), rng.uniform(0.1, 0.4, n)]
    speed = np.where(rng.random((n, 1)) < 0.2, rng.normal(0, 0.1, (n, 2)), 0.0)
    trackers = {name: make() for name, (make, _) in ways.items()}
    times: dict[str, list[float]] = {name: [] for name in ways}
    cpu: dict[str, list[float]] = {name: [] for name in ways}
    for k in range(frames):
        t = 0.1 * k
        seen = rng.random(n) > 0.1
        circles = truth[seen].copy()
        circles[:, :2] += speed[seen] * t + rng.normal(0, 0.02, (int(seen.sum()), 2))
        order = list(ways) if k % 2 else list(reversed(ways))  # neither always runs first
        for name in order:
            fold = ways[name][1]
            tic, tic_cpu = time.perf_counter(), time.thread_time()
            fold(trackers[name], VLP16_VIEW, circles, np.zeros(2), 0.0, t)
            times[name].append(time.perf_counter() - tic)
            cpu[name].append(time.thread_time() - tic_cpu)
    out = {}
    for name in ways:
        settled = np.array(times[name][frames // 5 :]) * 1e3
        on_cpu = np.array(cpu[name][frames // 5 :]) * 1e3  # this thread's CPU time
        out[name] = {"tracks": len(trackers[name].tracked()),
                     "median_ms": round(float(np.median(settled)), 4),
                     "p95_ms": round(float(np.percentile(settled, 95)), 4),
                     "cpu_median_ms": round(float(np.median(on_cpu)), 4)}  # fmt: skip
    return out


def real_frames() -> list[np.ndarray]:
    """The real VLP-16 bag's frames as map-frame circles (base_link: the sensor stood still)."""
    from octonav.config import load_sensor
    from octonav.runs.processing import detect_frame
    from octonav.sources import open_source

    config = load_sensor("vlp16")
    with open_source(REAL_BAG) as source:
        return [np.asarray(detect_frame(f, config).circles)[:, :3] for f in source]


def memory_ms(
    frames: list[np.ndarray], updates: int, ways: dict[str, tuple[Any, Any]]
) -> dict[str, dict[str, float]]:
    """Median ms of one memory update over the real frames, cycled (0.1 s apart), per way
    (maker, fold), interleaved."""
    from octonav.config import load_sensor
    from perception.memory import view_of

    config = load_sensor("vlp16")
    view = view_of(config, config.extrinsic)
    memories = {name: make() for name, (make, _) in ways.items()}
    times: dict[str, list[float]] = {name: [] for name in ways}
    sizes: dict[str, int] = {}
    for k in range(updates):
        for name in list(ways) if k % 2 else list(reversed(ways)):
            tic = time.perf_counter()
            out = ways[name][1](memories[name], view, frames[k % len(frames)], np.zeros(2), 0.0,
                                0.1 * k)  # fmt: skip
            times[name].append(time.perf_counter() - tic)
            sizes[name] = len(out)
    result = {}
    for name in ways:
        ms = np.array(times[name][updates // 5 :]) * 1e3
        result[name] = {"median_ms": round(float(np.median(ms)), 3),
                        "p95_ms": round(float(np.percentile(ms, 95)), 3),
                        "remembered": sizes[name]}  # fmt: skip
    return result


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
    load_before = os.getloadavg()
    # The per-track loop it replaced (kept as the tests' oracle), timed alongside: the ratio
    # holds on a busy machine where the absolute figures do not.
    from octonav.config import load_sensor
    from perception.memory import ObstacleMemory, static_config_for
    from tests.perception.reference_tracker import Tracker as Loop

    before = before_modules()
    ways: dict[str, tuple[Any, Any]] = {"now": (Tracker, observe)}
    if before is not None:
        ways["before"] = (before[0].Tracker, before[1].observe)
    rows = []
    for n in (10, 50, 200):
        got = tracker_ms(n, frames, {**ways, "loop": (Loop, observe)})
        row: dict[str, Any] = {"obstacles": n, **got["now"]}
        if "before" in got:
            row["before_median_ms"] = got["before"]["median_ms"]
            ratio = got["before"]["median_ms"] / got["now"]["median_ms"]
            row["speedup_vs_before"] = round(ratio, 2)
            row["before_cpu_median_ms"] = got["before"]["cpu_median_ms"]
        row["loop_median_ms"] = got["loop"]["median_ms"]
        rows.append(row)
    circles = real_frames()
    static = static_config_for(load_sensor("vlp16"))
    updates = 40 if args.quick else 120
    memory_ways = {"memory_now": (lambda: ObstacleMemory(static=static), observe),
                   "tracks_only_now": (Tracker, observe)}  # fmt: skip
    if before is not None:
        memory_ways["tracks_only_before"] = ways["before"]
        old_static = before[1].static_config_for(load_sensor("vlp16"))
        memory_ways["memory_before"] = (lambda: before[1].ObstacleMemory(static=old_static),
                                        before[1].observe)  # fmt: skip
    real: dict[str, Any] = {"circles_per_frame": [len(c) for c in circles],
                            **memory_ms(circles, updates, memory_ways)}  # fmt: skip
    icp = kiss_icp_ms(10 if args.quick else 40)
    table = Table(title="Tracker.update via memory.observe (ms)")
    columns = ("obstacles", "tracks", "median_ms", "p95_ms", "cpu_median_ms", "before_median_ms",
               "before_cpu_median_ms", "speedup_vs_before", "loop_median_ms")  # fmt: skip
    for col in columns:
        table.add_column(col, justify="right")
    for row in rows:
        table.add_row(*(str(row.get(c, "—")) for c in columns))
    console = Console()
    console.print(table)
    console.print(f"Memory per real VLP-16 frame ({real['circles_per_frame']} circles): {real}")
    console.print(f"KISS-ICP per VLP-16 scan: {icp}")
    console.print(f"load average before {load_before}, after {os.getloadavg()}")
    report = {"tracker": rows, "real_vlp16_memory": real, "kiss_icp_vlp16": icp, "frames": frames,
              "before": BEFORE,
              "load_average_before": load_before, "load_average": os.getloadavg(),
              "cpus": os.cpu_count(),
              "python": platform.python_version(),
              "note": "shared 2-core machine, other jobs running: figures are noisy"}  # fmt: skip
    if not args.quick:
        RESULTS.mkdir(exist_ok=True)
        (RESULTS / "tracker.json").write_text(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()
