"""`octonav detect`: obstacle circles per frame of any recording, as JSON lines."""

from __future__ import annotations

import json
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
import typer
from rich.console import Console
from rich.markup import escape

from octonav.sinks.atomic import atomic_path
from octonav.sources import Source, SourceError, open_source
from octonav.sources.depthfile import DepthImageSource
from octonav.sources.kitti import KittiBinSource

err = Console(stderr=True)


class SourceOptions(dict[str, Any]):
    """The `open_source` keyword options shared by detect, plan and batch."""


def source_options(
    topic: str | None, n_frames: int | None, skip: int, start: float | None, end: float | None,
    intrinsics: str | None, depth_scale: float | None, calibration: Path | None,
) -> SourceOptions:  # fmt: skip
    """Collect the options (`intrinsics` as a file or `'fx fy cx cy'`)."""
    if intrinsics is not None and not Path(intrinsics).exists():
        try:
            intrinsics = tuple(float(v) for v in intrinsics.replace(",", " ").split())  # type: ignore[assignment]
        except ValueError:
            raise SourceError(
                f"--intrinsics {intrinsics!r}: neither a file nor 'fx fy cx cy'"
            ) from None
    return SourceOptions(topic=topic, n_frames=n_frames, skip=skip, start=start, end=end,
                         intrinsics=intrinsics, depth_scale=depth_scale,
                         velodyne_calibration=calibration)  # fmt: skip


def default_preset(source: Source) -> str:
    """The sensor preset to use when `--config` is not given."""
    if isinstance(source, DepthImageSource) or getattr(source, "info", None) is not None:
        return "kinect-v1"
    return "kitti-hdl64" if isinstance(source, KittiBinSource) else "vlp16"


def load_perception(config: str | None, source: Source) -> Any:
    """The perception config: `--config` (preset or YAML), else the source's default preset."""
    from octonav.config import load_sensor

    return load_sensor(config or default_preset(source))


@contextmanager
def progress(total: int | None, label: str, *, enabled: bool = True) -> Iterator[Any]:
    """A rich progress bar on stderr; `advance()` per frame."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeElapsedColumn

    columns = (BarColumn(), MofNCompleteColumn(), TimeElapsedColumn())
    with Progress(
        "{task.description}", *columns, console=err, transient=True, disable=not enabled
    ) as bar:
        task = bar.add_task(label, total=total)
        yield lambda: bar.advance(task)


def labels_name(frame: Any, multi: bool) -> str:
    """`<input stem>.npy`, with the frame index for bags and captures."""
    stem = Path(frame.source).stem or Path(frame.source).name
    return f"{stem}_{frame.index:06d}.npy" if multi else f"{stem}.npy"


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
DEPTH_SCALE = typer.Option(None, "--depth-scale", help="Depth PNG/TIFF units per metre.")
CALIBRATION = typer.Option(None, "--calibration", help="Velodyne calibration YAML.")
INPUT_HELP = "Bag, ROS2 bag folder, .mcap, .bin, .pcd, .ply, depth image, .pcap, or a folder."


def detect(
    input: Path = typer.Argument(..., help=INPUT_HELP),
    config: str | None = CONFIG,
    out: Path | None = typer.Option(None, "--out", help="JSON lines file (default: stdout)."),
    labels_out: Path | None = typer.Option(None, "--labels-out", help="Folder for labels."),
    topic: str | None = TOPIC,
    n_frames: int | None = N_FRAMES,
    skip: int = SKIP,
    start: float | None = START,
    end: float | None = END,
    intrinsics: str | None = INTRINSICS,
    depth_scale: float | None = DEPTH_SCALE,
    calibration: Path | None = CALIBRATION,
) -> None:
    """Detect obstacle circles in every frame: one JSON line per frame.

    Each line: stamp, source, frame_id (base_link), obstacles [{x, y, r}], ground
    {normal, offset}, timing_ms. Frames that cannot be decoded are reported and skipped.
    """
    from octonav.runs.processing import detect_record_and_labels
    from perception import PerceptionError

    try:
        options = source_options(
            topic, n_frames, skip, start, end, intrinsics, depth_scale, calibration
        )
        with open_source(input, **options) as source:
            cfg = load_perception(config, source)
            multi = not input.is_dir() or not input.suffix == ""
            lines = []
            with progress(None, f"detect {input.name}", enabled=out is not None) as advance:
                for frame in source:
                    record, labels = detect_record_and_labels(frame, cfg)
                    lines.append(json.dumps(record))
                    if out is None:
                        typer.echo(lines[-1])
                    if labels_out is not None:
                        labels_out.mkdir(parents=True, exist_ok=True)
                        multi = frame.topic != "" or input.suffix == ".pcap"
                        np.save(labels_out / labels_name(frame, multi), labels)
                    advance()
            for message in source.errors:
                err.print(f"[yellow]skipped:[/yellow] {escape(message)}", highlight=False)
            if not lines:
                raise SourceError(f"{input}: no frame could be read ({len(source.errors)} skipped)")
    except (*EXPECTED, PerceptionError) as exc:
        raise fail(exc) from None
    if out is not None:
        with atomic_path(out) as tmp:
            tmp.write_text("".join(line + "\n" for line in lines))
        err.print(f"{len(lines)} frames → {out}")


def register(app: typer.Typer) -> None:
    """Add `detect` to the CLI."""
    app.command("detect")(detect)
