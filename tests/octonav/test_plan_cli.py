"""`octonav plan`: results folders, joints, figures, annotated bags in the input's format."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
from rosbags.highlevel import AnyReader
from typer.testing import CliRunner

from octonav.cli import app
from octonav.sinks.bagio import pose_matrix, write_frames
from octonav.sources import Frame
from octonav.sources.msgtypes import typestore_for

runner = CliRunner()
VLP16_BAG = "velodyne_vlp16_rosbag2/1673400471837873222"
OUTPUTS = {"obstacles.jsonl", "plan.jsonl", "config.yaml", "timing.json", "done.json",
           "path.png", "height_grid.png"}  # fmt: skip


def pole_bag(path: Path, fmt: str, frames: int = 30) -> Path:
    """3 s at 10 Hz: flat ground 0.6 m below the sensor, one 0.3 m pole at (2.5, 0.4)."""
    rng = np.random.default_rng(0)
    g = rng.uniform(-8, 8, (12000, 2))
    g = g[np.hypot(*g.T) > 1.0]
    ground = np.c_[g, -0.6 + rng.normal(0, 0.01, len(g))]
    a, h = rng.uniform(0, 2 * np.pi, 1500), rng.uniform(-0.6, 0.6, 1500)
    scan = np.vstack([ground, np.c_[2.5 + 0.3 * np.cos(a), 0.4 + 0.3 * np.sin(a), h]])
    items = [Frame(stamp=10 + 0.1 * i, source="sim", topic="/points", frame_id="lidar",
                   points=scan.astype(np.float32), extrinsic=pose_matrix(0, 0, 0, z=0.6),
                   pose=pose_matrix(0, 0, 0)) for i in range(frames)]  # fmt: skip
    return write_frames(path, items, fmt=fmt)  # type: ignore[arg-type]


def read_bag(path: Path, ros1: bool) -> dict[str, list[object]]:
    msgs: dict[str, list[object]] = {}
    with AnyReader([path], default_typestore=typestore_for(ros1=ros1)) as reader:
        for conn, _, raw in reader.messages():
            msgs.setdefault(conn.topic, []).append(reader.deserialize(raw, conn.msgtype))
    return msgs


def plan(args: list[str]) -> dict[str, object]:
    result = runner.invoke(app, ["plan", *args])
    assert result.exit_code == 0, result.output
    return json.loads(result.stdout.strip().splitlines()[-1])


def test_real_vlp16_bag(shared_data: Path, tmp_path: Path) -> None:
    report = plan([str(shared_data / VLP16_BAG), "--target", "3", "0", "--out", str(tmp_path)])
    run = tmp_path / "latest"
    assert report["frames"] == 4 and run.resolve() == Path(str(report["results"]))
    assert OUTPUTS <= {p.name for p in run.iterdir()}
    assert len((run / "obstacles.jsonl").read_text().splitlines()) == 4
    plans = [json.loads(line) for line in (run / "plan.jsonl").read_text().splitlines()]
    # This recording's first scan has no ground within the preset's limits: fail-safe stop.
    assert plans[0]["status"] in {"walking", "blocked", "stopped"}
    for line in plans:
        assert (line["status"] == "stopped") == (line["perception"] != "ok")
    msgs = read_bag(run / "annotated", ros1=False)  # sqlite3, like the input
    assert len(msgs["/velodyne_packets"]) == 4 and len(msgs["/octonav/obstacles"]) == 4
    # the input has no tf: the viewer gets base_link ← velodyne (preset) and, per frame,
    # odom ← base_link from the LiDAR odometry (--odometry auto on a LiDAR bag without /tf)
    (tf,) = msgs["/tf_static"]
    pairs = [(t.header.frame_id, t.child_frame_id) for t in tf.transforms]  # type: ignore[attr-defined]
    assert pairs == [("base_link", "velodyne")]
    poses = [(t.header.frame_id, t.child_frame_id) for m in msgs["/tf"] for t in m.transforms]  # type: ignore[attr-defined]
    assert poses == [("odom", "base_link")] * 4
    assert "config.yaml" in {p.name for p in run.iterdir()}
    assert "vlp16" in (run / "config.yaml").read_text()


def test_synthetic_ros1_walks_and_writes_joints(tmp_path: Path) -> None:
    bag = pole_bag(tmp_path / "rec.bag", "ros1", frames=40)
    report = plan([str(bag), "--target", "5", "0", "--out", str(tmp_path / "out")])
    run = Path(str(report["results"]))
    cycles = [json.loads(x) for x in (run / "plan.jsonl").read_text().splitlines()]
    from octonav.config import load_robot

    expected = 1 + int(3.9 // load_robot().planner.cycle_s)  # one plan per cycle of frame time
    assert [c["status"] for c in cycles] == ["walking"] * expected
    assert cycles[0]["obstacles"][0][:2] == pytest.approx([2.5, 0.4], abs=0.05)
    assert len(cycles[0]["path"]) == 15 and cycles[0]["gait_steps"] >= 1
    with (run / "joints.csv").open() as handle:
        rows = list(csv.reader(handle))
    assert len(rows[0]) == 19 and rows[0][1] == "FRF_p1" and len(rows) > 1000
    msgs = read_bag(run / "annotated.bag", ros1=True)
    assert len(msgs["/points"]) == 40 and len(msgs["/octonav/plan"]) == expected
    marker = msgs["/octonav/obstacles"][0].markers[1]
    assert (marker.pose.position.x, marker.header.frame_id) == (
        pytest.approx(2.5, abs=0.05),
        "odom",
    )
    timing = json.loads((run / "timing.json").read_text())
    assert {"perception", "planning", "locomotion", "total"} <= set(timing)
    assert set(timing["total"]) == {"median_ms", "mean_ms", "p95_ms", "count"}


def test_synthetic_mcap_annotated_bag_reads_with_mcap(tmp_path: Path) -> None:
    from mcap.reader import make_reader

    bag = pole_bag(tmp_path / "rec", "mcap", frames=5)
    report = plan([str(bag), "--target", "5", "0", "--frame", "map", "--out", str(tmp_path / "o")])
    (mcap_file,) = (Path(str(report["results"])) / "annotated").glob("*.mcap")
    with mcap_file.open("rb") as handle:
        topics = [channel.topic for _, channel, _ in make_reader(handle).iter_messages()]
    assert topics.count("/points") == 5 and topics.count("/octonav/obstacles") == 5
    assert topics.count("/octonav/plan") == 1 and topics.count("/tf_static") == 1


def test_rerun_makes_a_new_run_and_moves_latest(tmp_path: Path) -> None:
    bag = pole_bag(tmp_path / "rec.bag", "ros1", frames=3)
    first = plan([str(bag), "--target", "5", "0", "--out", str(tmp_path / "o"), "--no-bag"])
    second = plan([str(bag), "--target", "5", "0", "--out", str(tmp_path / "o"), "--no-bag"])
    assert first["results"] != second["results"]
    assert (tmp_path / "o" / "latest").resolve() == Path(str(second["results"]))
    assert not list((tmp_path / "o").glob(".*.part"))


def test_plan_errors(shared_data: Path, tmp_path: Path) -> None:
    import shutil

    lone = tmp_path / "in" / "capture.pcap"  # an Ouster pcap without its metadata JSON
    lone.parent.mkdir()
    shutil.copy(shared_data / "ouster" / "OS-1-32-G_v2.1.1_1024x10.pcap", lone)
    out = tmp_path / "out"
    result = runner.invoke(app, ["plan", str(lone), "--target", "1", "0", "--out", str(out)])
    assert result.exit_code == 2 and "needs its metadata JSON" in result.output
    assert not out.exists() or not any(out.iterdir())  # no half results folder
    bag = pole_bag(tmp_path / "rec.bag", "ros1", frames=1)
    result = runner.invoke(app, ["plan", str(bag), "--target", "1", "0", "--frame", "world"])
    assert result.exit_code == 2 and "--frame must be map or odom" in result.output


def test_sample_recording_obstacles_in_the_map_frame(tmp_path: Path) -> None:
    """The simulated Kinect recording: /tf pose + /tf_static mount put circles on the truth."""
    samples = Path(__file__).resolve().parents[2] / "datasets" / "samples"
    bag = samples / "experiment1-kinect.bag"
    report = plan([str(bag), "--topic", "/camera/depth/image_raw", "--target", "0", "6",
                   "--frame", "map", "--out", str(tmp_path), "--no-bag"])  # fmt: skip
    run = Path(str(report["results"]))
    frames = [json.loads(x) for x in (run / "obstacles.jsonl").open()]
    cycles = [json.loads(x) for x in (run / "plan.jsonl").open()]
    truth = json.loads((samples / "experiment1-kinect.truth.json").read_text())["frames"]
    kinect = [row for row in truth if "kinect" in row["sensors"]]  # 30 Hz: every depth frame
    assert len(frames) == len(kinect) == 2 and len(cycles) == 1  # one cycle is 3.75 s
    for frame, want in zip(frames, kinect, strict=True):
        assert frame["pose_source"] == "recording"
        assert frame["pose"]["x"] == pytest.approx(want["pose"]["x"], abs=1e-6)
        assert frame["pose"]["yaw"] == pytest.approx(want["pose"]["yaw"], abs=1e-6)
        true_xy = np.array([[c["x"], c["y"]] for c in want["circles"]])
        seen = np.array([[o["x"], o["y"]] for o in frame["obstacles"]])  # base_link
        x, y, yaw = (frame["pose"][k] for k in ("x", "y", "yaw"))
        c, s = np.cos(yaw), np.sin(yaw)
        seen = np.c_[x + c * seen[:, 0] - s * seen[:, 1], y + s * seen[:, 0] + c * seen[:, 1]]
        gaps = np.linalg.norm(seen[:, None] - true_xy[None], axis=2).min(axis=1)
        assert (gaps < 0.3).all(), gaps  # no phantom: each circle sits on a true obstacle
    first = np.array(cycles[0]["obstacles"])
    assert first[0, :2] == pytest.approx([0.463, 1.338], abs=0.05)
    assert first[1, :2] == pytest.approx([-1.027, 3.236], abs=0.05)


def test_flat_ground_without_obstacles(tmp_path: Path) -> None:
    rng = np.random.default_rng(3)
    g = rng.uniform(-6, 6, (8000, 2))
    scan = np.c_[g, -0.6 + rng.normal(0, 0.01, len(g))].astype(np.float32)
    mount = pose_matrix(0, 0, 0, z=0.6)
    items = [Frame(stamp=1.0 + 0.1 * i, source="sim", topic="/points", frame_id="lidar",
                   points=scan, extrinsic=mount) for i in range(3)]  # fmt: skip
    bag = write_frames(tmp_path / "flat", items, fmt="sqlite3")
    report = plan([str(bag), "--target", "2", "0", "--out", str(tmp_path / "o")])
    run = Path(str(report["results"]))
    assert all(json.loads(x)["obstacles"] == [] for x in (run / "obstacles.jsonl").open())
    markers = read_bag(run / "annotated", ros1=False)["/octonav/obstacles"]
    assert all(len(m.markers) == 1 for m in markers)  # type: ignore[attr-defined]  # DELETEALL only
