"""`octonav plan`: perception, the planner and the tripod gait over a recording → results folder."""

from __future__ import annotations

from pathlib import Path

import typer
from rich.markup import escape

from octonav.cli._checks import finite, quiet_source_logs, target_xy
from octonav.cli._options import (
    CALIBRATION,
    CONFIG,
    DEPTH_SCALE,
    END,
    EXPECTED,
    INPUT_HELP,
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


def plan(
    input: Path = typer.Argument(..., help=INPUT_HELP),
    target: tuple[float, float] = typer.Option(..., "--target", help="Target X Y (m)."),
    frame: str = typer.Option("odom", "--frame", help="Frame of the target: map or odom."),
    out: Path = typer.Option(Path("results"), "--out", help="Results folder (a run inside)."),
    robot: str = typer.Option("octopus3", "--robot", help="Robot config name or YAML."),
    config: str | None = CONFIG,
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
    no_bag: bool = typer.Option(False, "--no-bag", help="Skip the annotated bag."),
    memory: bool | None = MEMORY,
    odometry: str = ODOMETRY,
    foxglove: str | None = typer.Option(
        None, "--foxglove", help="Serve the run to the Foxglove app at [HOST:]PORT (WebSocket)."
    ),
) -> None:
    """Plan over a recording: obstacles.jsonl, plan.jsonl, joints.csv, figures, timing,
    the config used and an annotated bag, in OUT/<timestamp>/ (OUT/latest links it)."""
    from octonav.config import ConfigError
    from octonav.runs.plan import run_plan
    from octonav.runs.progress import err
    from octonav.sinks.strict_json import dumps
    from perception import PerceptionError

    quiet_source_logs()
    if frame not in ("map", "odom"):
        raise fail(ValueError(f"--frame must be map or odom, not {frame!r}"))
    try:
        check_odometry(odometry)
        target = target_xy(target)  # type: ignore[assignment]
        for value, option in ((start, "--start"), (end, "--end")):
            finite(value, option)
        options = source_options(topic, n_frames, skip, start, end, intrinsics, depth_scale,
                                 calibration, sensor_model, meta, returns)  # fmt: skip
        report = run_plan(input, out, target=target, frame=frame, robot=robot, config=config,
                          options=options, bag=not no_bag, memory=memory,
                          odometry=odometry, foxglove=foxglove)  # fmt: skip
    except (*EXPECTED, PerceptionError, ConfigError) as exc:
        raise fail(exc) from None
    for message in report.get("skipped_frames", []):  # each once, here (the source logs quiet)
        err.print(f"[yellow]skipped:[/yellow] {escape(message)}", highlight=False, soft_wrap=True)
    typer.echo(dumps({k: v for k, v in report.items() if k != "skipped_frames"}))


def register(app: typer.Typer) -> None:
    """Add `plan` to the CLI."""
    app.command("plan")(plan)
