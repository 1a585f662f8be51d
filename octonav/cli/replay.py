"""`octonav replay`: send a recording's Velodyne packets over UDP at the recorded pace."""

from __future__ import annotations

import json
import threading
from pathlib import Path

import typer
from rich.console import Console
from rich.markup import escape

err = Console(stderr=True)
HELP = (
    "Send the Velodyne packets of RECORDING (or an Ouster .pcap's lidar packets) to --to, paced "
    "by their stamps / --rate."
    "\n\nEnds after one pass (with --loop, on SIGINT/SIGTERM) and prints what it sent as JSON."
)


def replay(
    recording: Path = typer.Argument(..., help="Bag with velodyne_msgs/VelodyneScan (ROS1, ROS2 "
                                     "folder, .mcap; a simulated recording too) or a .pcap."),
    to: str = typer.Option(..., "--to", help="udp://HOST:PORT to send to."),
    rate: float = typer.Option(1.0, "--rate", help="Speed-up of the recorded pace (3 = 3×)."),
    loop: bool = typer.Option(False, "--loop", help="Repeat the recording until interrupted."),
    sensor_model: str | None = typer.Option(None, "--sensor-model", help="Velodyne model the "
                                            "packets must be (default: any)."),
    meta: Path | None = typer.Option(None, "--meta", help="Ouster metadata JSON of a .pcap "
                                     "(default: the .json beside it)."),
) -> None:  # fmt: skip
    """Send a recording's Velodyne packets over UDP (see HELP)."""
    import signal

    from octonav.runs.live import LiveError, parse_endpoint
    from octonav.runs.replay import replay as send
    from octonav.sources import SourceError
    from octonav.sources.ouster import read_metadata
    from octonav.sources.velodyne import resolve_model

    stop = threading.Event()
    previous = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    for sig in previous:
        signal.signal(sig, lambda *_: stop.set())
    try:
        if not rate > 0:
            raise ValueError(f"--rate must be > 0, got {rate}")
        model = resolve_model(sensor_model)
        if meta is not None:
            read_metadata(meta)
        stats = send(recording, parse_endpoint(to), rate=rate, loop=loop, stop=stop, model=model,
                     meta=meta)  # fmt: skip
    except (LiveError, SourceError, ValueError, OSError) as exc:
        err.print(f"[red]error:[/red] {escape(str(exc))}", highlight=False, soft_wrap=True)
        raise typer.Exit(2) from None
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)
    typer.echo(json.dumps({"packets": stats.packets, "refused": stats.refused, "loops": stats.loops,
                           "seconds": round(stats.seconds, 3),
                           "recording_s": round(stats.recording_s, 4)}))  # fmt: skip


def register(app: typer.Typer) -> None:
    """Add `replay` to the CLI."""
    app.command("replay", help=HELP)(replay)
