"""Ground RANSAC benchmark: right/wrong planes over many seeds, and the ground stage's time.

Run: `python benchmarks/ground_ransac.py [--seeds 1000] [--repeats 30] [--quick]`.
1. Seed sweep: a 20 m × 20 m grid of 4000 cells, a share of them level ground (1 cm noise),
   the rest clutter 0.2–2 m above it; each preset's ground section, each seed a new scene and
   a new RANSAC seed. A plane within 1° and 3 cm of the truth is right; any other plane
   returned is wrong; none is "no ground". The adaptive count against the fixed one it
   replaced (the same first batch, no more).
2. The ground stage (plane search on the grid's cells) on real and raycast frames: the
   adaptive search against the fixed-count algorithm it replaced, interleaved, one thread,
   CPU time; Patchwork++ (ground only) on the SemanticKITTI scans in the same run.
Writes `benchmarks/results/ground_ransac.json` and prints the tables.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # one core, as the other benchmarks

import argparse  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable  # noqa: E402
from functools import partial  # noqa: E402
from pathlib import Path  # noqa: E402

REPO = Path(__file__).resolve().parent.parent
sys.path[0] = str(REPO)  # import the repository's packages, not an installed copy

import numpy as np  # noqa: E402
from rich.console import Console  # noqa: E402
from rich.table import Table  # noqa: E402

from octonav.config import load_sensor  # noqa: E402
from perception import GroundConfig, GroundPlane, PerceptionConfig, detect  # noqa: E402
from perception.ground import _plane_from_triples, grid_candidates, search_ground  # noqa: E402

SHARED = REPO.parent / "shared" / "data"
RESULTS = REPO / "benchmarks" / "results" / "ground_ransac.json"
PRESETS = ("kinect-v1", "vlp16", "kitti-hdl64")
FIXED_BEFORE = {"kinect-v1": 64, "vlp16": 64, "kitti-hdl64": 128}  # the presets' counts before


def scene(fraction: float, seed: int, n: int = 4000) -> np.ndarray:
    """`(n, 3)` grid cells: `fraction` level ground (z ≈ 0), the rest clutter 0.2–2 m up."""
    rng = np.random.default_rng(seed)
    n_ground = int(n * fraction)
    xy = rng.uniform(-10, 10, (n, 2))
    z = rng.normal(0, 0.01, n)
    z[n_ground:] += rng.uniform(0.2, 2.0, n - n_ground)
    return np.column_stack([xy, z])


def _svd_plane(points: np.ndarray) -> tuple[np.ndarray, float]:
    # The least squares the fixed-count algorithm used (an SVD of the centred points).
    centre = points.mean(axis=0)
    _, _, vt = np.linalg.svd(points - centre, full_matrices=False)
    normal = vt[2] if vt[2, 2] >= 0 else -vt[2]
    return normal, float(-normal @ centre)


def fixed_count_plane(
    candidates: np.ndarray, config: GroundConfig, hypotheses: int
) -> GroundPlane | None:
    """The algorithm the adaptive count replaced: `hypotheses` planes, no more, all scored.

    Kept verbatim (tilt within the search limit, then the presets' 15-25°; height within
    height_tolerance_m; least squares) as the reference for time and for failures.
    """
    rng = np.random.default_rng(config.seed)
    sample = candidates
    if len(candidates) > config.sample_points:
        sample = candidates[rng.choice(len(candidates), config.sample_points, replace=False)]
    picks = rng.integers(0, len(sample), size=(hypotheses, 3))
    normal, offset, valid = _plane_from_triples(
        sample[picks[:, 0]], sample[picks[:, 1]], sample[picks[:, 2]]
    )

    def acceptable(n: np.ndarray, d: np.ndarray) -> np.ndarray:
        ok = n[:, 2] >= np.cos(np.radians(config.search_tilt_deg))
        if config.expected_height_m is not None and config.height_tolerance_m is not None:
            z0 = -d / np.maximum(n[:, 2], 1e-9)
            ok &= np.abs(z0 - config.expected_height_m) <= config.height_tolerance_m
        return ok

    valid &= acceptable(normal, offset)
    if not valid.any():
        return None
    normal, offset = normal[valid], offset[valid]
    score = (np.abs(sample @ normal.T + offset) < config.distance_threshold_m).sum(axis=0)
    best = int(np.argmax(score))
    n_best, d_best = normal[best], float(offset[best])
    for _ in range(config.refine_iterations):
        inliers = np.abs(candidates @ n_best + d_best) < config.distance_threshold_m
        if inliers.sum() < 3:
            break
        n_new, d_new = _svd_plane(candidates[inliers])
        if not acceptable(n_new[None], np.array([d_new]))[0]:
            break
        n_best, d_best = n_new, d_new
    inliers = np.abs(candidates @ n_best + d_best) < config.distance_threshold_m
    fraction = float(inliers.mean())
    if fraction < config.min_inlier_fraction or inliers.sum() < 3:
        return None
    return GroundPlane(normal=n_best, offset=d_best, inlier_fraction=fraction)


def classify(plane: GroundPlane | None) -> str:
    """right (within 1° and 3 cm of the level ground at z = 0), wrong, or none."""
    if plane is None:
        return "none"
    return "right" if plane.tilt_deg < 1.0 and abs(plane.height_m) < 0.03 else "wrong"


def sweep(preset: str, fraction: float, seeds: int) -> list[dict]:
    """Right / wrong / none counts over `seeds` scenes, fixed count and adaptive."""
    ground = load_sensor(preset).ground
    rows = []
    for method in ("fixed count (before)", "adaptive"):
        counts = {"right": 0, "wrong": 0, "none": 0}
        drawn, cpu = [], []
        for seed in range(seeds):
            config = ground.model_copy(update={"seed": seed})
            cells = scene(fraction, seed)
            start = time.process_time()
            if method == "adaptive":
                search = search_ground(cells, config)
                plane, hypotheses = search.plane, search.hypotheses
            else:
                hypotheses = FIXED_BEFORE[preset]
                plane = fixed_count_plane(cells, config, hypotheses)
            cpu.append(time.process_time() - start)
            counts[classify(plane)] += 1
            drawn.append(hypotheses)
        rows.append({
            "preset": preset, "ground_share": fraction, "seeds": seeds, "method": method,
            **counts, "right_rate": counts["right"] / seeds, "wrong_rate": counts["wrong"] / seeds,
            "hypotheses_mean": float(np.mean(drawn)), "hypotheses_max": int(np.max(drawn)),
            "cpu_ms_median": float(np.median(cpu) * 1e3),
        })  # fmt: skip
    return rows


def interleaved_ms(runs: dict[str, Callable[[], object]], repeats: int) -> dict[str, dict]:
    """CPU ms (median and min) of each call, run in turn `repeats` times after a warm-up."""
    times: dict[str, list[float]] = {name: [] for name in runs}
    for run in runs.values():
        run()
    for _ in range(repeats):
        for name, run in runs.items():
            start = time.process_time()
            run()
            times[name].append(time.process_time() - start)
    return {
        name: {"median": float(np.median(t) * 1e3), "min": float(np.min(t) * 1e3)}
        for name, t in times.items()
    }


def frames() -> list[tuple[str, np.ndarray, PerceptionConfig, object, str]]:
    """(name, data, config, intrinsics, preset) of the real and raycast inputs."""
    from perception.calibration import calibrate_mount
    from perception.io import read_depth_image, read_intrinsics, read_kitti_bin
    from perception.points import depth_to_points
    from tests.perception.scenes import Scene, depth_frame, lidar_scan

    out: list[tuple[str, np.ndarray, PerceptionConfig, object, str]] = []
    kitti = load_sensor("kitti-hdl64")
    for name in ("000000", "000001"):
        scan = read_kitti_bin(SHARED / f"semantickitti_seq00/velodyne/{name}.bin")
        out.append((f"SemanticKITTI {name}", scan, kitti, None, "kitti-hdl64"))
    tum = read_depth_image(SHARED / "tum_rgbd_open3d/TUM_depth.png", depth_scale=5000)
    tum_k = read_intrinsics(SHARED / "tum_rgbd_open3d/camera_primesense.json")
    kinect = load_sensor("kinect-v1")
    # The TUM pose is unknown upstream: its mount measured as `octonav calibrate` does.
    cloud = depth_to_points(tum, tum_k)
    cloud = cloud[np.isfinite(cloud).all(axis=1) & (cloud[:, 2] <= kinect.range.max_m)]
    mount = calibrate_mount([cloud], kinect.mount, band_m=0.04).mount
    out.append(("TUM Kinect frame (calibrated)", tum, kinect.model_copy(update={"mount": mount}),
                tum_k, "kinect-v1"))  # fmt: skip
    from perception import Intrinsics

    k = Intrinsics(640, 480, 525.0, 525.0, 319.5, 239.5)
    room = Scene(ground_size_m=20.0)
    for x, y, r in ((2.0, 0.3, 0.15), (3.0, -0.6, 0.25), (2.6, 0.9, 0.2)):
        room.add_cylinder(x, y, r)
    room.add_box(3.5, 0.2, (0.6, 0.4, 0.5), 10.0)
    depth, _ = depth_frame(room, k, kinect.extrinsic)
    out.append(("Kinect raycast room", depth, kinect, k, "kinect-v1"))
    yard = Scene(ground_size_m=40.0)
    rng = np.random.default_rng(0)
    for x, y in rng.uniform(-12, 12, (12, 2)):
        yard.add_cylinder(float(x), float(y), float(rng.uniform(0.1, 0.4)))
    yard.add_box(5.0, 3.0, (1.2, 0.8, 0.9), 20.0).add_box(-6.0, -4.0, (2.0, 1.0, 1.2), -35.0)
    for a, b in (((-15, -15), (15, -15)), ((15, -15), (15, 15)), ((15, 15), (-15, 15))):
        yard.add_wall(a, b, thickness=0.3, height=6.0)
    points, _ = lidar_scan(yard, height_m=1.1, columns=1800, noise_m=0.01)
    out.append(("VLP-16 raycast yard", points, load_sensor("vlp16"), None, "vlp16"))
    return out


def stage(repeats: int) -> list[dict]:
    """The plane search on each frame's grid cells: adaptive vs fixed count (+ Patchwork++)."""
    rows = []
    patchwork = None
    try:
        from octonav.evaluation.ground_peers import patchworkpp_segmenter

        patchwork = patchworkpp_segmenter(sensor_height_m=1.73)
    except Exception as exc:  # the bench extra may be missing: say so, keep the rest
        print(f"Patchwork++ left out: {exc}", file=sys.stderr)
    for name, data, config, intrinsics, preset in frames():
        result = detect(data, config, intrinsics=intrinsics)  # type: ignore[arg-type]
        cells = grid_candidates(result.grid)
        search = search_ground(cells, config.ground)
        ground, before = config.ground, FIXED_BEFORE[preset]
        runs: dict[str, Callable[[], object]] = {
            "adaptive": partial(search_ground, cells, ground),
            "fixed count (before)": partial(fixed_count_plane, cells, ground, before),
        }
        if patchwork is not None and name.startswith("SemanticKITTI"):
            runs["Patchwork++ (ground only, all points)"] = partial(patchwork, data)
        timing = interleaved_ms(runs, repeats)
        plane = search.plane
        rows.append({
            "input": name, "cells": len(cells), "status": result.status,
            "hypotheses": search.hypotheses, "first_batch": config.ground.hypotheses,
            "ground_tilt_deg": None if plane is None else plane.tilt_deg,
            "ground_height_m": None if plane is None else plane.height_m,
            "inlier_share": None if plane is None else plane.inlier_fraction,
            "cpu_ms": timing,
        })  # fmt: skip
    return rows


def main() -> None:
    """Run, print the tables, write the JSON."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=1000, help="seeds at 20 %% ground")
    parser.add_argument("--repeats", type=int, default=30, help="timing repeats per frame")
    parser.add_argument("--quick", action="store_true", help="100 seeds, 5 repeats (smoke run)")
    args = parser.parse_args()
    seeds, repeats = (100, 5) if args.quick else (args.seeds, args.repeats)
    load_before = os.getloadavg()
    sweeps: list[dict] = []
    for preset in PRESETS:
        sweeps += sweep(preset, 0.2, seeds)
    for fraction in (0.1, 0.3, 0.5):  # the shape of the curve, fewer seeds
        sweeps += sweep("vlp16", fraction, max(seeds // 5, 20))
    stages = stage(repeats)
    report = {
        "benchmark": "ground_ransac",
        "seeds": seeds,
        "repeats": repeats,
        "machine": {
            "python": platform.python_version(),
            "cpu_count": os.cpu_count(),
            "threads": os.environ["OMP_NUM_THREADS"],
            "load_average_before": load_before,
            "load_average_after": os.getloadavg(),
        },
        "targets": {"right_rate_at_20pct": 0.995, "wrong_rate_at_20pct": 0.001},
        "sweep": sweeps,
        "stage": stages,
    }
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    tmp = RESULTS.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(report, indent=2) + "\n")
    tmp.replace(RESULTS)
    console = Console(width=160)
    table = Table(title="ground RANSAC seed sweep (right: within 1° and 3 cm)")
    for column in ("preset", "ground share", "method", "seeds", "right", "wrong", "none",
                   "hypotheses (mean / max)", "CPU ms (median)"):  # fmt: skip
        table.add_column(column, justify="left" if column in ("preset", "method") else "right")
    for row in sweeps:
        table.add_row(
            row["preset"], f"{row['ground_share']:.0%}", row["method"], str(row["seeds"]),
            f"{row['right_rate']:.1%}", f"{row['wrong_rate']:.1%}", str(row["none"]),
            f"{row['hypotheses_mean']:.0f} / {row['hypotheses_max']}",
            f"{row['cpu_ms_median']:.2f}",
        )  # fmt: skip
    console.print(table)
    table = Table(title=f"ground stage: plane search on the grid's cells (CPU ms, {repeats} runs)")
    for column in ("input", "cells", "hypotheses", "method", "median", "min", "tilt °", "share"):
        table.add_column(column, justify="left" if column in ("input", "method") else "right")
    for row in stages:
        for method, ms in row["cpu_ms"].items():
            table.add_row(
                row["input"], str(row["cells"]),
                str(row["hypotheses"]) if method == "adaptive" else "",
                method, f"{ms['median']:.2f}", f"{ms['min']:.2f}",
                "" if row["ground_tilt_deg"] is None else f"{row['ground_tilt_deg']:.2f}",
                "" if row["inlier_share"] is None else f"{row['inlier_share']:.2f}",
            )  # fmt: skip
    console.print(table)
    print(f"wrote {RESULTS.relative_to(REPO)}; load average {load_before} → {os.getloadavg()}")


if __name__ == "__main__":
    main()
