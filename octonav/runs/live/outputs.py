"""The live run's outputs: JSON lines appended and flushed under their final names as they go.

A robot run can end by SIGKILL or a power cut: whatever was written up to then must be on
disk and readable, so the lines are never held under temporary names. Each line is written
whole with one `write` and flushed; a reader sees every complete line (a torn last line is
the most a kill can leave, and `read_jsonl` skips it). `live.json` is rewritten atomically
every few seconds while the run goes, and once more at its end.
"""

from __future__ import annotations

import contextlib
import json
import os
import time
from collections.abc import Iterator
from pathlib import Path
from types import TracebackType
from typing import IO, Any

from octonav.sinks.atomic import atomic_write_text
from octonav.sinks.strict_json import dumps

OBSTACLES = "obstacles.jsonl"
PLAN = "plan.jsonl"
COMMANDS = "commands.jsonl"
SUMMARY = "live.json"
SUMMARY_EVERY_S = 2.0  # live.json is refreshed this often while the run goes


class JsonLines:
    """One JSON-lines file: each record written and flushed as one whole line."""

    def __init__(self, handle: IO[str]) -> None:
        self.handle = handle
        self.count = 0

    def write(self, record: dict[str, Any]) -> None:
        """Append one record (strict JSON: non-finite numbers become null with a reason)."""
        self.handle.write(dumps(record) + "\n")
        self.handle.flush()
        self.count += 1


def read_jsonl(path: Path | str) -> Iterator[dict[str, Any]]:
    """The complete lines of a JSON-lines file; a torn last line (a killed writer) is skipped."""
    with open(path) as handle:
        for line in handle:
            if not line.endswith("\n"):
                return
            yield json.loads(line)


class LiveOutputs:
    """`DIR/obstacles.jsonl`, `plan.jsonl`, `commands.jsonl`, `live.json`, written as they go."""

    def __init__(self, folder: Path | str, *, summary_every_s: float = SUMMARY_EVERY_S) -> None:
        self.folder = Path(folder)
        self.summary_every_s = summary_every_s
        self._stack = contextlib.ExitStack()
        self._last_summary = float("-inf")
        self.obstacles: JsonLines
        self.plan: JsonLines
        self.commands: JsonLines

    def __enter__(self) -> LiveOutputs:
        if self.folder.exists() and not self.folder.is_dir():
            raise NotADirectoryError(f"{self.folder}: --out must be a folder, not a file")
        self.folder.mkdir(parents=True, exist_ok=True)
        with contextlib.ExitStack() as stack:
            files = [JsonLines(stack.enter_context(open(self.folder / name, "w")))
                     for name in (OBSTACLES, PLAN, COMMANDS)]  # fmt: skip
            self._stack = stack.pop_all()
        self.obstacles, self.plan, self.commands = files
        return self

    def __exit__(
        self, kind: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        for lines in (self.obstacles, self.plan, self.commands):
            with contextlib.suppress(OSError, ValueError):
                lines.handle.flush()
                os.fsync(lines.handle.fileno())  # what was written survives a power cut too
        self._stack.__exit__(kind, exc, tb)

    def write_summary(self, summary: dict[str, Any]) -> Path:
        """`DIR/live.json`, written atomically (never half a file)."""
        path = self.folder / SUMMARY
        atomic_write_text(path, dumps(summary, indent=1) + "\n")
        self._last_summary = time.monotonic()
        return path

    def refresh_summary(self, summary: dict[str, Any], now: float) -> bool:
        """Rewrite `live.json` when the last write is `summary_every_s` old; True if written."""
        if now - self._last_summary < self.summary_every_s:
            return False
        self.write_summary(summary)
        return True
