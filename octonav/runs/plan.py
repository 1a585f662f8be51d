"""One recording through the per-frame pipeline into a results folder (`octonav plan`, batch)."""

from __future__ import annotations

import time
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np

from octonav.runs.progress import progress
from octonav.runs.safety import STOPPED
from octonav.runs.sensor_choice import load_perception
from octonav.sinks.plots import plot_grids, plot_path
from octonav.sinks.results import (
    DONE,
    JsonLinesWriter,
    RunFolder,
    annotated_bag_name,
    file_manifest,
    missing_transforms,
    print_table,
    save_config,
    timing_summary,
    timing_table,
    write_annotated_bag,
)
from octonav.sinks.strict_json import dumps
from octonav.sources import SourceError, open_source
from octonav.sources.rosbag import RosbagSource

MAX_SNAPSHOTS = 4


def run_plan(
    input: Path, out: Path, *, target: tuple[float, float] | None, frame: str = "odom",
    robot: str = "octopus3", config: str | None = None, options: dict[str, Any] | None = None,
    bag: bool = True, figures: bool = True, show: bool = True, name: str | None = None,
    memory: bool | None = None, odometry: str = "auto", foxglove: str | None = None,
) -> dict[str, Any]:  # fmt: skip
    """Process one recording into a results folder under `out`; returns its summary.

    `odometry`: auto | recording | lidar | none (`octonav.runs.odometry`); `memory` (the
    map-frame obstacle memory) defaults to on whenever there is a pose.
    """
    from octonav.config import load_robot
    from octonav.runs.odometry import LIDAR, NONE, Odometry, resolve_mode
    from octonav.runs.processing import Pipeline, detection_record, pose_fields

    began, cpu = time.perf_counter(), time.process_time()
    with open_source(input, **(options or {})) as source:
        cfg = load_perception(config, source)
        robot_cfg = load_robot(robot)
        mode = resolve_mode(odometry, source, where=str(input))
        memory = mode != NONE if memory is None else memory
        odo = Odometry(mode)
        pipeline = Pipeline(robot_cfg, cfg, target, frame, memory=memory, odometry=odo)
        view = None
        if foxglove is not None:  # `[HOST:]PORT`: the Foxglove app watches the run
            from octonav.sinks.foxglove_view import FoxgloveView

            view = FoxgloveView(foxglove, frame=frame, mount=cfg.extrinsic)
        stamps: list[float] = []
        final_pose: dict[str, float] = {}
        plans: list[dict[str, Any]] = []
        stopped = 0
        light: list[Any] = []
        samples: dict[str, list[float]] = {}
        grids: list[tuple[float, Any]] = []
        joints_t, joints_q, names, last = [], [], None, None
        first_stamp = 0.0
        with (
            RunFolder(out, name=name) as run,
            progress(None, f"plan {input.name}", enabled=show) as step,
        ):
            # Lines are flushed as they go: a killed run leaves them readable in the .part folder.
            obstacles_out = JsonLinesWriter(run.file("obstacles.jsonl"))
            plan_out = JsonLinesWriter(run.file("plan.jsonl"))
            for item in source:
                result = pipeline.process(item)
                first_stamp = item.stamp if last is None else first_stamp
                record = detection_record(item, result.detection)
                x, y, yaw = result.pose
                final_pose = {"x": x, "y": y, "yaw": yaw}
                obstacles_out.write({**record, "pose": final_pose, **pose_fields(result)})
                stamps.append(item.stamp)
                for stage, ms in result.detection.timing_ms.items():
                    samples.setdefault(f"perception.{stage}", []).append(ms)
                for stage, ms in result.timing_ms.items():
                    samples.setdefault(stage, []).append(ms)
                if result.plan is not None:
                    plans.append(Pipeline.plan_record(result))
                    plan_out.write(plans[-1])
                    stopped += plans[-1]["status"] == STOPPED
                if view is not None:
                    view.publish(result, plans[-1] if result.plan is not None else None)
                if result.motion is not None:
                    joints_t.append(item.stamp - first_stamp + result.motion.times)
                    joints_q.append(result.motion.joints)
                    names = result.motion.joint_names
                keep = None if isinstance(source, RosbagSource) else item
                light.append(SimpleNamespace(frame=keep or SimpleNamespace(stamp=item.stamp,
                                             frame_id=item.frame_id, points=None),
                                             obstacles_map=result.obstacles_map,
                                             pose=result.pose, plan=result.plan,
                                             moved=result.frame.pose is not None,
                                             estimated=mode == LIDAR,
                                             extrinsic=item.extrinsic))  # fmt: skip
                if result.plan is not None and len(grids) < MAX_SNAPSHOTS:
                    grids.append((item.stamp - first_stamp, result.detection.grid))
                last = result
                step()
            if last is None:
                raise SourceError(f"{input}: no frame could be read ({'; '.join(source.errors)})")
            frames_done = time.perf_counter()
            obstacles_out.close()
            plan_out.close()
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
            (run.file("timing.json")).write_text(dumps(summary, indent=1))
            save_config(run.file("config.yaml"), input=str(input), target=target, frame=frame,
                        odometry=mode,
                        memory=memory,
                        source=source.describe(), options=_plain(options or {}),
                        perception=cfg, robot=robot_cfg)  # fmt: skip
            seconds = time.perf_counter() - began
            period = (stamps[-1] - stamps[0]) / (len(stamps) - 1) if len(stamps) > 1 else 0.0
            recording_s = stamps[-1] - stamps[0] + period  # frames × frame period
            report = {
                "input": str(input), "status": "ok", "frames": len(stamps),
                "seconds": seconds, "recording_s": recording_s,
                "x_real_time": recording_s / seconds, "cpu_s": time.process_time() - cpu,
                "outputs_s": time.perf_counter() - frames_done,
                "skipped_frames": source.errors, "plan_cycles": len(plans),
                "final_status": plans[-1]["status"] if plans else None,
                "perception_stops": stopped,
                "final_pose": final_pose, "odometry": odo.report(),
                "results": str(run.final), "annotated_bag": bag_file and bag_file.name,
            }  # fmt: skip
            # Written last, listing every file with its size and hash: whole means all of them.
            done = {**report, "files": file_manifest(run.path)}
            run.file(DONE).write_text(dumps(done, indent=1))
    if view is not None:
        view.close()
    if show:
        print_table(timing_table(summary, title=f"{input.name}: per-stage timing (ms)"))
    return report


def _plain(options: dict[str, Any]) -> dict[str, Any]:
    return {k: str(v) if isinstance(v, Path) else v for k, v in options.items()}
