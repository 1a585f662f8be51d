"""`octonav calibrate`: measure the sensor mount on a level floor, write a sensor YAML."""

from __future__ import annotations

from pathlib import Path

import typer
from rich.markup import escape

from octonav.cli._options import (
    CALIBRATION,
    DEPTH_SCALE,
    END,
    EXPECTED,
    INPUT_HELP,
    INTRINSICS,
    SKIP,
    START,
    TOPIC,
    fail,
    source_options,
)


def calibrate(
    input: Path = typer.Argument(..., help=INPUT_HELP),
    config: str = typer.Option(
        ..., "--config", help="Base sensor preset (kinect-v1, vlp16, …) or YAML to extend."
    ),
    out: Path = typer.Option(..., "--out", help="The sensor YAML to write."),
    frames: int = typer.Option(10, "--frames", min=1, help="Fit over the first N frames."),
    min_floor_share: float = typer.Option(
        0.25,
        "--min-floor-share",
        min=0.01,
        max=1.0,
        help="Share of a frame's points the floor must hold (lower for cluttered views).",
    ),
    topic: str | None = TOPIC,
    skip: int = SKIP,
    start: float | None = START,
    end: float | None = END,
    intrinsics: str | None = INTRINSICS,
    depth_scale: float | None = DEPTH_SCALE,
    calibration: Path | None = CALIBRATION,
) -> None:
    """Measure the mount's height, roll and pitch from frames of a level floor.

    The sensor must see mostly level floor (the robot standing on it). The floor is fitted in
    the sensor frame over the first N frames (RANSAC, then least squares); OUT is written as
    `extends: CONFIG` with the mount's z, roll and pitch replaced (x, y, yaw stay CONFIG's).
    Refused (exit 2) when no floor dominates a frame or the frames' floors disagree.
    """
    from octonav.runs.calibrate import run_calibrate
    from octonav.runs.progress import err
    from perception import PerceptionError

    try:
        options = source_options(
            topic, frames, skip, start, end, intrinsics, depth_scale, calibration
        )
        result = run_calibrate(
            input, base=config, out=out, frames=frames, options=options,
            min_floor_share=min_floor_share,
        )  # fmt: skip
    except (*EXPECTED, PerceptionError) as exc:
        raise fail(exc) from None
    for message in result.warnings:
        err.print(f"[yellow]note:[/yellow] {escape(message)}", highlight=False, soft_wrap=True)
    fit, base = result.fit, result.base.mount
    check = result.check
    ground = check.ground
    typer.echo(
        f"calibrated on {fit.frames} frame(s) of {input.name} (base {config}):\n"
        f"  height {fit.height_m:8.4f} m   (base {base.xyz[2]:g} m)\n"
        f"  roll   {fit.roll_deg:8.3f} °   (base {base.rpy_deg[0]:g}°)\n"
        f"  pitch  {fit.pitch_deg:8.3f} °   (base {base.rpy_deg[1]:g}°)\n"
        f"  floor residual RMS {fit.rms_m:.4f} m, inlier share {fit.inlier_share:.2f}; frames "
        f"agree within {fit.spread_deg:.2f}° and {fit.spread_m:.3f} m\n"
        f"  x, y, yaw kept from the base ({base.xyz[0]:g} m, {base.xyz[1]:g} m, "
        f"{base.rpy_deg[2]:g}°): a floor cannot show them\n"
        f"→ {out}"
        + (
            f"; with it the first frame's ground is tilted {ground.tilt_deg:.2f}° at "
            f"{ground.height_m:+.3f} m (status {check.status})"
            if ground is not None
            else f"; with it the first frame is {check.status}: {check.message}"
        )
    )


def register(app: typer.Typer) -> None:
    """Add `calibrate` to the CLI."""
    app.command("calibrate")(calibrate)
