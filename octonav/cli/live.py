"""`octonav live`: VLP-16 UDP packets → obstacles, plans and walk/stop commands as scans arrive."""

from __future__ import annotations

import json
import logging
from pathlib import Path

import typer
from rich.console import Console
from rich.markup import escape
from rich.table import Table

from octonav.runs.live.status import percentiles

err = Console(stderr=True)
HELP = (
    "Run perception, the planner and the tripod gait on each VLP-16 scan as it completes.\n\n"
    "When processing falls behind, the newest scan wins and skipped scans are counted. "
    "No complete scan for --watchdog seconds: a stop command (zero velocity); walking resumes "
    "on fresh data. Malformed datagrams are counted. SIGINT/SIGTERM end the run cleanly.\n\n"
    "Writes OUT/obstacles.jsonl, plan.jsonl, commands.jsonl and live.json (also on stdout)."
)


def print_summary(summary: dict[str, object], out: Path, extra: dict[str, object]) -> None:
    """The end-of-run table on stderr."""
    table = Table(title=f"octonav live → {out}", show_header=False)
    latency = summary["latency_ms"]
    if not isinstance(latency, dict):
        raise TypeError(f"live summary: latency_ms is {type(latency).__name__}, not a mapping")
    rows = {
        "scans processed": summary["scans_processed"], "scans skipped": summary["scans_skipped"],
        "malformed datagrams": summary["malformed_datagrams"],
        "watchdog stops": summary["watchdog_stops"], "plans": summary["plans"],
        **{f"latency {k} (ms)": "—" if v is None else f"{v:.2f}" for k, v in latency.items()},
        **extra,
    }  # fmt: skip
    for key, value in rows.items():
        table.add_row(key, str(value))
    err.print(table)


def live(
    velodyne: str = typer.Option(..., "--velodyne", help="udp://HOST:PORT to listen on "
                                 "(udp://0.0.0.0:2368 for a VLP-16 on the LAN)."),
    target: tuple[float, float] = typer.Option(..., "--target", help="Target X Y (m, odom)."),
    config: str | None = typer.Option(None, "--config", help="Sensor preset (vlp16) or "
                                      "perception YAML; default vlp16."),
    duration: float | None = typer.Option(None, "--duration", min=0.0, help="Stop after S "
                                          "seconds (default: until SIGINT/SIGTERM)."),
    out: Path = typer.Option(Path("live"), "--out", help="Folder for obstacles.jsonl, "
                             "plan.jsonl, commands.jsonl and live.json."),
    watchdog: float = typer.Option(0.3, "--watchdog", min=0.01, help="Seconds without a "
                                   "complete scan before a stop command."),
    robot: str = typer.Option("octopus3", "--robot", help="Robot config name or YAML."),
    frame: str = typer.Option("odom", "--frame", help="Frame of the target: map or odom."),
    calibration: Path | None = typer.Option(None, "--calibration", help="Velodyne "
                                            "calibration YAML (default: the VLP-16's own)."),
    quiet: bool = typer.Option(False, "--quiet", help="No status line."),
    odometry: str = typer.Option("lidar", "--odometry", help="Robot pose: lidar (KISS-ICP "
                                 "on each scan, the default) or none (stays at the start)."),
    foxglove: str | None = typer.Option(None, "--foxglove", help="Serve the view to the "
                                        "Foxglove app at [HOST:]PORT (WebSocket)."),
) -> None:  # fmt: skip
    """Run the shared pipeline on each VLP-16 scan as it arrives (see HELP)."""
    from rich.logging import RichHandler

    from octonav.config import ConfigError
    from octonav.runs.live import LiveError, LiveOptions, LiveRun, parse_endpoint
    from perception import PerceptionError

    # Through the status line's console, so that log lines do not garble it.
    handler = RichHandler(console=err, show_path=False, show_time=True, markup=False)
    logging.basicConfig(level=logging.WARNING, format="%(message)s", handlers=[handler])
    try:
        if frame not in ("map", "odom"):
            raise ValueError(f"--frame must be map or odom, not {frame!r}")
        options = LiveOptions(
            endpoint=parse_endpoint(velodyne), target=target, out=out, duration_s=duration,
            watchdog_s=watchdog, robot=robot, perception=config or "vlp16", frame=frame,
            calibration=calibration, status=not quiet, odometry=odometry,
            foxglove=foxglove,
        )  # fmt: skip
        run = LiveRun(options, console=err)
        summary = run.run()
    except (LiveError, ConfigError, PerceptionError, ValueError, OSError) as exc:
        err.print(f"[red]error:[/red] {escape(str(exc))}", highlight=False, soft_wrap=True)
        raise typer.Exit(2) from None
    record = summary.live_json()
    joints = percentiles(summary.joint_latencies_ms)
    extra = {"scans assembled": summary.scans_assembled, "datagrams": summary.datagrams,
             "stopped by": summary.stopped_by,
             **{f"latency to joints {k} (ms)": "—" if v is None else f"{v:.2f}"
                for k, v in joints.items()}}  # fmt: skip
    if not quiet:
        print_summary(record, out, extra)
    typer.echo(json.dumps(record))


def register(app: typer.Typer) -> None:
    """Add `live` to the CLI."""
    app.command("live", help=HELP)(live)
