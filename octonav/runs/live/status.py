"""The one-line rich status of a live run, and latency percentiles."""

from __future__ import annotations

import collections
from types import TracebackType
from typing import Any

import numpy as np
from rich.console import Console
from rich.live import Live
from rich.text import Text

RATE_WINDOW_S = 2.0


def percentiles(values_ms: list[float]) -> dict[str, float | None]:
    """p50, p95, p99 in ms (None when there is no sample), rounded to 0.01 ms."""
    if not values_ms:
        return {"p50": None, "p95": None, "p99": None}
    p50, p95, p99 = np.percentile(np.asarray(values_ms, dtype=np.float64), [50, 95, 99])
    return {"p50": round(float(p50), 2), "p95": round(float(p95), 2), "p99": round(float(p99), 2)}


class ScanRate:
    """Scans per second over the last couple of seconds."""

    def __init__(self, window_s: float = RATE_WINDOW_S) -> None:
        self.window_s = window_s
        self.times: collections.deque[float] = collections.deque()

    def tick(self, now: float) -> None:
        """Count one scan at `now` (monotonic s)."""
        self.times.append(now)
        self.trim(now)

    def trim(self, now: float) -> None:
        """Forget scans older than the window."""
        while self.times and self.times[0] < now - self.window_s:
            self.times.popleft()

    def rate(self, now: float) -> float:
        """Scans per second."""
        self.trim(now)
        return len(self.times) / self.window_s


class StatusLine:
    """A single status line on stderr, refreshed a few times a second (off when not wanted)."""

    def __init__(self, console: Console | None = None, *, enabled: bool = True) -> None:
        self.console = console or Console(stderr=True)
        self.enabled = enabled
        self._live: Live | None = None

    def __enter__(self) -> StatusLine:
        if self.enabled:
            self._live = Live(
                Text("live: waiting for packets…"), console=self.console,
                refresh_per_second=4, transient=False,
            )  # fmt: skip
            self._live.__enter__()
        return self

    def __exit__(
        self, kind: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        if self._live is not None:
            self._live.__exit__(kind, exc, tb)
            self._live = None

    def update(self, **values: Any) -> None:
        """Show the run's state: url, state, rate, latency_ms, obstacles and the counters."""
        if self._live is not None:
            self._live.update(render(**values))


def render(
    *, url: str, state: str, rate: float, latency_ms: float | None, obstacles: int,
    processed: int, skipped: int, malformed: int, stops: int,
) -> Text:  # fmt: skip
    """The status line."""
    colour = {"walking": "green", "stopped": "red", "waiting": "yellow"}.get(state, "cyan")
    latency = "—" if latency_ms is None else f"{latency_ms:.1f} ms"
    line = Text(no_wrap=True, overflow="ellipsis")
    line.append(f"{state:<8}", style=f"bold {colour}")
    line.append(
        f" {rate:4.1f} scans/s · {latency} · {obstacles} obst · ok {processed} skip {skipped} "
        f"bad {malformed} stops {stops} · {url}"
    )
    return line
