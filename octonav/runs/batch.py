"""Many recordings on Dask: one results folder each, a batch report, failures reported."""

from __future__ import annotations

import json
import re
import time
import traceback
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from rich.markup import escape
from rich.table import Table

from octonav.runs.progress import progress
from octonav.sinks.atomic import atomic_write_text
from octonav.sinks.results import DONE, latest_complete, print_table


def folder_name(input: Path, taken: set[str]) -> str:
    """A results folder name for `input` (bag folders: their name), unique in the batch."""
    base = input.parent.name if input.name == "metadata.yaml" else input.name
    name = re.sub(r"[^A-Za-z0-9_.-]+", "_", base) or "recording"
    candidate, n = name, 1
    while candidate in taken:
        n += 1
        candidate = f"{name}-{n}"
    taken.add(candidate)
    return candidate


def process_recording(input: str, out: str, settings: dict[str, Any]) -> dict[str, Any]:
    """One Dask task: plan one recording into `out`; never raises (errors are reported)."""
    return {**_process(input, out, settings), "worker": _worker_address()}


def _worker_address() -> str | None:
    from dask.distributed import get_worker

    try:
        return str(get_worker().address)
    except ValueError:  # not running on a worker
        return None


def _process(input: str, out: str, settings: dict[str, Any]) -> dict[str, Any]:
    from octonav.runs.plan import run_plan

    began = time.perf_counter()
    done = latest_complete(out)
    if done is not None and not settings.get("force"):
        previous = json.loads((done / DONE).read_text())
        return {"input": input, "status": "skipped", "frames": previous.get("frames", 0),
                "seconds": 0.0, "error": None, "results": str(done)}  # fmt: skip
    try:
        report = run_plan(Path(input), Path(out), show=False, **settings.get("plan", {}))
    except Exception as exc:  # reported in batch.json; the other recordings go on
        last = traceback.extract_tb(exc.__traceback__)[-1:]
        where = f" ({last[0].filename}:{last[0].lineno})" if last and not _expected(exc) else ""
        return {"input": input, "status": "failed", "frames": 0,
                "seconds": time.perf_counter() - began,
                "error": f"{type(exc).__name__}: {exc}{where}", "results": None}  # fmt: skip
    return {"input": input, "status": "ok", "frames": report["frames"],
            "seconds": report["seconds"], "error": None, "results": report["results"],
            "recording_s": report["recording_s"]}  # fmt: skip


def _expected(exc: Exception) -> bool:
    """Errors about the input or config (their message says it all), not bugs."""
    from octonav.config import ConfigError
    from octonav.sources import SourceError
    from perception import PerceptionError

    return isinstance(exc, SourceError | ConfigError | PerceptionError | OSError)


def run_batch(
    inputs: Sequence[Path], out: Path, *, settings: dict[str, Any], workers: int = 2,
    scheduler: str | None = None, client: Any = None, show: bool = True,
) -> dict[str, Any]:  # fmt: skip
    """Every recording as one Dask task; writes and returns `{"recordings": [...]}`."""
    from dask.distributed import Client, LocalCluster, as_completed

    taken: set[str] = set()
    jobs = [(str(p), str(out / folder_name(p, taken))) for p in inputs]
    began = time.perf_counter()
    own = client is None
    cluster = None
    if own and scheduler is None:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               host="127.0.0.1", dashboard_address=None)  # fmt: skip
    if own:
        client = Client(scheduler or cluster)
    try:
        futures = {client.submit(process_recording, i, o, settings, pure=False): i for i, o in jobs}
        rows: dict[str, dict[str, Any]] = {}
        with progress(len(futures), "batch", enabled=show) as step:
            for future in as_completed(futures):
                try:
                    rows[futures[future]] = future.result()
                except Exception as exc:  # a worker died: still a reported failure
                    rows[futures[future]] = {"input": futures[future], "status": "failed",
                                             "frames": 0, "seconds": 0.0, "results": None,
                                             "error": f"{type(exc).__name__}: {exc}"}  # fmt: skip
                step()
    finally:
        if own:
            client.close()
            if cluster is not None:
                cluster.close()
    report = {"recordings": [rows[i] for i, _ in jobs], "wall_s": time.perf_counter() - began}
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out / "batch.json", json.dumps(report, indent=1))
    if show:
        print_table(batch_table(report))
    return report


def batch_table(report: dict[str, Any]) -> Table:
    """The batch report as a rich table."""
    table = Table(title=f"batch ({report['wall_s']:.1f} s wall)")
    for column in ("recording", "status", "frames", "seconds", "error"):
        table.add_column(column, justify="right" if column in ("frames", "seconds") else "left")
    colours = {"ok": "green", "skipped": "cyan", "failed": "red"}
    for row in report["recordings"]:
        status = f"[{colours[row['status']]}]{row['status']}[/]"
        table.add_row(escape(row["input"]), status, str(row["frames"]), f"{row['seconds']:.2f}",
                      escape(row["error"] or ""))  # fmt: skip
    return table
