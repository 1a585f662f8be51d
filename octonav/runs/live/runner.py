"""The live loop: socket → scans → the shared `Pipeline` → outputs, with watchdog and status."""

from __future__ import annotations

import logging
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np
from rich.console import Console

from octonav.runs.live.collector import CollectorPauses, frozen_collector
from octonav.runs.live.endpoint import Endpoint, bound_port, bound_socket
from octonav.runs.live.errors import LiveError
from octonav.runs.live.handoff import LatestSlot
from octonav.runs.live.motion_commands import command_record, log_command, plan_command
from octonav.runs.live.ouster_assembler import make_assembler
from octonav.runs.live.outputs import LiveOutputs
from octonav.runs.live.receiver import IDLE_FLUSH_S, Receiver, Scan, ScanAssembler
from octonav.runs.live.scheduling import live_priority
from octonav.runs.live.signals import stop_on_signals
from octonav.runs.live.status import ScanRate, StatusLine, percentiles
from octonav.runs.live.watchdog import Watchdog
from octonav.runs.safety import STOPPED
from octonav.sources import Frame

log = logging.getLogger("octonav.runs.live")

POLL_S = 0.02  # longest wait for a scan before the watchdog and the status are looked at
DEFAULT_WATCHDOG_S = 0.3  # three VLP-16 revolutions at 10 Hz


class FrameProcessor(Protocol):
    """What the live loop needs of `octonav.runs.processing.Pipeline`."""

    next_plan: float | None

    def process(self, frame: Frame) -> Any:
        """Perceive, plan and walk one frame."""


@dataclass(frozen=True)
class LiveOptions:
    """A live run's set-up (the CLI's options)."""

    endpoint: Endpoint
    target: tuple[float, float]
    out: Path
    duration_s: float | None = None
    watchdog_s: float = DEFAULT_WATCHDOG_S
    robot: str = "octopus3"
    perception: str = "vlp16"
    frame: str = "odom"
    calibration: Path | None = None
    status: bool = True
    sensor_model: str | None = None  # Velodyne model; None: from the packets' factory bytes
    ouster_meta: Path | None = None  # set: the stream is an Ouster's, described by this JSON
    returns: str = "first"  # Ouster: first or both returns
    odometry: str = "lidar"  # lidar (KISS-ICP) | none: a live stream carries no /tf
    foxglove: str | None = None  # [HOST:]PORT: serve the view to the Foxglove app
    # process | thread: where datagrams are read and assembled. A process by default: a
    # receiving thread needs the pipeline's GIL for each of 1,500 datagrams/s and falls behind
    # while it computes (benchmarks/live.py: p99 65 vs 34 ms on the real stream, loaded).
    receiver: str = "process"
    # auto | realtime | high | normal: the receiver and the plan ahead of other processes
    # (scheduling.py); auto takes real-time where permitted.
    priority: str = "auto"
    # The robot walks live's commands: a lagging pose is brought up to now by them. False for
    # a replayed recording (its robot walked its own plan).
    dead_reckoning: bool = True


@dataclass
class LiveSummary:
    """Counters and latencies of a run; `live_json()` is the `live.json` content."""

    scans_processed: int = 0
    scans_skipped: int = 0
    malformed_datagrams: int = 0
    watchdog_stops: int = 0
    plans: int = 0
    latencies_ms: list[float] = field(default_factory=list)  # last packet → plan decided
    # The kernel's arrival of each scan's last packet → the receiver thread reading it.
    receive_lags_ms: list[float] = field(default_factory=list)
    joint_latencies_ms: list[float] = field(default_factory=list)  # ... → gait and joints done
    scans_assembled: int = 0
    datagrams: int = 0
    partial_scans_dropped: int = 0
    commands: int = 0
    seconds: float = 0.0
    stopped_by: str = ""
    perception_stops: int = 0  # plan cycles stopped because perception was not ok
    error: str | None = None  # why the run failed (live.json says it; the exit code is 2)
    state: str = "running"
    pose: dict[str, float] | None = None  # odom ← base_link of the last scan
    distance_to_target_m: float | None = None
    status: str = "waiting"  # walking | reached | stopped | blocked (waiting before a plan)
    odometry: dict[str, Any] = field(default_factory=dict)  # source, scans registered, failures
    scheduling: dict[str, Any] = field(default_factory=dict)  # the priority the run obtained
    collector: CollectorPauses | None = None  # the garbage collector's pauses during the loop

    def live_json(self) -> dict[str, Any]:
        """The `live.json` fields."""
        return {
            "scans_processed": self.scans_processed, "scans_skipped": self.scans_skipped,
            "malformed_datagrams": self.malformed_datagrams,
            "watchdog_stops": self.watchdog_stops, "latency_ms": percentiles(self.latencies_ms),
            "plans": self.plans, "perception_stops": self.perception_stops,
            "commands": self.commands, "state": self.state, "stopped_by": self.stopped_by or None,
            "error": self.error, "pose": self.pose,
            "distance_to_target_m": self.distance_to_target_m, "status": self.status,
            "odometry": self.odometry, "scheduling": self.scheduling,
            "collector": None if self.collector is None else self.collector.report(),
        }  # fmt: skip


def _describe(exc: BaseException) -> str:
    """An exception in the user's words: its message, its type only when it has none."""
    text = str(exc)
    if isinstance(exc, KeyboardInterrupt):
        return "interrupted"
    return text if isinstance(exc, LiveError) and text else f"{type(exc).__name__}: {text}"


def build_pipeline(options: LiveOptions) -> Any:
    """The same `Pipeline` that `octonav plan` uses, for the robot and sensor of `options`."""
    from octonav.config import load_robot, load_sensor
    from octonav.runs.odometry import LIDAR, NONE, Odometry, OdometryError
    from octonav.runs.processing import Pipeline

    robot = load_robot(options.robot)
    mode = LIDAR if options.odometry == "auto" else options.odometry
    if mode not in (LIDAR, NONE):
        raise OdometryError(
            f"live: --odometry {options.odometry!r}: a live stream carries no /tf (lidar, none)"
        )
    # A live run has no end of recording: it plans until stopped, not for max_cycles cycles.
    # The obstacle map is on whenever there is a pose.
    pipeline = Pipeline(robot, load_sensor(options.perception), options.target, options.frame,
                        max_cycles=10**9, memory=mode != NONE,
                        odometry=Odometry(mode, background=True))  # fmt: skip
    pipeline.command_clock = time.time  # scans are stamped on the host's clock: walks too
    pipeline.dead_reckoning = options.dead_reckoning
    return pipeline


class LiveRun:
    """One live run; `run()` blocks until the duration passes or `request_stop` is called."""

    def __init__(
        self, options: LiveOptions, *, pipeline: FrameProcessor | None = None,
        console: Console | None = None,
    ) -> None:  # fmt: skip
        from octonav.runs.live.ouster_assembler import OusterLive
        from octonav.sources.velodyne import VelodyneSettings

        self.options = options
        # The model from the packets (or --sensor-model); a bad calibration or Ouster metadata
        # fails here, before the socket is bound.
        self.decoder: Any = (
            OusterLive(options.ouster_meta, options.returns) if options.ouster_meta is not None
            else VelodyneSettings(model=options.sensor_model, calibration=options.calibration)
        )  # fmt: skip
        # The receiver process starts now: its interpreter and imports overlap the pipeline's
        # (a child started in `run` would leave the bound port unread for ~1.5 s).
        self._receiver_process: Any = None
        if options.receiver == "process":
            from octonav.runs.live.receiver_process import ProcessReceiver

            self._receiver_process = ProcessReceiver(self.decoder, gap_s=options.watchdog_s)
        try:
            self.pipeline = pipeline if pipeline is not None else build_pipeline(options)
        except BaseException:
            self._close_receiver()
            raise
        self.console = console or Console(stderr=True)
        self.ready = threading.Event()
        self.port: int | None = None
        self.summary = LiveSummary()
        self.state = "waiting"
        self._stop = threading.Event()
        self._stop_reason = ""
        self._obstacles = 0
        self._rate = ScanRate()
        self.view: Any = None
        if options.foxglove is not None:
            from octonav.sinks.foxglove_view import FoxgloveView

            mount = getattr(getattr(self.pipeline, "config", None), "extrinsic", None)
            self.view = FoxgloveView(options.foxglove, frame=options.frame, mount=mount)

    def request_stop(self, reason: str = "requested") -> None:
        """End the run at the next poll (safe from signal handlers and other threads)."""
        self._stop_reason = self._stop_reason or reason
        self._stop.set()

    def _close_receiver(self) -> None:
        if self._receiver_process is not None:
            self._receiver_process.close()

    def run(self) -> LiveSummary:
        """Listen, process and write until stopped; return the summary (also in live.json)."""
        try:
            return self._run()
        finally:
            self._close_receiver()  # never started (a port in use) or already ended: no orphan

    def _run(self) -> LiveSummary:
        options = self.options
        if self._receiver_process is not None:
            self._receiver_process.wait_imported()
        began = time.monotonic()
        with (
            live_priority(options.priority) as scheduling,
            bound_socket(options.endpoint, timeout_s=IDLE_FLUSH_S) as sock,
        ):
            self.summary.scheduling = scheduling
            self.port = bound_port(sock)
            slot: LatestSlot[Scan] = LatestSlot()
            receiving = threading.Event()
            receiver: Any
            if self._receiver_process is not None:  # off this GIL (receiver_process.py)
                receiver = self._receiver_process
                receiver.attach(sock, slot, receiving, scheduling["granted"])
            else:
                assembler = make_assembler(self.decoder, gap_s=options.watchdog_s)
                receiver = Receiver(sock, assembler, slot, receiving)
            with (
                LiveOutputs(options.out) as outputs,
                StatusLine(self.console, enabled=options.status) as status,
                stop_on_signals(self.request_stop),
                frozen_collector() as collector,  # before the first scan: start-up's objects
            ):  # are never traversed again by a collection (`collector.py`)
                self.summary.collector = collector
                receiver.start()
                self.ready.set()
                failure: BaseException | None = None
                try:
                    self._loop(slot, receiver, outputs, status, began)
                except BaseException as exc:  # a stop is sent and every output kept, then re-raised
                    failure = exc
                    self._stop_reason = self._stop_reason or f"error: {_describe(exc)}"
                finally:
                    receiving.set()
                    receiver.join(timeout=2.0)
                    source = "shutdown" if failure is None else "error"
                    ended = f"run ended ({self._stop_reason})"
                    self._issue(outputs, command_record("stop", source=source, reason=ended))
                    self._finish(slot, receiver.assembler, receiver, began)
                    odometry = getattr(self.pipeline, "odometry", None)
                    if odometry is not None:  # its worker process ends with the run
                        self.summary.odometry = odometry.report()
                        odometry.close()
                    if self.view is not None:
                        self.view.close()
                    if failure is not None:
                        self.summary.error, self.summary.state = _describe(failure), "failed"
                    self._refresh_final(status)
                    outputs.write_summary(self.summary.live_json())
                if failure is not None:
                    raise failure
        return self.summary

    def _loop(
        self, slot: LatestSlot[Scan], receiver: Any, outputs: LiveOutputs,
        status: StatusLine, began: float,
    ) -> None:  # fmt: skip
        options = self.options
        watchdog = Watchdog(options.watchdog_s)
        end = None if options.duration_s is None else began + options.duration_s
        while not self._stop.is_set():
            now = time.monotonic()
            if end is not None and now >= end:
                self.request_stop(f"duration {options.duration_s:g} s")
                break
            if receiver.error is not None:
                raise LiveError(f"{options.endpoint.url}: receiver failed: {receiver.error}")
            waits = [POLL_S] + [t - now for t in (watchdog.deadline(), end) if t is not None]
            scan = slot.take(timeout=max(0.0, min(waits)))
            watchdog.saw_scan(receiver.last_complete)
            if scan is not None:
                self._handle(scan, slot, watchdog, outputs)
                # Scans completed while this one was processed (a long plan cycle) count too.
                watchdog.saw_scan(receiver.last_complete)
            event = watchdog.check(time.monotonic())
            if event is not None:
                self.state = "stopped"
                self._issue(outputs, command_record(
                    "stop", source="watchdog",
                    reason=f"no complete scan for {event.silence_s:.3f} s "
                           f"(watchdog {options.watchdog_s:g} s)"))  # fmt: skip
            self.summary.watchdog_stops = watchdog.stops
            self.summary.malformed_datagrams = receiver.assembler.malformed
            self._refresh(status, slot)
            self.summary.scans_skipped = slot.skipped
            outputs.refresh_summary(self.summary.live_json(), time.monotonic())

    def _handle(
        self, scan: Scan, slot: LatestSlot[Scan], watchdog: Watchdog, outputs: LiveOutputs
    ) -> None:
        from octonav.runs.processing import Pipeline, detection_record
        from perception import PerceptionError

        if not watchdog.is_fresh(scan.first_packet):
            slot.count_skipped()  # begun before the watchdog stop: stale, never acted upon
            return
        event = watchdog.fresh_scan(scan.completed)
        if event is not None:
            self._issue(outputs, command_record(
                "resume", source="watchdog",
                reason=f"fresh scan after {event.silence_s:.3f} s stopped"))  # fmt: skip
            self.pipeline.next_plan = None  # plan on this fresh scan, not on the old schedule
        frame = Frame(
            stamp=scan.stamp, source=self.options.endpoint.url, topic="", frame_id="velodyne",
            points=scan.points, index=scan.index, meta={"packets": scan.packets},
        )  # fmt: skip
        try:
            result = self.pipeline.process(frame)
        except PerceptionError as exc:  # one unusable scan: reported and counted, not fatal
            log.warning("scan %d not processed: %s", scan.index, exc)
            slot.count_skipped()
            if self.state != "stopped":  # fail-safe: never keep walking on a scan not understood
                self.state = "stopped"
                self._issue(outputs, command_record(
                    "stop", source="perception", reason=f"scan {scan.index} not processed: {exc}"
                ))  # fmt: skip
            self.pipeline.next_plan = None  # plan on the next good scan
            return
        self._track_pose(result)
        outputs.obstacles.write(detection_record(frame, result.detection))
        self._obstacles = len(result.obstacles_map)
        line = Pipeline.plan_record(result) if result.plan is not None else None
        if self.view is not None:
            self.view.publish(result, line)
        if line is not None:
            outputs.plan.write(line)
            self.summary.plans += 1
            self.summary.perception_stops += line["status"] == STOPPED
            command = plan_command(line)
            self.state = "walking" if command["command"] == "walk" else line["status"]
            self._issue(outputs, command)
        elif self.state in ("waiting", "stopped"):
            self.state = "running"
        done = time.monotonic()
        self.summary.latencies_ms.append((result.decided_at - scan.last_packet) * 1e3)
        if scan.last_arrival is not None:
            self.summary.receive_lags_ms.append((scan.last_packet - scan.last_arrival) * 1e3)
        self.summary.joint_latencies_ms.append((done - scan.last_packet) * 1e3)
        self.summary.scans_processed += 1
        self._rate.tick(done)

    def _track_pose(self, result: Any) -> None:
        """live.json's pose, distance to the target, walking status and odometry counters."""
        from octonav.runs.processing import pose_fields

        x, y, yaw = result.pose
        predicted = round(getattr(getattr(result, "odometry", None), "predicted_m", 0.0), 4)
        self.summary.pose = {"x": round(x, 4), "y": round(y, 4), "yaw": round(yaw, 5),
                             "source": pose_fields(result)["pose_source"],
                             "predicted_m": predicted}  # fmt: skip
        tx, ty = self.options.target
        self.summary.distance_to_target_m = round(float(np.hypot(tx - x, ty - y)), 4)
        odometry = getattr(self.pipeline, "odometry", None)
        if odometry is not None:
            self.summary.odometry = odometry.report()
        if result.plan is not None:
            status = result.plan.status
            self.summary.status = (status if status in ("walking", "reached", "stopped")
                                   else "blocked")  # fmt: skip

    def _issue(self, outputs: LiveOutputs, record: dict[str, Any]) -> None:
        halt = getattr(self.pipeline, "halt", None)
        if record["command"] == "stop" and halt is not None:  # dead reckoning: it stands now
            halt(record["time"])
        outputs.commands.write(record)
        self.summary.commands += 1
        log_command(record)

    def _refresh(self, status: StatusLine, slot: LatestSlot[Scan]) -> None:
        latencies = self.summary.latencies_ms
        status.update(
            url=self.options.endpoint.url, state=self.state,
            rate=self._rate.rate(time.monotonic()), latency_ms=latencies[-1] if latencies else None,
            obstacles=self._obstacles, processed=self.summary.scans_processed,
            skipped=slot.skipped, malformed=self.summary.malformed_datagrams,
            stops=self.summary.watchdog_stops,
        )  # fmt: skip

    def _finish(
        self, slot: LatestSlot[Scan], assembler: ScanAssembler, receiver: Any, began: float
    ) -> None:
        slot.drop()  # a scan that arrived as the run ended: counted, not processed
        summary = self.summary
        summary.scans_skipped = slot.skipped
        summary.scans_assembled = assembler.scans
        summary.malformed_datagrams = assembler.malformed
        summary.partial_scans_dropped = assembler.partials_dropped
        summary.datagrams = receiver.datagrams
        summary.seconds = time.monotonic() - began
        summary.stopped_by = self._stop_reason
        summary.state = "ended"

    def _refresh_final(self, status: StatusLine) -> None:
        summary = self.summary
        status.update(
            url=self.options.endpoint.url, state="ended",
            rate=summary.scans_processed / max(summary.seconds, 1e-9),
            latency_ms=percentiles(summary.latencies_ms)["p50"], obstacles=self._obstacles,
            processed=summary.scans_processed, skipped=summary.scans_skipped,
            malformed=summary.malformed_datagrams, stops=summary.watchdog_stops,
        )  # fmt: skip


def run_live(options: LiveOptions, **kwargs: Any) -> LiveSummary:
    """Run live until the duration passes or SIGINT/SIGTERM; see `LiveRun`."""
    return LiveRun(options, **kwargs).run()
