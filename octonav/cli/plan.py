"""`octonav plan`: perception, the planner and the tripod gait over a recording → results folder."""

from __future__ import annotations

import json
import time
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import typer

from octonav.cli.detect import (
    CALIBRATION,
    CONFIG,
    DEPTH_SCALE,
    END,
    EXPECTED,
    INPUT_HELP,
    INTRINSICS,
    N_FRAMES,
    SKIP,
    START,
    TOPIC,
    fail,
    load_perception,
    progress,
    source_options,
)
from octonav.sinks.results import (
    DONE,
    RunFolder,
    annotated_bag_name,
    missing_transforms,
    print_table,
    save_config,
    timing_summary,
    timing_table,
    write_annotated_bag,
    write_jsonl,
)
from octonav.sources import open_source
from octonav.sources.rosbag import RosbagSource

MAX_SNAPSHOTS = 4


def run_plan(
    input: Path, out: Path, *, target: tuple[float, float] | None, frame: str = "odom",
    robot: str = "octopus3", config: str | None = None, options: dict[str, Any] | None = None,
    bag: bool = True, figures: bool = True, show: bool = True, name: str | None = None,
    memory: bool = False,
) -> dict[str, Any]:  # fmt: skip
    """Process one recording into a results folder under `out`; returns its summary."""
    from octonav.config import load_robot
    from octonav.runs.processing import Pipeline, detection_record

    began, cpu = time.perf_counter(), time.process_time()
    with open_source(input, **(options or {})) as source:
        cfg = load_perception(config, source)
        robot_cfg = load_robot(robot)
        pipeline = Pipeline(robot_cfg, cfg, target, frame, memory=memory)
        detections: list[dict[str, Any]] = []
        plans: list[dict[str, Any]] = []
        light: list[Any] = []
        samples: dict[str, list[float]] = {}
        grids: list[tuple[float, Any]] = []
        joints_t, joints_q, names, last = [], [], None, None
        first_stamp = 0.0
        with (
            RunFolder(out, name=name) as run,
            progress(None, f"plan {input.name}", enabled=show) as step,
        ):
            for item in source:
                result = pipeline.process(item)
                first_stamp = item.stamp if last is None else first_stamp
                detections.append(detection_record(item, result.detection))
                for stage, ms in result.detection.timing_ms.items():
                    samples.setdefault(f"perception.{stage}", []).append(ms)
                for stage, ms in result.timing_ms.items():
                    samples.setdefault(stage, []).append(ms)
                if result.plan is not None:
                    plans.append(Pipeline.plan_record(result))
                if result.motion is not None:
                    joints_t.append(item.stamp - first_stamp + result.motion.times)
                    joints_q.append(result.motion.joints)
                    names = result.motion.joint_names
                keep = None if isinstance(source, RosbagSource) else item
                light.append(SimpleNamespace(frame=keep or SimpleNamespace(stamp=item.stamp,
                                             frame_id=item.frame_id, points=None),
                                             obstacles_map=result.obstacles_map,
                                             pose=result.pose, plan=result.plan,
                                             moved=item.pose is not None,
                                             extrinsic=item.extrinsic))  # fmt: skip
                if result.plan is not None and len(grids) < MAX_SNAPSHOTS:
                    grids.append((item.stamp - first_stamp, result.detection.grid))
                last = result
                step()
            if last is None:
                raise EXPECTED[0](f"{input}: no frame could be read ({'; '.join(source.errors)})")
            frames_done = time.perf_counter()
            write_jsonl(run.file("obstacles.jsonl"), detections)
            write_jsonl(run.file("plan.jsonl"), plans)
            if names is not None:
                from octonav.sinks.joints import write_joints_csv

                write_joints_csv(run.file("joints.csv"), np.concatenate(joints_t),
                                 np.concatenate(joints_q), names)  # fmt: skip
            if figures:
                plot_path(run.file("path.png"), light, target)
                grids = grids or [(last.frame.stamp - first_stamp, last.detection.grid)]
                plot_grids(run.file("height_grid.png"), grids)
            bag_file = None
            if bag:
                bag_name, fmt = annotated_bag_name(source)
                bag_file = run.file(bag_name)
                static = missing_transforms(source, light, frame=frame, extrinsic=cfg.extrinsic)
                write_annotated_bag(bag_file, fmt, source, light, frame=frame, static=static)
            summary = timing_summary(samples)
            (run.file("timing.json")).write_text(json.dumps(summary, indent=1))
            save_config(run.file("config.yaml"), input=str(input), target=target, frame=frame,
                        source=source.describe(), options=_plain(options or {}),
                        perception=cfg, robot=robot_cfg)  # fmt: skip
            seconds = time.perf_counter() - began
            stamps = [d["stamp"] for d in detections]
            period = (stamps[-1] - stamps[0]) / (len(stamps) - 1) if len(stamps) > 1 else 0.0
            recording_s = stamps[-1] - stamps[0] + period  # frames × frame period
            report = {
                "input": str(input), "status": "ok", "frames": len(detections),
                "seconds": seconds, "recording_s": recording_s,
                "x_real_time": recording_s / seconds, "cpu_s": time.process_time() - cpu,
                "outputs_s": time.perf_counter() - frames_done,
                "skipped_frames": source.errors, "plan_cycles": len(plans),
                "final_status": plans[-1]["status"] if plans else None,
                "results": str(run.final), "annotated_bag": bag_file and bag_file.name,
            }  # fmt: skip
            run.file(DONE).write_text(json.dumps(report, indent=1))
    if show:
        print_table(timing_table(summary, title=f"{input.name}: per-stage timing (ms)"))
    return report


def _plain(options: dict[str, Any]) -> dict[str, Any]:
    return {k: str(v) if isinstance(v, Path) else v for k, v in options.items()}


def plot_path(path: Path, results: list[Any], target: tuple[float, float] | None) -> None:
    """The robot's poses, each plan cycle's predicted path and the last obstacles (Fig. 18)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 6))
    from matplotlib.collections import EllipseCollection

    cycles = [r for r in results if r.plan is not None]
    seen = np.vstack([np.zeros((0, 3))] + [r.obstacles_map[:, :3] for r in cycles])
    for circles, alpha in ((seen, 0.15), (results[-1].obstacles_map[:, :3], 0.5)):
        # what each plan cycle saw, faint; the last frame's, stronger
        ax.add_collection(
            EllipseCollection(
                2 * circles[:, 2],
                2 * circles[:, 2],
                0.0,
                units="xy",
                offsets=circles[:, :2],
                offset_transform=ax.transData,
                facecolors="tab:red",
                alpha=alpha,
                linewidths=0,
            )
        )
    if len(seen):
        ax.update_datalim(np.r_[seen[:, :2] - seen[:, 2:], seen[:, :2] + seen[:, 2:]])
    poses = np.array([r.pose[:2] for r in results])
    ax.plot(poses[:, 0], poses[:, 1], "k.-", label="robot")
    for r in results:
        if r.plan is not None and len(r.plan.steps):
            line = np.vstack([r.pose[:2], r.plan.steps])
            ax.plot(line[:, 0], line[:, 1], "-", color="tab:blue", alpha=0.7)
    if target is not None:
        ax.plot(*target, "g*", markersize=14, label="target")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.legend(loc="best")
    fig.savefig(path, dpi=100)
    plt.close(fig)


def plot_grids(path: Path, grids: list[tuple[float, Any]]) -> None:
    """Height-grid snapshots (mean height per cell) at the first plan cycles, one colour scale."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    means = [np.asarray(grid.mean, dtype=float) for _, grid in grids]
    finite = np.concatenate([m[np.isfinite(m)] for m in means] + [np.zeros(1)])
    low, high = np.percentile(finite, [1, 99])
    fig, axes = plt.subplots(1, len(grids), figsize=(3.6 * len(grids) + 1, 3.6), squeeze=False)
    for ax, (t, grid), mean in zip(axes[0], grids, means, strict=True):
        extent = (grid.x_min, grid.x_min + mean.shape[0] * grid.resolution,
                  grid.y_min, grid.y_min + mean.shape[1] * grid.resolution)  # fmt: skip
        image = ax.imshow(mean.T, origin="lower", extent=extent, cmap="viridis", vmin=low,
                          vmax=high, interpolation="nearest")  # fmt: skip
        ax.set_title(f"t = {t:.2f} s", fontsize=9)
        ax.set_xlabel("x (m, base_link)", fontsize=8)
    axes[0][0].set_ylabel("y (m)", fontsize=8)
    fig.colorbar(image, ax=list(axes[0]), label="mean height (m)", shrink=0.8)
    fig.savefig(path, dpi=80)
    plt.close(fig)


def plan(
    input: Path = typer.Argument(..., help=INPUT_HELP),
    target: tuple[float, float] = typer.Option(..., "--target", help="Target X Y (m)."),
    frame: str = typer.Option("odom", "--frame", help="Frame of the target: map or odom."),
    out: Path = typer.Option(Path("results"), "--out", help="Results folder (a run inside)."),
    robot: str = typer.Option("octopus3", "--robot", help="Robot config name or YAML."),
    config: str | None = CONFIG,
    topic: str | None = TOPIC,
    n_frames: int | None = N_FRAMES,
    skip: int = SKIP,
    start: float | None = START,
    end: float | None = END,
    intrinsics: str | None = INTRINSICS,
    depth_scale: float | None = DEPTH_SCALE,
    calibration: Path | None = CALIBRATION,
    no_bag: bool = typer.Option(False, "--no-bag", help="Skip the annotated bag."),
    memory: bool = typer.Option(
        False,
        "--memory/--no-memory",
        help="Plan on a map-frame memory of tracked obstacles (ids, velocities; kept when they "
        "leave the view) instead of each frame's circles alone. For narrow sensors such as a "
        "Kinect; in clutter it costs a few ms per frame.",
    ),
) -> None:
    """Plan over a recording: obstacles.jsonl, plan.jsonl, joints.csv, figures, timing,
    the config used and an annotated bag, in OUT/<timestamp>/ (OUT/latest links it)."""
    from octonav.config import ConfigError
    from perception import PerceptionError

    if frame not in ("map", "odom"):
        raise fail(ValueError(f"--frame must be map or odom, not {frame!r}"))
    try:
        options = source_options(topic, n_frames, skip, start, end, intrinsics, depth_scale,
                                 calibration)  # fmt: skip
        report = run_plan(input, out, target=target, frame=frame, robot=robot, config=config,
                          options=options, bag=not no_bag, memory=memory)  # fmt: skip
    except (*EXPECTED, PerceptionError, ConfigError) as exc:
        raise fail(exc) from None
    typer.echo(json.dumps({k: v for k, v in report.items() if k != "skipped_frames"}))


def register(app: typer.Typer) -> None:
    """Add `plan` to the CLI."""
    app.command("plan")(plan)
