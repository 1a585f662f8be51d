"""Perception benchmark: octonav vs the Open3D route vs Patchwork++ (ground), same run, one core.

Run: `python benchmarks/perception.py [--quick]`. Medians of repeated runs; ground F1 on the
SemanticKITTI scans (Patchwork++ protocol; Patchwork protocol alongside). Writes
`benchmarks/results/perception.json` and prints a table.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # one core, as DESIGN.md's figures are stated

import argparse  # noqa: E402
import contextlib  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable  # noqa: E402
from functools import partial  # noqa: E402
from pathlib import Path  # noqa: E402

REPO = Path(__file__).resolve().parent.parent
sys.path[0] = str(REPO)  # this file is named like the package: import the package, not itself

import numpy as np  # noqa: E402
from rich.console import Console  # noqa: E402
from rich.table import Table  # noqa: E402

from octonav.config import load_sensor  # noqa: E402
from octonav.evaluation.cover import point_cover  # noqa: E402
from perception import Intrinsics, detect, transform_points  # noqa: E402
from perception.evaluation import ground_score, read_semantic_labels  # noqa: E402
from perception.io import read_depth_image, read_intrinsics, read_kitti_bin  # noqa: E402
from perception.points import depth_to_points  # noqa: E402

SHARED = REPO.parent / "shared" / "data"
RESULTS = REPO / "benchmarks" / "results" / "perception.json"
KINECT = Intrinsics(640, 480, 525.0, 525.0, 319.5, 239.5)


def median_ms(run: Callable[[], object], repeats: int) -> float:
    """Median wall time (ms) of `repeats` calls after one warm-up."""
    run()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        run()
        times.append(time.perf_counter() - start)
    return float(np.median(times) * 1e3)


def vlp16_scene() -> tuple[np.ndarray, np.ndarray]:
    """A VLP-16-like scan (~29k points, sensor frame) of a walled yard with poles and boxes."""
    from tests.perception.scenes import Scene, lidar_scan

    scene = Scene(ground_size_m=40.0)
    rng = np.random.default_rng(0)
    for x, y in rng.uniform(-12, 12, (12, 2)):
        scene.add_cylinder(float(x), float(y), float(rng.uniform(0.1, 0.4)))
    scene.add_box(5.0, 3.0, (1.2, 0.8, 0.9), 20.0).add_box(-6.0, -4.0, (2.0, 1.0, 1.2), -35.0)
    for start, end in (((-15, -15), (15, -15)), ((15, -15), (15, 15)), ((15, 15), (-15, 15))):
        scene.add_wall(start, end, thickness=0.3, height=6.0)
    scene.add_wall((-15, 15), (-15, -15), thickness=0.3, height=6.0)
    points, ids = lidar_scan(scene, height_m=1.1, columns=1800, noise_m=0.01)
    return points, ids


def kinect_synthetic() -> tuple[np.ndarray, np.ndarray]:
    """A raycast 640×480 depth frame (kinect-v1 preset mount) with three cylinders and a box."""
    from tests.perception.scenes import Scene, depth_frame

    scene = Scene(ground_size_m=20.0)
    for x, y, r in ((2.0, 0.3, 0.15), (3.0, -0.6, 0.25), (2.6, 0.9, 0.2)):
        scene.add_cylinder(x, y, r)
    scene.add_box(3.5, 0.2, (0.6, 0.4, 0.5), 10.0)
    depth, ids = depth_frame(scene, KINECT, load_sensor("kinect-v1").extrinsic)
    return depth, ids.ravel()


def open3d_route(points: np.ndarray, *, voxel_m: float, threshold_m: float) -> np.ndarray:
    """Voxel down-sample, segment_plane, cluster_dbscan on the rest; per-point ground labels."""
    import open3d as o3d

    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points[:, :3].astype(np.float64)))
    small = cloud.voxel_down_sample(voxel_m)
    (a, b, c, d), inliers = small.segment_plane(threshold_m, 3, 1000)
    rest = small.select_by_index(inliers, invert=True)
    rest.cluster_dbscan(eps=3 * voxel_m, min_points=5)
    return np.abs(points[:, :3] @ np.array([a, b, c]) + d) < threshold_m


class Patchwork:
    """pypatchworkpp with its traps handled: sensor height, ranges, intensity_thr, stdout."""

    def __init__(self, *, sensor_height: float, min_range: float, max_range: float) -> None:
        import pypatchworkpp

        params = pypatchworkpp.Parameters()
        params.verbose = False
        params.sensor_height = sensor_height
        params.min_range = min_range
        params.max_range = max_range
        params.intensity_thr = 0.2  # uninitialised otherwise
        with contextlib.redirect_stdout(sys.stderr):
            self.model = pypatchworkpp.patchworkpp(params)

    def ground(self, points: np.ndarray) -> np.ndarray:
        """Per-point ground mask."""
        cloud = points if points.shape[1] == 4 else np.column_stack([points, np.zeros(len(points))])
        self.model.estimateGround(np.ascontiguousarray(cloud, dtype=np.float32))
        mask = np.zeros(len(points), dtype=bool)
        mask[self.model.getGroundIndices()] = True
        return mask


def bench_frames(repeats: int) -> list[dict]:
    """Time per frame for the Kinect and VLP-16 inputs, each method."""
    rows: list[dict] = []
    tum_depth = read_depth_image(SHARED / "tum_rgbd_open3d/TUM_depth.png", depth_scale=5000)
    tum_intr = read_intrinsics(SHARED / "tum_rgbd_open3d/camera_primesense.json")
    tum_cfg = load_sensor("kinect-v1").with_updates(
        mount={"xyz": [0, 0, 1.75], "rpy_deg": [0, 27, 0]}
    )
    kinect_cfg = load_sensor("kinect-v1")
    synth_depth, synth_ids = kinect_synthetic()
    for name, depth, intr, cfg, ids in (
        ("Kinect 640×480 (TUM, real)", tum_depth, tum_intr, tum_cfg, None),
        ("Kinect 640×480 (raycast)", synth_depth, KINECT, kinect_cfg, synth_ids),
    ):
        result = detect(depth, cfg, intrinsics=intr)
        row = {"input": name, "method": "octonav detect", "points": int(np.isfinite(depth).sum())}
        row["ms"] = median_ms(partial(detect, depth, cfg, intrinsics=intr), repeats)
        row["stages_ms"] = {k: round(v, 3) for k, v in result.timing_ms.items()}
        row["circles"] = len(result.circles)
        if ids is not None:
            reach = _depth_reach(depth, intr, cfg)
            row["ground_f1"] = _f1(result.labels == 1, ids == 0, reach)
            base = depth_to_points(depth, intr, extrinsic=cfg.extrinsic)[:, :2]
            row.update(_cover(result.circles, base, ids, reach, cfg))
        rows.append(row)
        points = _depth_cloud(depth, intr, cfg)
        labels = open3d_route(points, voxel_m=0.05, threshold_m=0.04)
        row3 = {"input": name, "method": "Open3D voxel+segment_plane+dbscan", "points": len(points)}
        row3["ms"] = median_ms(
            partial(open3d_route, points, voxel_m=0.05, threshold_m=0.04), repeats
        )
        if ids is not None:
            valid = np.isfinite(depth).ravel()
            row3["ground_f1"] = _f1(
                labels, (ids == 0)[valid], _depth_reach(depth, intr, cfg)[valid]
            )
        rows.append(row3)
    scan, ids = vlp16_scene()
    cfg = load_sensor("vlp16")
    result = detect(scan, cfg)
    row = {"input": "VLP-16-like scan (raycast)", "method": "octonav detect", "points": len(scan)}
    row["ms"] = median_ms(lambda: detect(scan, cfg), repeats)
    row["stages_ms"] = {k: round(v, 3) for k, v in result.timing_ms.items()}
    row["circles"] = len(result.circles)
    row["ground_f1"] = _f1(result.labels == 1, ids == 0, _in_reach(scan))
    base = transform_points(scan[:, :3], cfg.extrinsic)[:, :2]
    row.update(_cover(result.circles, base, ids, _in_reach(scan), cfg))
    rows.append(row)
    labels = open3d_route(scan, voxel_m=0.1, threshold_m=0.1)
    rows.append(
        {
            "input": "VLP-16-like scan (raycast)",
            "method": "Open3D voxel+segment_plane+dbscan",
            "points": len(scan),
            "ms": median_ms(lambda: open3d_route(scan, voxel_m=0.1, threshold_m=0.1), repeats),
            "ground_f1": _f1(labels, ids == 0, _in_reach(scan)),
        }
    )
    patchwork = Patchwork(sensor_height=1.1, min_range=0.5, max_range=30.0)
    rows.append(
        {
            "input": "VLP-16-like scan (raycast)",
            "method": "Patchwork++ (ground only)",
            "points": len(scan),
            "ms": median_ms(lambda: patchwork.ground(scan), repeats),
            "ground_f1": _f1(patchwork.ground(scan), ids == 0, _in_reach(scan)),
        }
    )
    return rows


def _cover(circles: np.ndarray, xy: np.ndarray, ids: np.ndarray, reach: np.ndarray, cfg) -> dict:
    # Shares of the true ground and obstacle points (raycast ids: 0 ground, > 0 obstacles) inside
    # circles; ground beyond the preset's bulge allowance of any obstacle point counted apart.
    ground, objects = reach & (ids == 0), reach & (ids > 0)
    cover = point_cover(circles, xy[ground], xy[objects], bulge_m=cfg.circles.max_bulge_m)
    return {k: None if v is None else round(v, 5) for k, v in cover.as_dict().items()}


def bench_walls(repeats: int) -> list[dict]:
    """Walls raycast by octonav's simulator: a corridor, an L, a U niche, the doorway hall."""
    from octonav.sim.scenario import load_scenario
    from tests.octonav.wall_scenes import sim_frame, walls

    scenes = {
        "corridor 1.4 m": walls(((0.5, 0.75), (6.0, 0.75)), ((0.5, -0.75), (6.0, -0.75))),
        "L + U niche": walls(((3.0, -1.5), (3.0, -0.65)), ((3.2, -0.65), (3.2, 0.65)),
                             ((2.2, 0.65), (3.2, 0.65)), ((2.2, -0.65), (3.2, -0.65))),
        "doorway hall": list(load_scenario("doorway").obstacles),
    }  # fmt: skip
    poses = {"doorway hall": (0.0, 2.0, np.pi / 2)}
    rows = []
    for name, obstacles in scenes.items():
        for mode in ("kinect", "vlp16"):
            frame = sim_frame(obstacles, mode, pose=poses.get(name, (0.0, 0.0, 0.0)))
            cfg = load_sensor("kinect-v1" if mode == "kinect" else "vlp16")
            intr = frame.intrinsics
            result = detect(frame.data, cfg, intrinsics=intr)
            row = {"input": f"{'Kinect' if mode == 'kinect' else 'VLP-16'} {name} (sim walls)",
                   "method": "octonav detect", "points": int(np.isfinite(frame.xyz[:, 0]).sum()),
                   "ms": median_ms(partial(detect, frame.data, cfg, intrinsics=intr), repeats),
                   "stages_ms": {k: round(v, 3) for k, v in result.timing_ms.items()},
                   "circles": len(result.circles)}  # fmt: skip
            cover = point_cover(
                result.circles,
                frame.truth_xy("ground"),
                frame.truth_xy("obstacle"),
                bulge_m=cfg.circles.max_bulge_m,
            )
            row.update({k: None if v is None else round(v, 5)
                        for k, v in cover.as_dict().items()})  # fmt: skip
            rows.append(row)
    return rows


def bench_semantickitti(repeats: int) -> list[dict]:
    """Ground F1 (both protocols) and time per scan on the labelled SemanticKITTI scans."""
    folder = SHARED / "semantickitti_seq00"
    scans = []
    for frame in ("000000", "000001"):
        scan = read_kitti_bin(folder / f"velodyne/{frame}.bin")
        scans.append(
            (scan, read_semantic_labels(folder / f"labels/{frame}.label", count=len(scan)))
        )
    cfg = load_sensor("kitti-hdl64")
    ground_only = cfg.with_updates(obstacles={"min_cluster_cells": 10**9})  # clusters dropped
    patchwork = Patchwork(sensor_height=1.73, min_range=2.7, max_range=80.0)
    methods: dict[str, Callable[[np.ndarray], np.ndarray]] = {
        "octonav detect": lambda s: detect(s, cfg).labels == 1,
        "octonav ground stage only": lambda s: detect(s, ground_only).labels == 1,
        "Patchwork++ (ground only)": patchwork.ground,
        "Open3D voxel+segment_plane+dbscan": lambda s: open3d_route(
            s, voxel_m=0.2, threshold_m=0.15
        ),
    }
    rows = []
    for method, run in methods.items():
        plus, classic, times = [], [], []
        for scan, semantic in scans:
            mask = run(scan)
            plus.append(ground_score(mask, semantic, scan[:, 2], protocol="patchwork++"))
            classic.append(ground_score(mask, semantic, scan[:, 2], protocol="patchwork"))
            reps = max(3, repeats // 3) if method.startswith("Open3D") else repeats
            times.append(median_ms(partial(run, scan), reps))
        rows.append(
            {
                "input": "SemanticKITTI seq 00 (2 scans, 124k pts)",
                "method": method,
                "points": int(np.mean([len(s) for s, _ in scans])),
                "ms": float(np.mean(times)),
                "ground_f1": float(np.mean([s.f1 for s in plus])),
                "ground_precision": float(np.mean([s.precision for s in plus])),
                "ground_recall": float(np.mean([s.recall for s in plus])),
                "ground_f1_patchwork_protocol": float(np.mean([s.f1 for s in classic])),
            }
        )
    # Point cover of octonav's circles, per scan and mean: ground (SemanticKITTI's ground
    # classes) and the pole/trunk instances' points, as `octonav eval detections` reports it.
    from octonav.evaluation.cover import mean_cover
    from octonav.evaluation.truth import semantickitti_pole_truth

    covers = []
    for (scan, _), frame in zip(scans, ("000000", "000001"), strict=True):
        raw = np.fromfile(folder / f"labels/{frame}.label", dtype="<u4")
        truth = semantickitti_pole_truth(scan, raw, name=frame, max_range_m=20.0)
        covers.append(point_cover(detect(scan, cfg).circles, truth.ground_xy, truth.object_xy,
                                  obstacle_xy=truth.obstacle_xy))  # fmt: skip
    rows[0].update({k: None if v is None else round(v, 5) for k, v in mean_cover(covers).items()})
    rows[0]["point_cover_per_frame"] = [c.as_dict() for c in covers]
    return rows


def patchwork_ratios(rows: list[dict]) -> dict[str, float]:
    """Per input with both rows: octonav detect's ms over Patchwork++ (ground only) ms."""
    ms: dict[str, dict[str, float]] = {}
    for row in rows:
        ms.setdefault(row["input"], {})[row["method"]] = row["ms"]
    return {
        name: round(m["octonav detect"] / m["Patchwork++ (ground only)"], 3)
        for name, m in ms.items()
        if "octonav detect" in m and "Patchwork++ (ground only)" in m
    }


def _f1(predicted: np.ndarray, truth: np.ndarray, scored: np.ndarray) -> float:
    tp = int((predicted & truth & scored).sum())
    fp = int((predicted & ~truth & scored).sum())
    fn = int((~predicted & truth & scored).sum())
    return 2 * tp / (2 * tp + fp + fn) if tp else 0.0


def _in_reach(scan: np.ndarray) -> np.ndarray:
    # Points inside the vlp16 preset's grid (±20 m) and range (30 m): what any method may label.
    return (np.abs(scan[:, :2]) < 20.0).all(axis=1) & (np.linalg.norm(scan[:, :3], axis=1) <= 30.0)


def _depth_reach(depth: np.ndarray, intr: Intrinsics, cfg) -> np.ndarray:
    # Pixels inside the preset's depth range and grid: what any method is scored on.
    from perception.points import depth_to_points

    points = depth_to_points(depth, intr, extrinsic=cfg.extrinsic)
    d = depth.ravel()
    with np.errstate(invalid="ignore"):
        in_range = (d >= cfg.range.min_m) & (d <= cfg.range.max_m)
        (x0, x1), (y0, y1) = cfg.grid.x_range_m, cfg.grid.y_range_m
        on_grid = (points[:, 0] >= x0) & (points[:, 0] < x1)
        on_grid &= (points[:, 1] >= y0) & (points[:, 1] < y1)
    return in_range & on_grid


def _depth_cloud(depth: np.ndarray, intr: Intrinsics, cfg) -> np.ndarray:
    from perception.points import depth_to_points

    points = depth_to_points(depth, intr, extrinsic=cfg.extrinsic)
    return points[np.isfinite(points).all(axis=1)]


def _pct(value: float | None, beyond: float | None = None) -> str:
    if value is None:
        return "—"
    return f"{100 * value:.2f} %" + ("" if beyond is None else f" ({100 * beyond:.2f} %)")


def main() -> None:
    """Run, print the table, write the JSON."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repeats (smoke run)")
    args = parser.parse_args()
    repeats = 5 if args.quick else 30
    load_before = os.getloadavg()
    rows = bench_frames(repeats) + bench_walls(repeats) + bench_semantickitti(repeats)
    ratios = patchwork_ratios(rows)
    report = {
        "benchmark": "perception",
        "repeats": repeats,
        "quick": args.quick,
        "machine": {
            "python": platform.python_version(),
            "cpu_count": os.cpu_count(),
            "threads": os.environ["OMP_NUM_THREADS"],
            "load_average_before": load_before,
            "load_average_after": os.getloadavg(),
        },
        "targets_ms": {"kinect_frame": 8.0, "vlp16_scan": 5.0},
        # octonav's whole detect over Patchwork++'s ground step on the same scans, same run:
        # the figure to compare across machines and loads (absolute times are noisy).
        "detect_over_patchwork": ratios,
        "rows": rows,
    }
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    tmp = RESULTS.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(report, indent=2) + "\n")
    tmp.replace(RESULTS)
    table = Table(title=f"perception benchmark (median of {repeats}, one thread)")
    for column in ("input", "method", "points", "ms", "ground F1", "F1 (Patchwork protocol)",
                   "ground covered (beyond bulge)", "objects covered"):  # fmt: skip
        table.add_column(column, justify="left" if column in ("input", "method") else "right")
    for row in rows:
        f1 = row.get("ground_f1")
        classic = row.get("ground_f1_patchwork_protocol")
        table.add_row(
            row["input"],
            row["method"],
            f"{row['points']:,}",
            f"{row['ms']:.2f}",
            "—" if f1 is None else f"{f1:.4f}",
            "—" if classic is None else f"{classic:.4f}",
            _pct(row.get("ground_covered"), row.get("ground_covered_beyond_bulge")),
            _pct(row.get("object_covered")),
        )
    Console(width=160).print(table)
    for name, ratio in ratios.items():
        print(f"{name}: whole detect / Patchwork++ ground = {ratio:.2f} (same run)")
    print(f"wrote {RESULTS.relative_to(REPO)}; load average {load_before} → {os.getloadavg()}")


if __name__ == "__main__":
    main()
