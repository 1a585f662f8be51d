"""`octonav calibrate`: the mount's height, roll and pitch from a recording of level floor."""

from __future__ import annotations

import os
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from octonav.config import is_path, load_sensor
from octonav.sinks.atomic import atomic_write_text
from octonav.sources import Frame, SourceError, open_source
from perception import Detection, PerceptionConfig, depth_to_points, detect
from perception.calibration import MIN_INLIER_SHARE, MountFit, calibrate_mount


@dataclass(frozen=True)
class Calibration:
    """What `calibrate` measured and wrote, and how detection fares with it."""

    fit: MountFit
    base: PerceptionConfig
    out: Path
    check: Detection  # the first frame through `detect` with the calibrated config
    warnings: tuple[str, ...]


def sensor_points(frame: Frame, config: PerceptionConfig) -> np.ndarray:
    """`(N, 3)` points of a frame in the sensor's data frame, inside the config's range."""
    lo, hi = config.range.min_m, config.range.max_m
    if frame.points is not None:
        points = np.asarray(frame.points[:, :3], dtype=np.float64)
        r = np.linalg.norm(points, axis=1)
        with np.errstate(invalid="ignore"):
            return points[(r >= lo) & (r <= hi)]
    if frame.depth is None or frame.intrinsics is None:
        raise SourceError(f"{frame.source}: {frame.topic}: frame holds neither points nor depth")
    depth = np.asarray(frame.depth)
    if np.issubdtype(depth.dtype, np.integer):  # raw units, as detect reads them
        depth = depth.astype(np.float32) / np.float32(config.depth.depth_scale)
    points = depth_to_points(depth, frame.intrinsics).astype(np.float64)  # optical frame
    with np.errstate(invalid="ignore"):
        return points[(points[:, 2] >= lo) & (points[:, 2] <= hi)]


def _extends_value(base: str, out: Path) -> str:
    # A preset by name; a file relative to the new YAML's folder (how `extends:` resolves it).
    if not is_path(base):
        return base
    return os.path.relpath(Path(base).resolve(), out.resolve().parent)


def calibrated_yaml(fit: MountFit, base: str, base_cfg: PerceptionConfig, out: Path,
                    source: Path) -> str:  # fmt: skip
    """The sensor YAML `calibrate` writes: `extends: BASE` and the measured mount."""
    m = fit.mount
    bx, by, bz = base_cfg.mount.xyz
    broll, bpitch, byaw = base_cfg.mount.rpy_deg
    stamp = datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC")
    header = [
        f"# Calibrated by `octonav calibrate` on {fit.frames} frame(s) of {source.name} ({stamp}).",
        "# The level floor seen in the sensor frame gave the mount's height (z), roll and pitch:",
        f"#   z {m.xyz[2]:.4f} m (base {bz:g}), roll {m.rpy_deg[0]:.3f}° (base {broll:g}), "
        f"pitch {m.rpy_deg[1]:.3f}° (base {bpitch:g});",
        f"#   floor residual RMS {fit.rms_m:.4f} m, inlier share {fit.inlier_share:.2f}.",
        f"# x, y and yaw are kept from {base} ({bx:g} m, {by:g} m, {byaw:g}°): a floor cannot",
        "# show them. Measure them on the robot if they matter (circle positions, headings).",
    ]
    body = {
        "extends": _extends_value(base, out),
        "name": out.stem,
        "mount": {
            "xyz": [round(float(v), 4) for v in m.xyz],
            "rpy_deg": [round(float(v), 3) for v in m.rpy_deg],
        },
    }
    return "\n".join(header) + "\n" + yaml.safe_dump(body, sort_keys=False, default_flow_style=None)


def run_calibrate(
    input: Path, *, base: str, out: Path, frames: int, options: dict[str, Any],
    min_floor_share: float = MIN_INLIER_SHARE,
) -> Calibration:  # fmt: skip
    """Fit the floor over the first `frames` frames, write the calibrated sensor YAML."""
    if is_path(base) and out.resolve() == Path(base).resolve():
        raise SourceError(f"--out {out}: is the --config file itself (write a new file)")
    base_cfg = load_sensor(base)
    warnings: list[str] = []
    clouds: list[np.ndarray] = []
    first: Frame | None = None
    with open_source(input, **{**options, "n_frames": frames}) as source:
        for frame in source:
            first = first or frame
            clouds.append(sensor_points(frame, base_cfg))
            if frame.extrinsic is not None and not warnings:
                warnings.append(
                    f"{frame.source}: {frame.topic}: the recording carries the sensor's "
                    f"extrinsic (/tf) for frame '{frame.frame_id}'; detect uses it instead of "
                    "the mount, so this calibration applies where no /tf is recorded"
                )
        errors = list(source.errors)
    if first is None:
        raise SourceError(f"{input}: no frame could be read ({len(errors)} skipped)")
    fit = calibrate_mount(
        clouds,
        base_cfg.mount,
        band_m=base_cfg.ground.distance_threshold_m,
        expected_height_m=base_cfg.ground.expected_height_m or 0.0,
        min_inlier_share=min_floor_share,
    )
    atomic_write_text(out, calibrated_yaml(fit, base, base_cfg, out, input))
    calibrated = load_sensor(out)
    data = first.points[:, :4] if first.points is not None else first.depth
    assert data is not None  # sensor_points refused a frame holding neither
    check = detect(data, calibrated, intrinsics=first.intrinsics)
    return Calibration(fit, base_cfg, out, check, tuple(warnings + errors))
