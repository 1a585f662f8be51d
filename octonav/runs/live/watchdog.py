"""The watchdog: no complete scan for longer than `timeout_s` → stop; resume on fresh data."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class WatchdogEvent:
    """A transition: `stop` (scans ceased) or `resume` (a fresh scan after a stop)."""

    command: str  # "stop" | "resume"
    at: float  # monotonic seconds of the transition
    silence_s: float  # seconds without a complete scan (stop) or the outage's length (resume)


class Watchdog:
    """Tracks the newest complete scan; `check` and `fresh_scan` give the transitions.

    It is armed by the first scan: before any data the robot has not been told to walk.
    """

    def __init__(self, timeout_s: float) -> None:
        if not timeout_s > 0:
            raise ValueError(f"watchdog timeout must be > 0 s, got {timeout_s}")
        self.timeout_s = timeout_s
        self.last_scan: float | None = None
        self.stopped_at: float | None = None
        self.stops = 0

    @property
    def stopped(self) -> bool:
        """True between a stop and the next fresh scan."""
        return self.stopped_at is not None

    def deadline(self) -> float | None:
        """When the watchdog fires next if no scan arrives (None: stopped, or no scan yet)."""
        if self.stopped or self.last_scan is None:
            return None
        return self.last_scan + self.timeout_s

    def check(self, now: float) -> WatchdogEvent | None:
        """A `stop` event if the deadline has passed (once per outage)."""
        deadline = self.deadline()
        if deadline is None or now <= deadline:
            return None
        if self.last_scan is None:  # deadline() is None until a scan arrives
            return None
        self.stopped_at = now
        self.stops += 1
        return WatchdogEvent("stop", now, now - self.last_scan)

    def saw_scan(self, completed: float | None) -> None:
        """Note the completion time of the newest scan the receiver assembled."""
        if completed is not None and (self.last_scan is None or completed > self.last_scan):
            self.last_scan = completed

    def is_fresh(self, first_packet: float) -> bool:
        """True unless stopped and the scan began before the stop (stale data)."""
        return self.stopped_at is None or first_packet > self.stopped_at

    def fresh_scan(self, completed: float) -> WatchdogEvent | None:
        """Record a fresh scan taken for processing; a `resume` event if it ends a stop."""
        self.saw_scan(completed)
        if self.stopped_at is None:
            return None
        event = WatchdogEvent("resume", completed, completed - self.stopped_at)
        self.stopped_at = None
        return event
