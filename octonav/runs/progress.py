"""Progress on stderr: a rich bar per run, and the console every run reports on."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from rich.console import Console

err = Console(stderr=True)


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
