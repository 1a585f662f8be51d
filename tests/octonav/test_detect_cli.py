"""`octonav detect` on real and synthetic recordings, and its errors."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from octonav.cli import app
from octonav.sinks.bagio import as_structured, pose_matrix, write_frames
from octonav.sources import Frame

runner = CliRunner()
VLP16_BAG = "velodyne_vlp16_rosbag2/1673400471837873222"


def pole_scan(seed: int) -> np.ndarray:
    """Flat ground 0.6 m below the sensor and one 0.3 m pole at (2.5, 0.4)."""
    rng = np.random.default_rng(seed)
    g = rng.uniform(-8, 8, (12000, 2))
    g = g[np.hypot(*g.T) > 1.0]
    ground = np.c_[g, -0.6 + rng.normal(0, 0.01, len(g))]
    a, h = rng.uniform(0, 2 * np.pi, 1500), rng.uniform(-0.6, 0.6, 1500)
    pole = np.c_[2.5 + 0.3 * np.cos(a), 0.4 + 0.3 * np.sin(a), h]
    return np.vstack([ground, pole]).astype(np.float32)


def pole_bag(path: Path, fmt: str, frames: int = 3) -> Path:
    items = [Frame(stamp=10 + 0.1 * i, source="sim", topic="/points", frame_id="lidar",
                   points=pole_scan(i), extrinsic=pose_matrix(0, 0, 0, z=0.6),
                   pose=pose_matrix(0, 0, 0)) for i in range(frames)]  # fmt: skip
    return write_frames(path, items, fmt=fmt)  # type: ignore[arg-type]


def test_real_vlp16_bag(shared_data: Path, tmp_path: Path) -> None:
    out, labels = tmp_path / "vlp.jsonl", tmp_path / "labels"
    result = runner.invoke(app, ["detect", str(shared_data / VLP16_BAG), "--out", str(out),
                                 "--labels-out", str(labels)])  # fmt: skip
    assert result.exit_code == 0, result.output
    records = [json.loads(line) for line in out.read_text().splitlines()]
    assert len(records) == 4
    for record in records:
        assert set(record) >= {"stamp", "source", "frame_id", "obstacles", "ground", "timing_ms"}
        assert record["frame_id"] == "base_link" and record["topic"] == "/velodyne_packets"
        assert all(set(o) == {"x", "y", "r"} and o["r"] > 0 for o in record["obstacles"])
    assert records[0]["stamp"] == pytest.approx(1673400471.737763, abs=1e-5)
    saved = sorted(labels.glob("*.npy"))
    assert [p.name for p in saved] == [f"1673400471837873222_{i:06d}.npy" for i in range(4)]
    assert np.load(saved[0]).dtype == np.uint8 and len(np.load(saved[0])) > 14000


@pytest.mark.parametrize("fmt", ["ros1", "sqlite3", "mcap"])
def test_synthetic_bags_find_the_pole(tmp_path: Path, fmt: str) -> None:
    bag = pole_bag(tmp_path / ("rec.bag" if fmt == "ros1" else "rec"), fmt)
    result = runner.invoke(app, ["detect", str(bag), "--skip", "1"])
    assert result.exit_code == 0, result.output
    lines = [json.loads(x) for x in result.stdout.splitlines() if x.startswith("{")]
    assert len(lines) == 2
    (pole,) = lines[0]["obstacles"]
    assert pole["x"] == pytest.approx(2.5, abs=0.05) and pole["y"] == pytest.approx(0.4, abs=0.05)
    assert lines[0]["ground"]["normal"][2] > 0.99


def test_kitti_folder_labels(shared_data: Path, tmp_path: Path) -> None:
    folder = shared_data / "semantickitti_seq00" / "velodyne"
    result = runner.invoke(app, ["detect", str(folder), "--n-frames", "1", "--labels-out",
                                 str(tmp_path)])  # fmt: skip
    assert result.exit_code == 0, result.output
    assert len(np.load(tmp_path / "000000.npy")) == (folder / "000000.bin").stat().st_size // 16


def test_ouster_bag_detects_on_the_os0_preset(shared_data: Path) -> None:
    """The raw-packet Ouster bag (once refused) is decoded by ouster-sdk: one frame, one line."""
    result = runner.invoke(app, ["detect", str(shared_data / "ouster" / "512x10_raw.bag")])
    assert result.exit_code == 0, result.output
    (line,) = [json.loads(x) for x in result.stdout.splitlines() if x.startswith("{")]
    assert line["source"].endswith("512x10_raw.bag") and "obstacles" in line


def test_cloud_without_xyz_names_file_and_topic(tmp_path: Path) -> None:
    from octonav.sinks.bagio import BagWriter

    bag = tmp_path / "noxyz.bag"
    with BagWriter(bag) as writer:
        writer.pointcloud("/velodyne_points", 1.0, as_structured(np.ones((5, 2)), ("a", "b")),
                          frame_id="lidar")  # fmt: skip
    result = runner.invoke(app, ["detect", str(bag)])
    assert result.exit_code == 2
    assert f"{bag}: /velodyne_points" in result.output and "no x, y, z field" in result.output
