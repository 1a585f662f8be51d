"""`octonav simulate`: recordings read back with rosbags; packets decode to the clouds; truth."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from rosbags.highlevel import AnyReader
from scipy.spatial import cKDTree
from typer.testing import CliRunner

from octonav.cli import app
from octonav.sim.scenario import load_scenario
from octonav.sim.world import build_world
from octonav.sources.msgtypes import typestore_for
from octonav.sources.velodyne_packets import decode_packets


def _simulate(out: Path, *extra: str) -> None:
    # Both sensors at 10 Hz for 0.1 s: two frames each, at the same instants.
    args = ["simulate", "experiment3", "--out", str(out), "--max-cycles", "1", "--rate-hz", "10",
            "--duration", "0.1", *extra]  # fmt: skip
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output


@pytest.mark.parametrize("name, extra", [("walk.bag", ()), ("walk_db3", ()),
                                         ("walk_mcap", ("--storage", "mcap"))])  # fmt: skip
def test_recordings_read_back_with_the_same_frames(tmp_path: Path, name: str, extra: tuple) -> None:
    out = tmp_path / name
    _simulate(out, *extra)
    truth = json.loads(out.with_name(f"{out.stem}.truth.json").read_text())
    stamps = [row["stamp"] for row in truth["frames"]]
    assert len(stamps) == 2
    store = typestore_for(ros1=name.endswith(".bag"))
    seen: dict[str, list] = {}
    with AnyReader([out], default_typestore=store) as reader:
        for connection, time_ns, raw in reader.messages():
            msg = reader.deserialize(raw, connection.msgtype)
            seen.setdefault(connection.topic, []).append((time_ns * 1e-9, msg))
    for topic in ("/camera/depth/image_raw", "/camera/depth/camera_info", "/velodyne_points",
                  "/velodyne_packets", "/tf"):  # fmt: skip
        assert [round(t, 6) for t, _ in seen[topic]] == pytest.approx(stamps, abs=1e-6), topic
    assert len(seen["/tf_static"]) == 1
    image = seen["/camera/depth/image_raw"][0][1]
    assert image.encoding == "16UC1" and (image.width, image.height) == (640, 480)
    for (_, cloud), (_, scan) in zip(
        seen["/velodyne_points"], seen["/velodyne_packets"], strict=True
    ):
        xyz = np.frombuffer(bytes(cloud.data), np.float32).reshape(-1, 5)[:, :3]
        packets = [(p.stamp.sec + p.stamp.nanosec * 1e-9, bytes(p.data)) for p in scan.packets]
        decoded = decode_packets(packets)
        assert len(decoded) == len(xyz)
        error, _ = cKDTree(decoded[:, :3]).query(xyz)
        assert error.max() < 0.01


def test_truth_matches_the_world(tmp_path: Path) -> None:
    out = tmp_path / "walk.bag"
    _simulate(out)
    truth = json.loads(out.with_name("walk.truth.json").read_text())
    scenario = load_scenario("experiment3")
    world = build_world(scenario)
    chair = scenario.obstacles[0]
    for row in truth["frames"]:
        assert row["obstacles"] == world.truth_at(row["t"])
        assert truth["frame"] == "map" and row["circles"][0]["x"] == pytest.approx(
            chair.x + chair.vx * row["t"]
        )


def test_sources_reader_yields_the_recorded_frames(tmp_path: Path) -> None:
    from octonav.sources import open_source

    out = tmp_path / "walk_db3"
    _simulate(out)
    with open_source(out, topic="/velodyne_points") as source:
        frames = list(source)
    assert len(frames) == 2 and frames[0].extrinsic is not None
    assert frames[0].extrinsic[2, 3] == pytest.approx(1.1)


def test_existing_output_is_refused(tmp_path: Path) -> None:
    out = tmp_path / "walk.bag"
    out.write_text("x")
    result = CliRunner().invoke(app, ["simulate", "experiment1", "--out", str(out)])
    assert result.exit_code == 2 and "already exists" in result.output


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (("--perception", "radar"), "--perception: unknown mode 'radar' (kinect, vlp16)"),
        (("--storage", "zip"), "--storage: unknown storage 'zip' (sqlite3, mcap)"),
    ],
)
def test_unknown_choices_are_clear_errors(
    tmp_path: Path, extra: tuple[str, str], message: str
) -> None:
    """`--perception` / `--storage` outside their choices: exit 2 naming the option, no output."""
    out = tmp_path / "walk"
    result = CliRunner().invoke(app, ["simulate", "experiment1", "--out", str(out), *extra])
    assert result.exit_code == 2 and message in " ".join(result.output.split())
    assert not out.exists()


def test_sensors_at_their_real_rates_without_the_pose(tmp_path: Path) -> None:
    """Default rates: Kinect 30 Hz, VLP-16 10 Hz; truth at every frame; --no-pose drops /tf."""
    out = tmp_path / "walk"
    result = CliRunner().invoke(app, ["simulate", "experiment4", "--out", str(out), "--max-cycles",
                                      "1", "--duration", "0.2", "--no-pose"])  # fmt: skip
    assert result.exit_code == 0, result.output
    truth = json.loads(out.with_name("walk.truth.json").read_text())
    assert truth["rates_hz"] == {"kinect": 30.0, "vlp16": 10.0} and not truth["pose_recorded"]
    with AnyReader([out], default_typestore=typestore_for(ros1=False)) as reader:
        stamps: dict[str, list[float]] = {}
        for connection, time_ns, _ in reader.messages():
            stamps.setdefault(connection.topic, []).append(time_ns * 1e-9 - truth["epoch_s"])
    assert np.diff(stamps["/camera/depth/image_raw"]) == pytest.approx(1 / 30, abs=1e-6)
    assert np.diff(stamps["/velodyne_points"]) == pytest.approx(0.1, abs=1e-6)
    assert len(stamps["/camera/depth/image_raw"]) == 7 and len(stamps["/velodyne_points"]) == 3
    assert "/tf" not in stamps and len(stamps["/tf_static"]) == 1
    rows = truth["frames"]
    assert [r["t"] for r in rows] == pytest.approx(sorted(set(stamps["/camera/depth/image_raw"])),
                                                   abs=1e-6)  # fmt: skip
    assert [r["sensors"] for r in rows][::3] == [["kinect", "vlp16"]] * 3


@pytest.mark.parametrize(
    ("extra", "message"),
    [(("--sensors", "sonar"), "unknown ['sonar']"), (("--rate-hz", "0"), "--rate-hz must lie in")],
)
def test_bad_rates_and_sensors(tmp_path: Path, extra: tuple[str, str], message: str) -> None:
    out = tmp_path / "walk"
    result = CliRunner().invoke(app, ["simulate", "flat-floor", "--out", str(out), *extra])
    assert result.exit_code == 2 and message in " ".join(result.output.split())
    assert not out.exists()
