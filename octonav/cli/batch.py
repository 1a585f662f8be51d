"""`octonav batch`: many recordings on Dask, one results folder each, and a batch report."""

from __future__ import annotations

import signal
from pathlib import Path

import typer

from octonav.cli._checks import finite, target_xy
from octonav.cli._options import (
    CALIBRATION,
    CONFIG,
    DEPTH_SCALE,
    END,
    INTRINSICS,
    MEMORY,
    META,
    N_FRAMES,
    ODOMETRY,
    RETURNS,
    SENSOR_MODEL,
    SKIP,
    START,
    TOPIC,
    check_odometry,
    fail,
    source_options,
)


def batch(
    inputs: list[Path] = typer.Argument(..., help="Recordings (any format `plan` reads)."),
    out: Path = typer.Option(..., "--out", help="Batch folder: one results folder per input."),
    target: tuple[float, float] | None = typer.Option(None, "--target", help="Target X Y (m)."),
    frame: str = typer.Option("odom", "--frame", help="Frame of the target: map or odom."),
    robot: str = typer.Option("octopus3", "--robot", help="Robot config name or YAML."),
    config: str | None = CONFIG,
    workers: int = typer.Option(2, "--workers", min=1, help="Local Dask workers (1 thread each)."),
    scheduler: str | None = typer.Option(None, "--scheduler", help="Existing Dask scheduler."),
    force: bool = typer.Option(False, "--force", help="Redo recordings already complete."),
    no_bag: bool = typer.Option(False, "--no-bag", help="Skip the annotated bags."),
    topic: str | None = TOPIC,
    n_frames: int | None = N_FRAMES,
    skip: int = SKIP,
    start: float | None = START,
    end: float | None = END,
    intrinsics: str | None = INTRINSICS,
    depth_scale: float | None = DEPTH_SCALE,
    calibration: Path | None = CALIBRATION,
    sensor_model: str | None = SENSOR_MODEL,
    meta: Path | None = META,
    returns: str = RETURNS,
    odometry: str = ODOMETRY,
    memory: bool | None = MEMORY,
) -> None:
    """Plan (or, without --target, detect) every recording on Dask; DIR/batch.json reports
    each one's status (ok, failed, skipped), frames, seconds and error."""
    from octonav.runs.batch import BatchInterrupted, run_batch

    try:
        check_odometry(odometry)
        target = target_xy(target)  # type: ignore[assignment]
        for value, option in ((start, "--start"), (end, "--end")):
            finite(value, option)
        options = source_options(topic, n_frames, skip, start, end, intrinsics, depth_scale,
                                 calibration, sensor_model, meta, returns)  # fmt: skip
        settings = {"force": force, "plan": {"target": target, "frame": frame, "robot": robot,
                    "config": config, "bag": not no_bag, "options": dict(options),
                    "odometry": odometry, "memory": memory}}  # fmt: skip
        report = run_batch(inputs, out, settings=settings, workers=workers, scheduler=scheduler)
    except (OSError, ValueError) as exc:
        raise fail(exc) from None
    except BatchInterrupted as exc:  # batch.json is written, the unfinished ones marked
        fail(RuntimeError(f"{exc}; {out / 'batch.json'} marks the unfinished recordings"))
        raise typer.Exit(128 + int(getattr(signal, exc.signal_name))) from None
    failed = sum(row["status"] == "failed" for row in report["recordings"])
    if failed:
        raise typer.Exit(1)


def register(app: typer.Typer) -> None:
    """Add `batch` to the CLI."""
    app.command("batch")(batch)
