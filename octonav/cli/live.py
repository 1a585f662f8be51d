"""`octonav live`: Velodyne or Ouster UDP packets → obstacles, plans and walk/stop commands."""

from __future__ import annotations

import logging
from pathlib import Path

import typer
from rich.console import Console
from rich.markup import escape
from rich.table import Table

from octonav.cli._checks import finite, target_xy
from octonav.sinks.strict_json import dumps

err = Console(stderr=True)
HELP = (
    "Run perception, the planner and the tripod gait on each LiDAR scan as it completes: any "
    "Velodyne (--velodyne; the model from its packets, or --sensor-model) or an Ouster "
    "(--ouster with --meta).\n\n"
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
    velodyne: str | None = typer.Option(None, "--velodyne", help="udp://HOST:PORT to listen "
                                        "on (udp://0.0.0.0:2368 for a Velodyne on the LAN)."),
    ouster: str | None = typer.Option(None, "--ouster", help="udp://HOST:PORT of an Ouster's "
                                      "lidar packets (udp://0.0.0.0:7502); needs --meta."),
    meta: Path | None = typer.Option(None, "--meta", help="Ouster metadata JSON (--ouster)."),
    returns: str = typer.Option("first", "--returns", help="Ouster returns: first or both."),
    sensor_model: str | None = typer.Option(None, "--sensor-model", help="Velodyne model "
                                            "(default: from the packets' factory bytes)."),
    target: tuple[float, float] = typer.Option(..., "--target", help="Target X Y (m, odom)."),
    config: str | None = typer.Option(None, "--config", help="Sensor preset or perception "
                                      "YAML; default vlp16 (Velodyne) or os0/os1/os2 (Ouster)."),
    duration: float | None = typer.Option(None, "--duration", min=0.0, help="Stop after S "
                                          "seconds (default: until SIGINT/SIGTERM)."),
    out: Path = typer.Option(Path("live"), "--out", help="Folder for obstacles.jsonl, "
                             "plan.jsonl, commands.jsonl and live.json."),
    watchdog: float = typer.Option(0.3, "--watchdog", min=0.01, help="Seconds without a "
                                   "complete scan before a stop command."),
    robot: str = typer.Option("octopus3", "--robot", help="Robot config name or YAML."),
    frame: str = typer.Option("odom", "--frame", help="Frame of the target: map or odom."),
    calibration: Path | None = typer.Option(None, "--calibration", help="Velodyne "
                                            "calibration YAML (default: the model's bundled one)."),
    quiet: bool = typer.Option(False, "--quiet", help="No status line."),
    odometry: str = typer.Option("lidar", "--odometry", help="Robot pose: lidar (KISS-ICP "
                                 "on each scan, the default) or none (stays at the start)."),
    foxglove: str | None = typer.Option(None, "--foxglove", help="Serve the view to the "
                                        "Foxglove app at [HOST:]PORT (WebSocket)."),
    receiver: str = typer.Option("process", "--receiver", help="Read and assemble packets in "
                                 "a process of their own (default: off the pipeline's GIL, "
                                 "a small machine keeps up with the packets) or a thread."),
    priority: str = typer.Option("auto", "--priority", help="CPU priority of the receiver "
                                 "and the plan: realtime (SCHED_RR), high (nice -10), normal, "
                                 "or auto (realtime where permitted, else high, else normal)."),
) -> None:  # fmt: skip
    """Run the shared pipeline on each LiDAR scan as it arrives (see HELP)."""
    from rich.logging import RichHandler

    from octonav.config import ConfigError
    from octonav.runs.live import LiveError, LiveOptions, LiveRun, parse_endpoint
    from octonav.runs.live.scheduling import PRIORITIES
    from octonav.runs.live.status import percentiles
    from octonav.sources import SourceError
    from perception import PerceptionError

    # Through the status line's console, so that log lines do not garble it.
    handler = RichHandler(console=err, show_path=False, show_time=True, markup=False)
    logging.basicConfig(level=logging.WARNING, format="%(message)s", handlers=[handler])
    try:
        if frame not in ("map", "odom"):
            raise ValueError(f"--frame must be map or odom, not {frame!r}")
        if receiver not in ("thread", "process"):
            raise ValueError(f"--receiver must be thread or process, not {receiver!r}")
        if priority not in PRIORITIES:
            raise ValueError(f"--priority must be one of {', '.join(PRIORITIES)}, not {priority!r}")
        finite(duration, "--duration")
        finite(watchdog, "--watchdog", positive=True)
        url, preset = sensor_stream(velodyne, ouster, meta, returns, sensor_model, calibration)
        options = LiveOptions(
            endpoint=parse_endpoint(url, default_port=7502 if ouster else 2368),
            target=target_xy(target),  # type: ignore[arg-type]
            out=out, duration_s=duration, watchdog_s=watchdog, robot=robot,
            perception=config or preset, frame=frame, calibration=calibration,
            status=not quiet, sensor_model=sensor_model, ouster_meta=meta if ouster else None,
            returns=returns,
            odometry=odometry, foxglove=foxglove, receiver=receiver, priority=priority,
        )  # fmt: skip
        run = LiveRun(options, console=err)
        summary = run.run()
    except (LiveError, ConfigError, PerceptionError, SourceError, ValueError, OSError) as exc:
        err.print(f"[red]error:[/red] {escape(str(exc))}", highlight=False, soft_wrap=True)
        raise typer.Exit(2) from None
    except Exception as exc:  # a fault, not bad input: a stop was sent, outputs and live.json kept
        err.print(f"[red]error:[/red] live run failed: {escape(type(exc).__name__)}: "
                  f"{escape(str(exc))} (outputs kept in {escape(str(out))})",
                  highlight=False, soft_wrap=True)  # fmt: skip
        raise typer.Exit(1) from None
    record = summary.live_json()
    joints = percentiles(summary.joint_latencies_ms)
    extra = {"scans assembled": summary.scans_assembled, "datagrams": summary.datagrams,
             "stopped by": summary.stopped_by,
             **{f"latency to joints {k} (ms)": "—" if v is None else f"{v:.2f}"
                for k, v in joints.items()}}  # fmt: skip
    if not quiet:
        print_summary(record, out, extra)
    typer.echo(dumps(record))


def sensor_stream(
    velodyne: str | None, ouster: str | None, meta: Path | None, returns: str,
    sensor_model: str | None, calibration: Path | None,
) -> tuple[str, str]:  # fmt: skip
    """The URL to listen on and the default preset; the sensor options checked (ValueError)."""
    from octonav.sources.ouster import read_metadata
    from octonav.sources.velodyne import load_calibration, resolve_model

    if (velodyne is None) == (ouster is None):
        raise ValueError("give one of --velodyne udp://HOST:PORT or --ouster udp://HOST:PORT")
    if returns not in ("first", "both"):
        raise ValueError(f"--returns {returns!r}: expected first or both")
    if ouster is not None:
        if meta is None:
            raise ValueError("--ouster needs --meta FILE (the sensor's metadata JSON)")
        if sensor_model is not None or calibration is not None:
            raise ValueError("--sensor-model and --calibration are Velodyne options, not Ouster's")
        family = str(read_metadata(meta).prod_line).replace("-", "").lower()[:3]
        return ouster, family if family in ("os0", "os1", "os2") else "os1"
    model = resolve_model(sensor_model)
    if calibration is not None:
        load_calibration(calibration, model=model)
    return str(velodyne), "vlp16"


def register(app: typer.Typer) -> None:
    """Add `live` to the CLI."""
    app.command("live", help=HELP)(live)
