"""LiDAR odometry (KISS-ICP) on simulated walks; the --odometry modes and their bad inputs."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from octonav.cli import app
from octonav.config import load_robot
from octonav.runs.odometry import LidarOdometry, Odometry, OdometryError, PoseEstimate
from octonav.sim.recording import record_walk
from octonav.sim.scenario import load_scenario

runner = CliRunner()
SAMPLES = Path(__file__).resolve().parents[2] / "datasets" / "samples"


def lines(path: Path) -> list[dict]:  # type: ignore[type-arg]
    return [json.loads(x) for x in path.open()]


@pytest.fixture(scope="module")
def flat_floor(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A featureless world (flat floor only), VLP-16 at 10 Hz, pose stripped: 5 scans."""
    out = tmp_path_factory.mktemp("flat") / "flat"
    record_walk(load_scenario("flat-floor"), load_robot("octopus3"), out, mode="vlp16",
                sensors=("vlp16",), pose=False, duration_s=0.4)  # fmt: skip
    return out


def test_hall_walk_followed_by_lidar_odometry(tmp_path: Path) -> None:
    """11 m down a hall at 10 Hz, /tf pose stripped: `plan --odometry lidar` follows the truth."""
    bag = tmp_path / "hall"
    summary = record_walk(load_scenario("hall"), load_robot("octopus3"), bag, mode="vlp16",
                          sensors=("vlp16",), pose=False)  # fmt: skip
    assert summary.status == "reached"
    truth = json.loads(summary.truth.read_text())
    assert truth["rates_hz"] == {"vlp16": 10.0} and not truth["pose_recorded"]
    stamps = np.array([row["stamp"] for row in truth["frames"]])
    assert np.diff(stamps) == pytest.approx(0.1, abs=1e-6)  # every scan, at the sensor's rate
    result = runner.invoke(app, ["plan", str(bag), "--topic", "/velodyne_points", "--target",
                                 "11", "0", "--odometry", "lidar", "--no-bag",
                                 "--out", str(tmp_path / "out")])  # fmt: skip
    assert result.exit_code == 0, result.output
    run = tmp_path / "out" / "latest"
    frames = lines(run / "obstacles.jsonl")
    assert len(frames) == len(truth["frames"])
    assert {f["pose_source"] for f in frames} == {"lidar"}
    assert all(f["odometry_failure"] is None for f in frames)
    want = truth["frames"][-1]["pose"]
    got = frames[-1]["pose"]
    start = truth["frames"][0]["pose"]  # odom = base_link at the first scan; the walk starts level
    distance = sum(math.dist((a["pose"]["x"], a["pose"]["y"]), (b["pose"]["x"], b["pose"]["y"]))
                   for a, b in zip(truth["frames"], truth["frames"][1:], strict=False))  # fmt: skip
    assert distance >= 10.0
    error = math.dist((got["x"], got["y"]), (want["x"] - start["x"], want["y"] - start["y"]))
    assert error <= 0.01 * distance, (error, distance)
    assert abs(math.degrees(got["yaw"] - (want["yaw"] - start["yaw"]))) <= 1.0
    plans = lines(run / "plan.jsonl")
    assert all(p["pose_source"] == "lidar" for p in plans)
    assert math.dist(plans[-1]["goal"], (11.0, 0.0)) < 1e-9
    assert math.hypot(got["x"] - 11.0, got["y"]) <= 0.15  # at the target (tolerance 0.10 m)


def test_featureless_floor_is_an_odometry_failure_and_the_robot_stops(
    flat_floor: Path, tmp_path: Path
) -> None:
    result = runner.invoke(app, ["plan", str(flat_floor), "--topic", "/velodyne_points",
                                 "--target", "3", "0", "--odometry", "lidar", "--no-bag",
                                 "--out", str(tmp_path)])  # fmt: skip
    assert result.exit_code == 0, result.output
    report = json.loads(result.output.strip().splitlines()[-1])
    assert report["odometry"]["failures"] == report["frames"] == 5
    assert report["odometry"]["scans_registered"] == 0
    frames = lines(tmp_path / "latest" / "obstacles.jsonl")
    assert all("featureless" in f["odometry_failure"] for f in frames)
    plans = lines(tmp_path / "latest" / "plan.jsonl")
    assert plans and all(p["status"] == "stopped" and p["distance_m"] == 0 for p in plans)
    assert "odometry failed" in plans[0]["reason"]
    assert not (tmp_path / "latest" / "joints.csv").exists()  # not one step on a guessed pose


def test_auto_uses_lidar_without_a_pose_and_the_recording_with_one(
    flat_floor: Path, tmp_path: Path
) -> None:
    result = runner.invoke(
        app,
        [
            "plan",
            str(flat_floor),
            "--topic",
            "/velodyne_points",
            "--target",
            "3",
            "0",
            "--no-bag",
            "--out",
            str(tmp_path / "a"),
            "--foxglove",  # the view is served while the run goes on
            "127.0.0.1:0",
        ],
    )
    assert result.exit_code == 0, result.output
    assert json.loads(result.output.strip().splitlines()[-1])["odometry"]["source"] == "lidar"
    bag = SAMPLES / "experiment1-kinect.bag"
    result = runner.invoke(
        app,
        [
            "plan",
            str(bag),
            "--topic",
            "/camera/depth/image_raw",
            "--target",
            "0",
            "6",
            "--no-bag",
            "--out",
            str(tmp_path / "b"),
        ],
    )
    assert result.exit_code == 0, result.output
    assert {p["pose_source"] for p in lines(tmp_path / "b" / "latest" / "plan.jsonl")} == {
        "recording"
    }


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--odometry", "gps"], "--odometry: unknown mode 'gps'"),
        (["--odometry", "lidar", "--topic", "/camera/depth/image_raw"], "depth source"),
    ],
)
def test_bad_modes_are_one_line_errors(args: list[str], message: str, tmp_path: Path) -> None:
    bag = SAMPLES / "experiment1-kinect.bag"
    result = runner.invoke(app, ["plan", str(bag), "--target", "0", "6", "--no-bag",
                                 "--out", str(tmp_path), *args])  # fmt: skip
    assert result.exit_code == 2
    assert message in result.output and len(result.output.strip().splitlines()) == 1


def test_recording_mode_without_odom_to_base_link(flat_floor: Path, tmp_path: Path) -> None:
    result = runner.invoke(app, ["plan", str(flat_floor), "--target", "3", "0", "--odometry",
                                 "recording", "--out", str(tmp_path)])  # fmt: skip
    assert result.exit_code == 2
    assert "odom → base_link" in result.output and str(flat_floor) in result.output
    assert len(result.output.strip().splitlines()) == 1


def room(rng: np.random.Generator) -> np.ndarray:
    """Four walls and a pillar, points above the floor (the floor itself is left out)."""
    n = 4000
    h = rng.uniform(0.3, 2.0, n)
    return np.vstack([
        np.c_[rng.uniform(-8, 8, n), np.full(n, 6.0), h],
        np.c_[np.full(n, 7.0), rng.uniform(-6, 6, n), h],
        np.c_[rng.uniform(-8, 8, n), np.full(n, -5.0), h],
        np.c_[np.full(n, -6.0), rng.uniform(-6, 6, n), h],
        np.c_[rng.normal(2, 0.2, n // 5), rng.normal(1, 0.2, n // 5), h[: n // 5]],
    ])  # fmt: skip


def seen_from(world: np.ndarray, mount: np.ndarray, x: float) -> np.ndarray:
    """The world in the sensor frame of a robot at (x, 0), heading along x."""
    base = np.eye(4)
    base[0, 3] = x
    sensor = base @ mount
    return (world - sensor[:3, 3]) @ sensor[:3, :3]


MOUNT = np.array(
    [[0.0, -1.0, 0.0, 0.2], [1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 1.0], [0.0, 0.0, 0.0, 1.0]]
)  # 1 m up, turned 90°: sensor x = base_link y


def test_lidar_odometry_composes_the_mount() -> None:
    """Poses come out as base_link in odom (= base_link at the first scan), not sensor poses."""
    world = room(np.random.default_rng(0))
    odometry = LidarOdometry()
    for k in range(12):
        estimate = odometry.update(seen_from(world, MOUNT, 0.05 * k), MOUNT)
        assert estimate.pose is not None, estimate.failure
        # x, y and heading: without the floor, height is what the walls leave free
        assert estimate.pose[:2, 3] == pytest.approx([0.05 * k, 0.0], abs=0.02)
        assert math.atan2(estimate.pose[1, 0], estimate.pose[0, 0]) == pytest.approx(0, abs=0.01)
    assert odometry.scans == 12 and odometry.failures == 0


def test_worker_process_registers_without_blocking_the_caller() -> None:
    """Live's worker: estimate and the hand-over after the decision return at once; the newest
    registered pose comes back later. A scan taken but never handed over goes with the next."""
    import time

    world = room(np.random.default_rng(1))
    odometry = Odometry("lidar", background=True)
    try:
        for k in range(6):
            frame = type("F", (), {"points": seen_from(world, MOUNT, 0.05 * k)})()
            tic = time.perf_counter()
            odometry.estimate(frame, MOUNT)
            assert odometry.worker is not None and not odometry.worker.busy  # not handed yet
            odometry.hand_over()  # after the frame's decision, as the pipeline does
            assert time.perf_counter() - tic < 0.05  # a hand-over, never a registration
            assert odometry.worker.busy
            assert odometry.worker is not None
            deadline = time.monotonic() + 60.0
            while odometry.worker.busy and time.monotonic() < deadline:
                time.sleep(0.01)
                odometry.worker.poll()
        latest = odometry.worker.latest
        assert latest.pose is not None and latest.pose[0, 3] == pytest.approx(0.25, abs=0.02)
        report = odometry.report()
        assert report["scans_registered"] == 6 and report["failures"] == 0
        for k in (6, 7):  # the frame of scan 6 fails before its decision: no hand_over
            frame = type("F", (), {"points": seen_from(world, MOUNT, 0.05 * k)})()
            odometry.estimate(frame, MOUNT)
        assert odometry.worker.busy  # scan 6 went to the worker with scan 7's estimate
    finally:
        odometry.close()
    assert odometry.worker is not None and not odometry.worker.process.is_alive()


def test_none_and_recording_modes_pass_the_frame_pose_through() -> None:
    from octonav.sources import Frame

    pose = np.eye(4)
    pose[0, 3] = 2.0
    frame = Frame(stamp=0.0, source="s", topic="", frame_id="x", points=np.zeros((1, 4)),
                  pose=pose)  # fmt: skip
    assert Odometry("none").estimate(frame, np.eye(4)) == PoseEstimate(None, "none")
    got = Odometry("recording").estimate(frame, np.eye(4))
    assert got.source == "recording" and got.pose is pose
    with pytest.raises(OdometryError):
        Odometry("auto")
