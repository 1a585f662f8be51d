"""`octonav calibrate` recovers a simulated mount; a preset's wrong mount gives `no_ground`."""

from __future__ import annotations

import json
import re
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from octonav.cli import app
from octonav.config import load_sensor
from octonav.sim.scenario import Box, Cylinder
from octonav.sim.sensors import DepthCamera, Lidar
from octonav.sim.world import Terrain, World
from perception import MountConfig, detect
from perception.calibration import CalibrationError, calibrate_mount

runner = CliRunner()

# Mounts unlike the presets' (kinect-v1: z 1.0, pitch 20°; vlp16: z 1.1, level), with a yaw
# the floor cannot show (calibrate keeps the base's).
KINECT_MOUNT = MountConfig(xyz=(0.3, 0.05, 0.85), rpy_deg=(1.5, 24.0, 2.0), optical_frame=True)
VLP16_MOUNT = MountConfig(xyz=(0.05, 0.0, 0.75), rpy_deg=(2.0, -3.0, 5.0))
POSES = [(0.0, 0.0, 0.0), (0.4, -0.3, 0.3), (-0.5, 0.6, -0.4)]  # x, y, yaw of each frame
OBSTACLES = [
    Cylinder(x=2.5, y=0.4, r=0.2, height=1.0),
    Cylinder(x=-3.0, y=2.0, r=0.3, height=1.2),
    Box(shape="box", x=3.0, y=-1.0, size=(0.6, 0.4, 0.5)),
]


def _world(ground: str) -> World:
    slope = 8.0 if ground == "sloped" else 0.0
    terrain = Terrain(kind="sloped" if slope else "flat", slope_deg=slope, slope_axis=(0.6, 0.8))
    return World(terrain=terrain, obstacles=list(OBSTACLES))


def _base_pose(world: World, x: float, y: float, yaw: float) -> np.ndarray:
    """map ← base_link of a robot standing on the terrain, its body parallel to it."""
    terrain = world.terrain
    grade = np.tan(np.radians(terrain.slope_deg)) if terrain.kind == "sloped" else 0.0
    ax, ay = terrain.slope_axis
    normal = np.array([-grade * ax, -grade * ay, 1.0])
    normal /= np.linalg.norm(normal)
    heading = np.array([np.cos(yaw), np.sin(yaw), 0.0])
    forward = heading - (heading @ normal) * normal
    forward /= np.linalg.norm(forward)
    pose = np.eye(4)
    pose[:3, :3] = np.column_stack([forward, np.cross(normal, forward), normal])
    pose[:3, 3] = (x, y, world.ground_height(x, y))
    return pose


def _kinect_folder(tmp_path: Path, ground: str) -> Path:
    world, camera = _world(ground), DepthCamera()
    folder = tmp_path / f"kinect-{ground}"
    folder.mkdir()
    rng = np.random.default_rng(3)
    for index, (x, y, yaw) in enumerate(POSES):
        pose = _base_pose(world, x, y, yaw) @ KINECT_MOUNT.matrix()
        depth, _ = camera.render(world, pose, 0.0, rng=rng)
        millimetres = np.round(depth * 1000.0).astype(np.uint16)  # 16UC1 as a Kinect driver writes
        assert cv2.imwrite(str(folder / f"{index:06d}.png"), millimetres)
    return folder


def _vlp16_scans(ground: str, mount: MountConfig = VLP16_MOUNT) -> list[np.ndarray]:
    world, lidar = _world(ground), Lidar()
    rng = np.random.default_rng(5)
    return [
        lidar.scan(world, _base_pose(world, x, y, yaw) @ mount.matrix(), 0.0, rng=rng).points()
        for x, y, yaw in POSES
    ]


def _vlp16_folder(tmp_path: Path, ground: str) -> Path:
    folder = tmp_path / f"vlp16-{ground}"
    folder.mkdir()
    for index, scan in enumerate(_vlp16_scans(ground)):
        scan[:, :4].astype(np.float32).tofile(folder / f"{index:06d}.bin")  # KITTI x y z i
    return folder


def _calibrate(source: Path, base: str, out: Path, *extra: str) -> str:
    result = runner.invoke(
        app, ["calibrate", str(source), "--config", base, "--out", str(out), "--frames", "3",
              *extra],
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    return result.output


def _assert_recovered(out: Path, truth: MountConfig, base: str) -> None:
    mount, preset = load_sensor(out).mount, load_sensor(base).mount
    assert mount.xyz[2] == pytest.approx(truth.xyz[2], abs=0.02)  # height within 2 cm
    assert mount.rpy_deg[0] == pytest.approx(truth.rpy_deg[0], abs=0.5)  # roll within 0.5°
    assert mount.rpy_deg[1] == pytest.approx(truth.rpy_deg[1], abs=0.5)  # pitch within 0.5°
    # x, y and yaw are the base's: the floor cannot show them, and the file says so.
    assert mount.xyz[:2] == preset.xyz[:2] and mount.rpy_deg[2] == preset.rpy_deg[2]
    text = out.read_text()
    assert yaml.safe_load(text)["extends"] == base
    assert "x, y and yaw are kept from" in text
    assert load_sensor(out).mount.optical_frame == preset.optical_frame


@pytest.mark.parametrize("ground", ["flat", "sloped"])
def test_kinect_mount_is_recovered(tmp_path: Path, ground: str) -> None:
    folder = _kinect_folder(tmp_path, ground)
    intrinsics = DepthCamera().intrinsics
    values = f"{intrinsics.fx} {intrinsics.fy} {intrinsics.cx} {intrinsics.cy}"
    out = tmp_path / "kinect-calibrated.yaml"
    output = _calibrate(folder, "kinect-v1", out, "--intrinsics", values)
    _assert_recovered(out, KINECT_MOUNT, "kinect-v1")
    for word in ("height", "roll", "pitch", "residual RMS", "inlier share", "status ok"):
        assert word in output


@pytest.mark.parametrize("ground", ["flat", "sloped"])
def test_vlp16_mount_is_recovered(tmp_path: Path, ground: str) -> None:
    out = tmp_path / "vlp16-calibrated.yaml"
    output = _calibrate(_vlp16_folder(tmp_path, ground), "vlp16", out)
    _assert_recovered(out, VLP16_MOUNT, "vlp16")
    assert "status ok" in output


def test_preset_mount_mismatch_is_no_ground_until_calibrated(tmp_path: Path) -> None:
    # The VLP-16 mounted 0.75 m up, rolled 2° and pitched −3°; the preset says 1.1 m, level.
    scan = _vlp16_scans("flat")[0]
    result = detect(scan, load_sensor("vlp16"))
    assert result.status == "no_ground" and result.ground is None
    found = re.search(r"tilted ([\d.]+)° and ([\d.]+) m above", result.message)
    assert found is not None and "octonav calibrate" in result.message, result.message
    # The floor 1.1 − 0.75 m above the preset's, tilted by the roll and pitch: √(2² + 3²)°.
    assert float(found[1]) == pytest.approx(np.hypot(2.0, 3.0), abs=0.3)
    assert float(found[2]) == pytest.approx(0.35, abs=0.03)
    assert "obstacles measured from the expected ground height" in result.message
    # Tilt only (the preset's height right): the tilt found is named.
    tilted = MountConfig(xyz=(0.0, 0.0, 1.1), rpy_deg=(0.0, 9.0, 0.0))
    result = detect(_vlp16_scans("flat", tilted)[0], load_sensor("vlp16"))
    assert result.status == "no_ground" and "tilted 9.0°" in result.message
    out = tmp_path / "mine.yaml"
    _calibrate(_vlp16_folder(tmp_path, "flat"), "vlp16", out)
    fixed = detect(scan, load_sensor(out))
    assert fixed.status == "ok" and fixed.ground is not None
    assert fixed.ground.tilt_deg < 0.5 and abs(fixed.ground.height_m) < 0.03
    assert len(fixed.circles) >= len(OBSTACLES)


def test_a_frame_without_floor_is_refused(tmp_path: Path) -> None:
    rng = np.random.default_rng(1)
    # A wall 3 m ahead and a ceiling-high clutter: nothing level below the sensor.
    wall = np.column_stack(
        [np.full(5000, 3.0), rng.uniform(-3, 3, 5000), rng.uniform(-1.0, 1.5, 5000),
         np.zeros(5000)]
    ).astype(np.float32)  # fmt: skip
    folder = tmp_path / "wall"
    folder.mkdir()
    wall.tofile(folder / "000000.bin")
    out = tmp_path / "never.yaml"
    result = runner.invoke(app, ["calibrate", str(folder), "--config", "vlp16", "--out", str(out)])
    assert result.exit_code == 2
    assert "frame 0: no plane below the sensor" in result.output
    assert "Traceback" not in result.output and not out.exists()


def test_no_dominant_floor_and_disagreeing_frames_are_refused() -> None:
    base = load_sensor("vlp16")
    band = base.ground.distance_threshold_m
    rng = np.random.default_rng(2)
    floor = np.column_stack([rng.uniform(-8, 8, (3000, 2)), np.full(3000, -1.1)])
    table = np.column_stack([rng.uniform(1, 5, (2500, 2)), np.full(2500, -0.35)])
    with pytest.raises(CalibrationError, match="no floor dominates: two planes"):
        calibrate_mount([np.vstack([floor, table])], base.mount, band_m=band)
    clutter = rng.uniform(-8, 8, (12000, 3))
    with pytest.raises(CalibrationError, match="no floor dominates: the largest plane holds"):
        calibrate_mount([np.vstack([floor, clutter])], base.mount, band_m=band)
    lower = floor - [0.0, 0.0, 0.1]  # the sensor 10 cm higher in the second frame
    with pytest.raises(CalibrationError, match="the frames disagree"):
        calibrate_mount([floor, lower], base.mount, band_m=band)
    # One floor, seen twice: the height is the floor's distance, nothing else changes.
    fit = calibrate_mount([floor, floor], base.mount, band_m=band)
    assert fit.height_m == pytest.approx(1.1, abs=1e-6) and abs(fit.pitch_deg) < 1e-6


def test_out_must_not_be_the_base(tmp_path: Path) -> None:
    base = tmp_path / "base.yaml"
    base.write_text("extends: vlp16\n")
    result = runner.invoke(
        app, ["calibrate", str(tmp_path), "--config", str(base), "--out", str(base)]
    )
    assert result.exit_code == 2 and "is the --config file itself" in result.output


def test_detect_json_reports_tilt_height_and_the_reason(tmp_path: Path) -> None:
    folder = _vlp16_folder(tmp_path, "flat")
    out = tmp_path / "mine.yaml"
    _calibrate(folder, "vlp16", out)
    for config, status in (("vlp16", "no_ground"), (str(out), "ok")):
        result = runner.invoke(app, ["detect", str(folder / "000000.bin"), "--config", config])
        assert result.exit_code == 0, result.output
        record = json.loads(result.output.splitlines()[0])
        assert record["status"] == status
        if status == "ok":
            ground = record["ground"]
            assert set(ground) == {"normal", "offset", "tilt_deg", "height_m"}
            assert ground["tilt_deg"] < 0.5 and abs(ground["height_m"]) < 0.03
            # The plane's z at the feet and its tilt follow from normal and offset.
            normal = np.array(ground["normal"])
            assert ground["height_m"] == pytest.approx(-ground["offset"] / normal[2], abs=1e-3)
            assert record["message"] == ""
        else:
            assert record["ground"] is None and "octonav calibrate" in record["message"]
