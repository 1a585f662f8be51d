"""`octonav detect`: obstacle circles per frame of any recording, as JSON lines."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import typer
from rich.markup import escape

from octonav.cli._checks import finite, quiet_source_logs
from octonav.cli._options import (
    CALIBRATION,
    CONFIG,
    DEPTH_SCALE,
    END,
    EXPECTED,
    INPUT_HELP,
    INTRINSICS,
    META,
    N_FRAMES,
    RETURNS,
    SENSOR_MODEL,
    SKIP,
    START,
    TOPIC,
    fail,
    source_options,
)


def labels_name(frame: Any, multi: bool) -> str:
    """`<input stem>.npy`, with the frame index for bags and captures."""
    stem = Path(frame.source).stem or Path(frame.source).name
    return f"{stem}_{frame.index:06d}.npy" if multi else f"{stem}.npy"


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
    sensor_model: str | None = SENSOR_MODEL,
    meta: Path | None = META,
    returns: str = RETURNS,
) -> None:
    """Detect obstacle circles in every frame: one JSON line per frame.

    Each line: stamp, source, frame_id (base_link), obstacles [{x, y, r}], ground
    {normal, offset}, timing_ms. Frames that cannot be decoded are reported and skipped.
    """
    import numpy as np

    from octonav.runs.processing import detect_record_and_labels
    from octonav.runs.progress import err, progress
    from octonav.runs.sensor_choice import load_perception
    from octonav.sinks.atomic import atomic_path, check_target
    from octonav.sinks.strict_json import dumps
    from octonav.sources import SourceError, open_source
    from perception import PerceptionError

    quiet_source_logs()
    try:
        check_target(out)  # a folder or socket named by --out: say so before any work
        for value, option in ((start, "--start"), (end, "--end")):
            finite(value, option)
        options = source_options(
            topic,
            n_frames,
            skip,
            start,
            end,
            intrinsics,
            depth_scale,
            calibration,
            sensor_model,
            meta,
            returns,
        )
        with open_source(input, **options) as source:
            cfg = load_perception(config, source)
            multi = not input.is_dir() or not input.suffix == ""
            lines = []
            with progress(None, f"detect {input.name}", enabled=out is not None) as advance:
                for frame in source:
                    record, labels = detect_record_and_labels(frame, cfg)
                    lines.append(dumps(record))
                    if out is None:
                        typer.echo(lines[-1])
                    if labels_out is not None:
                        labels_out.mkdir(parents=True, exist_ok=True)
                        multi = frame.topic != "" or input.suffix == ".pcap"
                        np.save(labels_out / labels_name(frame, multi), labels)
                    advance()
            if not lines:  # the reason once, in the error itself
                why = "; ".join(source.errors) or "no frame in it"
                raise SourceError(
                    why if len(source.errors) == 1 and why.startswith(str(input))
                    else f"{input}: no frame could be read: {why}"
                )  # fmt: skip
            for message in source.errors:
                err.print(f"[yellow]skipped:[/yellow] {escape(message)}", highlight=False,
                          soft_wrap=True)  # fmt: skip
    except (*EXPECTED, PerceptionError) as exc:
        raise fail(exc) from None
    if out is not None:
        try:
            with atomic_path(out) as tmp, open(tmp, "w") as handle:
                handle.write("".join(line + "\n" for line in lines))
        except OSError as exc:
            raise fail(exc) from None
        err.print(f"{len(lines)} frames → {out}")


def register(app: typer.Typer) -> None:
    """Add `detect` to the CLI."""
    app.command("detect")(detect)
