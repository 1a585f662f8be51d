"""Options and error handling shared by the commands that read recordings (detect, plan, batch)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import typer
from rich.markup import escape

from octonav.cli._checks import finite
from octonav.runs.progress import err
from octonav.sources import SourceError


class SourceOptions(dict[str, Any]):
    """The `open_source` keyword options shared by detect, plan and batch."""


def source_options(
    topic: str | None, n_frames: int | None, skip: int, start: float | None, end: float | None,
    intrinsics: str | None, depth_scale: float | None, calibration: Path | None,
    sensor_model: str | None = None, meta: Path | None = None, returns: str = "first",
) -> SourceOptions:  # fmt: skip
    """Collect the options (`intrinsics` as a file or `'fx fy cx cy'`), checking the sensor ones.

    An unknown `--sensor-model`, a missing or malformed `--calibration` / `--meta`, a bad
    `--returns` or `--depth-scale` are SourceErrors (one line, exit 2) before anything is read.
    """
    model = None
    if sensor_model is not None or calibration is not None:  # the decoder only when asked
        from octonav.sources.velodyne import load_calibration, resolve_model

        model = resolve_model(sensor_model)
        if calibration is not None:
            load_calibration(calibration, model=model)
    if meta is not None:
        from octonav.sources.ouster import read_metadata

        read_metadata(meta)
    if returns not in ("first", "both"):
        raise SourceError(f"--returns {returns!r}: expected first or both")
    try:
        finite(depth_scale, "--depth-scale", positive=True)
    except ValueError as exc:
        raise SourceError(str(exc)) from None
    if intrinsics is not None and not Path(intrinsics).exists():
        try:
            intrinsics = tuple(float(v) for v in intrinsics.replace(",", " ").split())  # type: ignore[assignment]
        except ValueError:
            raise SourceError(
                f"--intrinsics {intrinsics!r}: neither a file nor 'fx fy cx cy'"
            ) from None
    return SourceOptions(topic=topic, n_frames=n_frames, skip=skip, start=start, end=end,
                         intrinsics=intrinsics, depth_scale=depth_scale,
                         velodyne_calibration=calibration, velodyne_model=model, meta=meta,
                         returns=returns)  # fmt: skip


def fail(exc: Exception) -> typer.Exit:
    """Print an error (no traceback) and return the exit to raise."""
    err.print(f"[red]error:[/red] {escape(str(exc))}", highlight=False, soft_wrap=True)
    return typer.Exit(2)


EXPECTED = (SourceError, ValueError, OSError)


CONFIG = typer.Option(
    None, "--config", help="Sensor preset (kinect-v1, vlp16, kitti-hdl64) or YAML."
)
TOPIC = typer.Option(None, "--topic", help="Bag topic (default: found by message type).")
N_FRAMES = typer.Option(None, "--n-frames", min=1, help="At most this many frames.")
SKIP = typer.Option(0, "--skip", min=0, help="Frames to skip first.")
START = typer.Option(None, "--start", help="Seconds from the recording's start.")
END = typer.Option(None, "--end", help="Seconds from the recording's start.")
INTRINSICS = typer.Option(None, "--intrinsics", help="Depth images: file or 'fx fy cx cy'.")
DEPTH_SCALE = typer.Option(
    None, "--depth-scale", help="Depth PNG/TIFF/PGM units per metre (1000: mm, 5000: TUM)."
)
CALIBRATION = typer.Option(
    None, "--calibration", help="Velodyne calibration YAML (ROS velodyne_pointcloud format; "
    "default: the decoder's bundled one for the model)."
)  # fmt: skip
SENSOR_MODEL = typer.Option(
    None, "--sensor-model", help="Velodyne model (VLP16, VLP32C, HDL32E, HDL64E_S3, VLS128, "
    "PuckHiRes, ...; default: from the packets' factory bytes)."
)  # fmt: skip
META = typer.Option(
    None, "--meta", help="Ouster metadata JSON (default: the .json beside the .pcap, or the "
    "bag's metadata topic)."
)  # fmt: skip
RETURNS = typer.Option("first", "--returns", help="Ouster returns: first or both.")
INPUT_HELP = (
    "Bag, ROS2 bag folder, .mcap, .bin, .pcd, .ply, depth image (.png/.tif/.pgm), Velodyne or "
    "Ouster .pcap, or a folder."
)
ODOMETRY = typer.Option(
    "auto",
    "--odometry",
    help="Robot pose: recording (/tf odom→base_link or nav_msgs/Odometry), lidar (KISS-ICP on "
    "each scan), none, or auto (recording when present, else lidar for LiDAR sources, else "
    "none). Depth-only sources: recording or none.",
)
MEMORY = typer.Option(
    None,
    "--memory/--no-memory",
    help="Plan on a map-frame memory of tracked obstacles (ids, velocities; kept when they "
    "leave the view) instead of each frame's circles alone. Default: on whenever there is a pose.",
    show_default=False,
)


def check_odometry(mode: str) -> str:
    """The mode, or a ValueError naming the option (before any recording is opened)."""
    from octonav.runs.odometry import MODES

    if mode not in MODES:
        raise ValueError(f"--odometry: unknown mode {mode!r} ({', '.join(MODES)})")
    return mode
