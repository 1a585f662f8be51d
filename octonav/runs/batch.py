"""Many recordings on Dask: one results folder each, a batch report, failures reported."""

from __future__ import annotations

import contextlib
import hashlib
import json
import re
import shutil
import signal
import threading
import time
import traceback
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

from rich.markup import escape
from rich.table import Table

from octonav.runs.progress import progress
from octonav.sinks.atomic import atomic_write_text
from octonav.sinks.results import DONE, latest_complete, print_table
from octonav.sinks.strict_json import dumps


def settings_key(input: Path, settings: dict[str, Any]) -> str:
    """A short hash of what shapes a recording's results: its full path and the plan settings.

    Named configs and robots count by name, YAML files also by their content (an edited file
    is another setting); `force` does not shape results and is left out.
    """
    plan = dict(settings.get("plan", {}))
    for key in ("config", "robot"):
        value = plan.get(key)
        if isinstance(value, str) and Path(value).is_file():
            plan[f"{key}_sha256"] = hashlib.sha256(Path(value).read_bytes()).hexdigest()
            plan[key] = str(Path(value).resolve())
    shaping = {"input": str(input.resolve()), "plan": plan}
    text = json.dumps(shaping, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:10]


def folder_name(input: Path, taken: set[str], key: str = "") -> str:
    """`<name>-<key>` for `input` (bag folders: their name), unique in the batch."""
    base = input.parent.name if input.name == "metadata.yaml" else input.name
    name = re.sub(r"[^A-Za-z0-9_.-]+", "_", base) or "recording"
    name = f"{name}-{key}" if key else name
    candidate, n = name, 1
    while candidate in taken:
        n += 1
        candidate = f"{name}-{n}"
    taken.add(candidate)
    return candidate


def remove_stale_parts(out: Path) -> list[Path]:
    """Delete `.part` folders a killed earlier batch left under `out`; returns them."""
    stale = [p for p in [*out.glob(".*.part"), *out.glob("*/.*.part")] if p.is_dir()]
    for path in stale:
        shutil.rmtree(path, ignore_errors=True)
    return stale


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
    previous = json.loads((done / DONE).read_text()) if done is not None else {}
    if done is not None and previous.get("input") == input and not settings.get("force"):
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
    """Every recording as one Dask task; writes and returns `{"recordings": [...]}`.

    Each recording's results go to `OUT/<name>-<key>/`, `key` a hash of its full path and the
    settings that shape them: a complete folder (every file `done.json` lists whole) is
    skipped only for that input and those settings. SIGINT/SIGTERM still write batch.json,
    the recordings not done marked `unfinished`, then raise `BatchInterrupted`.
    """
    taken: set[str] = set()
    jobs = [(str(p), str(out / folder_name(p, taken, settings_key(p, settings)))) for p in inputs]
    began = time.perf_counter()
    if out.exists() and not out.is_dir():
        raise NotADirectoryError(f"{out}: --out must be a folder")
    out.mkdir(parents=True, exist_ok=True)
    remove_stale_parts(out)
    rows: dict[str, dict[str, Any]] = {}
    interrupted: str | None = None
    try:
        with _signals_interrupt():
            _run_jobs(jobs, rows, settings, workers=workers, scheduler=scheduler, client=client,
                      show=show)  # fmt: skip
    except BatchInterrupted as exc:
        interrupted = exc.signal_name
    report: dict[str, Any] = {
        "recordings": [rows.get(i) or _unfinished(i, interrupted) for i, _ in jobs],
        "wall_s": time.perf_counter() - began,
    }
    if interrupted is not None:
        report["interrupted_by"] = interrupted
    atomic_write_text(out / "batch.json", dumps(report, indent=1))
    if show:
        print_table(batch_table(report))
    if interrupted is not None:
        raise BatchInterrupted(interrupted, report)
    return report


class BatchInterrupted(Exception):
    """SIGINT/SIGTERM during a batch: batch.json was written with the unfinished ones marked."""

    def __init__(self, signal_name: str, report: dict[str, Any] | None = None) -> None:
        super().__init__(f"batch interrupted by {signal_name}")
        self.signal_name = signal_name
        self.report = report


def _unfinished(input: str, interrupted: str | None) -> dict[str, Any]:
    return {"input": input, "status": "unfinished", "frames": 0, "seconds": 0.0,
            "results": None,
            "error": f"not finished: batch interrupted by {interrupted}"}  # fmt: skip


@contextlib.contextmanager
def _signals_interrupt() -> Iterator[None]:
    """SIGINT/SIGTERM raise `BatchInterrupted` in the main thread (elsewhere: no handlers)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum: int, frame: Any) -> None:
        raise BatchInterrupted(signal.Signals(signum).name)

    previous = {sig: signal.signal(sig, handler) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)


def _run_jobs(
    jobs: list[tuple[str, str]], rows: dict[str, dict[str, Any]], settings: dict[str, Any], *,
    workers: int, scheduler: str | None, client: Any, show: bool,
) -> None:  # fmt: skip
    from dask.distributed import Client, LocalCluster, as_completed

    own = client is None
    cluster = None
    try:
        if own and scheduler is None:
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                   host="127.0.0.1", dashboard_address=None)  # fmt: skip
        if own:
            client = Client(scheduler or cluster)
        futures = {client.submit(process_recording, i, o, settings, pure=False): i for i, o in jobs}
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
        if own and client is not None:
            client.close()
        if cluster is not None:
            cluster.close()


def batch_table(report: dict[str, Any]) -> Table:
    """The batch report as a rich table."""
    table = Table(title=f"batch ({report['wall_s']:.1f} s wall)")
    for column in ("recording", "status", "frames", "seconds", "error"):
        table.add_column(column, justify="right" if column in ("frames", "seconds") else "left")
    colours = {"ok": "green", "skipped": "cyan", "failed": "red", "unfinished": "yellow"}
    for row in report["recordings"]:
        status = f"[{colours[row['status']]}]{row['status']}[/]"
        table.add_row(escape(row["input"]), status, str(row["frames"]), f"{row['seconds']:.2f}",
                      escape(row["error"] or ""))  # fmt: skip
    return table
