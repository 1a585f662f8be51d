"""Helpers for the live and replay tests: packets, a live run in a thread, a paced sender."""

from __future__ import annotations

import functools
import json
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from octonav.runs.live import Endpoint, LiveOptions, LiveRun, LiveSummary
from octonav.runs.live.outputs import COMMANDS, OBSTACLES, PLAN, SUMMARY
from octonav.runs.replay import ReplayStats, recording_packets, replay

LOCALHOST = "127.0.0.1"
REAL_BAG = "velodyne_vlp16_rosbag2/1673400471837873222"
LIVE_KEYS = {"scans_processed", "scans_skipped", "malformed_datagrams", "watchdog_stops",
             "latency_ms", "plans", "perception_stops", "commands", "state", "stopped_by",
             "error", "pose", "distance_to_target_m", "status", "odometry",
             "scheduling", "collector"}  # fmt: skip
Packets = list[tuple[float, bytes]]


@functools.cache
def packets_of(path: str) -> Packets:
    """All Velodyne packets of a recording, read once per test session."""
    return list(recording_packets(path))


class LiveThread:
    """A `LiveRun` on 127.0.0.1 (a free port) in a background thread."""

    def __init__(self, out: Path, *, pipeline: Any = None, **options: Any) -> None:
        options.setdefault("target", (8.0, 0.0))
        options.setdefault("status", False)
        # In-process tests receive in a thread (no child's start-up per test, assemblers can be
        # patched); the process receiver, live's default, has tests of its own and the CLI's.
        options.setdefault("receiver", "thread")
        # The tests' stand-in sensors send from this process: a real-time live loop beside them
        # starves them (sending 15 of 30 revolutions in 3 s, loaded). A real sensor is another
        # device; the CLI tests run live's default (`auto`), test_live_scheduling the levels.
        options.setdefault("priority", "normal")
        self.run = LiveRun(
            LiveOptions(endpoint=Endpoint(LOCALHOST, 0), out=out, **options), pipeline=pipeline
        )
        self.out = out
        self.error: BaseException | None = None
        self.thread = threading.Thread(target=self._main, daemon=True)

    def _main(self) -> None:
        try:
            self.run.run()
        except BaseException as exc:
            self.error = exc
            self.run.ready.set()

    @property
    def endpoint(self) -> Endpoint:
        """Where to send packets."""
        assert self.run.port is not None
        return Endpoint(LOCALHOST, self.run.port)

    def start(self) -> LiveThread:
        """Start and wait until the socket is bound."""
        self.thread.start()
        assert self.run.ready.wait(30.0), "live run did not start"
        if self.error is not None:
            raise self.error
        return self

    def finish(self, timeout: float = 30.0) -> LiveSummary:
        """Wait for the run to end (its duration) and return the summary."""
        self.thread.join(timeout)
        assert not self.thread.is_alive(), "live run did not end"
        if self.error is not None:
            raise self.error
        return self.run.summary

    def stop(self) -> LiveSummary:
        """End the run now."""
        self.run.request_stop("test")
        return self.finish()


class Sender:
    """`replay` in a background thread; `stop()` ends it."""

    def __init__(
        self, endpoint: Endpoint, packets: Callable[[], Packets], *, rate: float = 1.0,
        loop: bool = True,
    ) -> None:  # fmt: skip
        self.stop_event = threading.Event()
        self.stats: ReplayStats | None = None
        self.stopped_at: float | None = None

        def main() -> None:
            self.stats = replay("test", endpoint, rate=rate, loop=loop, stop=self.stop_event,
                                packets=packets)  # fmt: skip

        self.thread = threading.Thread(target=main, daemon=True)
        self.thread.start()

    def stop(self) -> ReplayStats:
        """Stop sending; returns what was sent."""
        import time

        self.stop_event.set()
        self.thread.join(10.0)
        self.stopped_at = time.monotonic()
        assert self.stats is not None
        return self.stats


@contextmanager
def streaming(
    out: Path, packets: Callable[[], Packets], *, rate: float = 1.0, loop: bool = True,
    pipeline: Any = None, **options: Any,
) -> Iterator[tuple[LiveThread, Sender]]:  # fmt: skip
    """A live run with a sender already streaming into it."""
    live = LiveThread(out, pipeline=pipeline, **options).start()
    sender = Sender(live.endpoint, packets, rate=rate, loop=loop)
    try:
        yield live, sender
    finally:
        sender.stop()
        if live.thread.is_alive():
            live.stop()


def read_outputs(out: Path) -> dict[str, Any]:
    """Every output of a run, parsed; fails on any line that is not whole JSON."""
    lines = {
        name: [json.loads(line) for line in (out / name).read_text().splitlines()]
        for name in (OBSTACLES, PLAN, COMMANDS)
    }
    assert not list(out.glob(".*.part")), "temporary files left behind"
    return {**lines, SUMMARY: json.loads((out / SUMMARY).read_text())}


def check_accounting(summary: LiveSummary, outputs: dict[str, Any]) -> None:
    """Every assembled scan processed or counted skipped; live.json agrees with the files."""
    live = outputs[SUMMARY]
    assert set(live) == LIVE_KEYS
    assert set(live["latency_ms"]) == {"p50", "p95", "p99"}
    collector = live["collector"]  # start-up's objects frozen for the run, pauses counted
    assert collector["frozen_objects"] > 1000 and len(collector["collections"]) == 3
    assert summary.scans_processed + summary.scans_skipped == summary.scans_assembled
    assert live["scans_processed"] == summary.scans_processed == len(outputs[OBSTACLES])
    assert live["scans_skipped"] == summary.scans_skipped
    assert live["plans"] == summary.plans == len(outputs[PLAN])
    assert live["watchdog_stops"] == sum(
        c["command"] == "stop" and c["source"] == "watchdog" for c in outputs[COMMANDS]
    )
    assert live["perception_stops"] == sum(p["status"] == "stopped" for p in outputs[PLAN])
    assert live["commands"] == len(outputs[COMMANDS]) and live["error"] is None
    assert all(c["command"] == "stop" for c, p in zip(
        (c for c in outputs[COMMANDS] if c["source"] in ("planner", "perception")),
        outputs[PLAN], strict=False) if p["status"] == "stopped")  # fmt: skip
    assert outputs[COMMANDS][-1]["source"] == "shutdown"
