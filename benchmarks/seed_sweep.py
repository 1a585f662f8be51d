"""Seed sweep: the randomised parts (sensor noise, RANSAC draws) over many seeds, not one.

Run: `python benchmarks/seed_sweep.py [--seeds 200] [--loops 30] [--quick]`. The tests hold
a short sweep (5 perception seeds, 3 closed-loop seeds); this is the long one. For each seed
the raycast scenes of `tests/perception/test_synthetic.py` get fresh sensor noise and a fresh
RANSAC seed; the closed loop walks experiment 4 with the simulated VLP-16's range noise.
Writes `benchmarks/results/seed_sweep.json` and prints a table.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # one core, like the other benchmarks

import argparse  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

REPO = Path(__file__).resolve().parent.parent
sys.path[0] = str(REPO)  # import the packages, not the benchmarks folder's files

import numpy as np  # noqa: E402
from rich.console import Console  # noqa: E402
from rich.table import Table  # noqa: E402

from octonav.config import load_robot, load_sensor  # noqa: E402
from octonav.runs.closed_loop import run_closed_loop  # noqa: E402
from octonav.sim.scenario import load_scenario  # noqa: E402
from octonav.sim.sensing import make_sensing  # noqa: E402
from perception import Detection, Intrinsics, detect  # noqa: E402

RESULTS = REPO / "benchmarks" / "results" / "seed_sweep.json"
KINECT = Intrinsics(640, 480, 525.0, 525.0, 319.5, 239.5)
LIDAR_CYLINDERS = [(4.0, 1.0, 0.15), (6.0, -2.0, 0.3), (-5.0, 3.0, 0.25), (2.5, -1.5, 0.1),
                   (-3.0, -6.0, 0.4)]  # fmt: skip
KINECT_CYLINDERS = [(2.0, 0.3, 0.15), (3.0, -0.6, 0.25), (2.6, 0.9, 0.2)]
TOLERANCE_M = 0.03  # the tests' "found within 3 cm"


def errors(result: Detection, truth: list[tuple[float, float, float]]) -> tuple[float, float, bool]:
    """Worst centre and radius error over the true cylinders, and whether the count is right."""
    centre, radius = 0.0, 0.0
    for x, y, r in truth:
        gap = np.hypot(result.circles[:, 0] - x, result.circles[:, 1] - y)
        k = int(np.argmin(gap)) if len(gap) else -1
        centre = max(centre, float(gap[k]) if k >= 0 else np.inf)
        radius = max(radius, abs(float(result.circles[k, 2]) - r) if k >= 0 else np.inf)
    return centre, radius, len(result.circles) == len(truth)


def perception_sweep(seeds: int) -> list[dict]:
    """Both raycast scenes, `seeds` noise + RANSAC seeds each."""
    from tests.perception.scenes import Scene, depth_frame, lidar_scan

    lidar = Scene()
    for x, y, r in LIDAR_CYLINDERS:
        lidar.add_cylinder(x, y, r)
    kinect = Scene(ground_size_m=20.0)
    for x, y, r in KINECT_CYLINDERS:
        kinect.add_cylinder(x, y, r)
    vlp16, kinect_cfg = load_sensor("vlp16"), load_sensor("kinect-v1")
    rows = []
    for name in ("VLP-16 raycast, 5 cylinders", "Kinect raycast, 3 cylinders"):
        per_seed = []
        for seed in range(seeds):
            if name.startswith("VLP"):
                points, _ = lidar_scan(lidar, height_m=1.1, seed=seed)
                result = detect(points, vlp16.with_updates(ground={"seed": seed}))
                truth = LIDAR_CYLINDERS
            else:
                cfg = kinect_cfg.with_updates(ground={"seed": seed})
                depth, _ = depth_frame(kinect, KINECT, cfg.extrinsic, seed=seed)
                result = detect(depth, cfg, intrinsics=KINECT)
                truth = KINECT_CYLINDERS
            tilt_deg = result.ground.tilt_deg if result.ground is not None else np.inf
            per_seed.append((*errors(result, truth), tilt_deg))
        table = np.array(per_seed, dtype=float)  # (seeds, 4): centre, radius, count ok, tilt
        centre, radius, count, tilt = table.T
        ok = (centre < TOLERANCE_M) & (radius < TOLERANCE_M) & (count > 0) & (tilt < 0.5)
        rows.append({
            "case": name, "seeds": seeds, "pass_rate": float(ok.mean()),
            "failing_seeds": [int(s) for s in np.flatnonzero(~ok)],
            "centre_error_m": {"median": float(np.median(centre)), "max": float(centre.max())},
            "radius_error_m": {"median": float(np.median(radius)), "max": float(radius.max())},
            "count_right_rate": float(count.mean()), "ground_tilt_deg_max": float(tilt.max()),
        })  # fmt: skip
    return rows


def closed_loop_sweep(loops: int) -> dict:
    """Experiment 4 with the simulated VLP-16 for `loops` noise seeds."""
    scenario, robot = load_scenario("experiment4"), load_robot()
    reached, clearance, matched = [], [], []
    for seed in range(loops):
        result = run_closed_loop(
            scenario, robot, sensing=make_sensing(scenario, "vlp16", robot, seed=seed)
        )
        reached.append(bool(result.reached and not result.collided))
        clearance.append(result.min_clearance_m)
        perception = result.perception or {}
        matched.append(perception.get("matched") == 3)
    ok = np.array(reached) & (np.array(clearance) > robot.planner.d_min) & np.array(matched)
    return {
        "case": "experiment 4 closed loop, simulated VLP-16", "seeds": loops,
        "pass_rate": float(ok.mean()), "failing_seeds": [int(s) for s in np.flatnonzero(~ok)],
        "min_clearance_m": {"min": float(np.min(clearance)), "median": float(np.median(clearance))},
    }  # fmt: skip


def main() -> None:
    """Run both sweeps, print a table, write the JSON."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=200, help="perception seeds per scene")
    parser.add_argument("--loops", type=int, default=30, help="closed-loop seeds")
    parser.add_argument("--quick", action="store_true", help="20 seeds and 5 loops")
    args = parser.parse_args()
    if args.quick:
        args.seeds, args.loops = 20, 5
    start = time.perf_counter()
    rows = [*perception_sweep(args.seeds), closed_loop_sweep(args.loops)]
    report = {"rows": rows, "load_avg_1min": os.getloadavg()[0],
              "seconds": time.perf_counter() - start}  # fmt: skip
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(report, indent=1) + "\n")
    title = f"seed sweep ({report['seconds']:.0f} s, load {report['load_avg_1min']:.1f})"
    table = Table(title=title)
    for col in ("case", "seeds", "pass rate", "failing seeds", "worst"):
        table.add_column(col)
    for row in rows:
        worst = (
            f"centre {row['centre_error_m']['max'] * 1e3:.1f} mm, radius "
            f"{row['radius_error_m']['max'] * 1e3:.1f} mm"
            if "centre_error_m" in row
            else f"clearance {row['min_clearance_m']['min']:.3f} m"
        )
        table.add_row(row["case"], str(row["seeds"]), f"{row['pass_rate']:.3f}",
                      str(row["failing_seeds"][:10]), worst)  # fmt: skip
    Console().print(table)


if __name__ == "__main__":
    main()
