"""The live run's outputs: JSON lines under temporary names, renamed whole when the run ends."""

from __future__ import annotations

import contextlib
import json
from pathlib import Path
from types import TracebackType
from typing import IO, Any

from octonav.sinks.atomic import atomic_path, atomic_write_text

OBSTACLES = "obstacles.jsonl"
PLAN = "plan.jsonl"
COMMANDS = "commands.jsonl"
SUMMARY = "live.json"


class JsonLines:
    """One JSON-lines file: each record written and flushed as a whole line."""

    def __init__(self, handle: IO[str]) -> None:
        self.handle = handle
        self.count = 0

    def write(self, record: dict[str, Any]) -> None:
        """Append one record."""
        self.handle.write(json.dumps(record, allow_nan=False) + "\n")
        self.handle.flush()
        self.count += 1


class LiveOutputs:
    """`DIR/obstacles.jsonl`, `plan.jsonl`, `commands.jsonl`; they appear only once complete."""

    def __init__(self, folder: Path | str) -> None:
        self.folder = Path(folder)
        self._stack = contextlib.ExitStack()
        self.obstacles: JsonLines
        self.plan: JsonLines
        self.commands: JsonLines

    def __enter__(self) -> LiveOutputs:
        self.folder.mkdir(parents=True, exist_ok=True)
        with contextlib.ExitStack() as stack:
            files = [
                JsonLines(stack.enter_context(open(stack.enter_context(atomic_path(path)), "w")))
                for path in (self.folder / OBSTACLES, self.folder / PLAN, self.folder / COMMANDS)
            ]
            self._stack = stack.pop_all()
        self.obstacles, self.plan, self.commands = files
        return self

    def __exit__(
        self, kind: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self._stack.__exit__(kind, exc, tb)

    def write_summary(self, summary: dict[str, Any]) -> Path:
        """`DIR/live.json`, written atomically."""
        path = self.folder / SUMMARY
        atomic_write_text(path, json.dumps(summary, indent=1) + "\n")
        return path
