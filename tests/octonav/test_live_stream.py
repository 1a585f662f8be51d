"""Live, end to end on 127.0.0.1: replayed VLP-16 packets → scans → plans and commands."""

from __future__ import annotations

import socket
import time
from pathlib import Path

import pytest

from octonav.runs.live import Endpoint, LiveOptions, LiveRun, PortInUseError
from octonav.runs.live.outputs import COMMANDS, SUMMARY
from tests.octonav.test_live_support import (
    LOCALHOST,
    REAL_BAG,
    LiveThread,
    Sender,
    check_accounting,
    packets_of,
    read_outputs,
    streaming,
)  # fmt: skip

SCAN_S = 0.1  # a VLP-16 revolution at 10 Hz


@pytest.fixture(scope="module")
def real_bag(shared_data: Path) -> str:
    """The real dual-return VLP-16 recording (4 revolutions of VelodyneScan packets)."""
    return str(shared_data / REAL_BAG)


@pytest.fixture(scope="module")
def simulated(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A simulated recording: experiment 1 walked with a VLP-16, raw packets in a ROS 2 bag."""
    from octonav.config import load_robot
    from octonav.sim.recording import record_walk
    from octonav.sim.scenario import load_scenario

    scenario = load_scenario("experiment1").model_copy(update={"max_cycles": 2})
    out = tmp_path_factory.mktemp("sim") / "experiment1"
    # One scan per plan cycle (the gaps between them stop the robot)
    record_walk(scenario, load_robot(), out, mode="vlp16", sensors=("vlp16",), rate_hz=1 / 3.75)
    return out


def one_revolution(path: Path) -> list[tuple[float, bytes]]:
    """The first revolution of a simulated recording (75 single-return packets)."""
    packets = packets_of(str(path))
    assert len(packets) % 75 == 0
    return packets[:75]


def test_real_recording_looped(real_bag: str, tmp_path: Path) -> None:
    """The real VLP-16 stream for a few seconds: every scan processed or skipped, whole files.

    Without odometry: this is the stream's accounting and latency; the KISS-ICP worker's share of
    a 2-core machine is measured by `benchmarks/live.py --odometry lidar` (docs/LIVE.md).
    """
    timed = SlowPipeline(0.0)  # the real pipeline, each process() call timed
    stream = streaming(tmp_path, lambda: packets_of(real_bag), duration_s=3.0, odometry="none",
                       pipeline=timed)  # fmt: skip
    with stream as (live, sender):
        summary = live.finish()
        sent = sender.stop()
    outputs = read_outputs(tmp_path)
    check_accounting(summary, outputs)
    revolutions = sent.packets / 151
    assert summary.scans_assembled >= revolutions - 2 and summary.scans_assembled >= 20
    assert summary.scans_processed >= 0.9 * summary.scans_assembled
    assert summary.plans >= 1 and summary.malformed_datagrams == 0
    assert summary.watchdog_stops == 0
    first = outputs["obstacles.jsonl"][0]
    # A bench recording without floor in view (tests/perception/test_real_data.py): no_ground,
    # its clutter measured from the mount's floor.
    assert first["status"] == "no_ground" and len(first["obstacles"]) > 10
    # No queue: a scan waits at most for the one in hand, then its own processing (measured
    # here: an absolute figure is the benchmark's, docs/PERFORMANCE.md).
    assert outputs[SUMMARY]["latency_ms"]["p99"] < 2 * max(timed.seconds) * 1e3 + 10.0


def test_simulated_recording_at_its_pace(simulated: Path, tmp_path: Path) -> None:
    """A simulated recording (one scan per plan cycle): each scan planned, gaps stop the robot."""
    packets = packets_of(str(simulated))
    scans = len(packets) // 75
    span = (packets[-1][0] - packets[0][0]) / 4.0
    # Without odometry: with lidar the first scan waits for its registration (no plan before
    # the worker's first answer, tests/octonav/test_live_loop.py), and this is about pacing.
    with streaming(tmp_path, lambda: packets, rate=4.0, loop=False, duration_s=span + 1.0,
                   odometry="none") as (live, _):  # fmt: skip
        summary = live.finish()
    outputs = read_outputs(tmp_path)
    check_accounting(summary, outputs)
    assert summary.scans_assembled == scans and summary.scans_processed == scans
    assert summary.plans == scans  # each fresh scan after a stop is planned at once
    walks = [c for c in outputs[COMMANDS] if c["command"] == "walk"]
    # A plan cycle walks, or stands while its route search goes on (spread over cycles so
    # that no decision waits for a whole search, docs/PLANNER-NOTES.md).
    searching = [p for p in outputs["plan.jsonl"] if "searching for a route" in p["reason"]]
    assert len(walks) + len(searching) == scans and len(searching) <= 1
    assert all(w["distance_m"] > 0 for w in walks)
    assert summary.watchdog_stops == scans  # the gaps between scans, and the end
    assert all(len(o["obstacles"]) >= 3 for o in outputs["obstacles.jsonl"])


def test_watchdog_stops_and_resumes(simulated: Path, tmp_path: Path) -> None:
    """Sender stops → a stop command within the watchdog time; sender back → walking resumes."""
    revolution = one_revolution(simulated)
    watchdog = 0.3
    live = LiveThread(tmp_path, watchdog_s=watchdog, duration_s=None).start()
    sender = Sender(live.endpoint, lambda: revolution)
    time.sleep(1.5)
    sender.stop()
    stopped_at = sender.stopped_at
    assert stopped_at is not None
    time.sleep(watchdog + 0.5)
    sender = Sender(live.endpoint, lambda: revolution)
    time.sleep(1.0)
    sender.stop()
    summary = live.stop()
    outputs = read_outputs(tmp_path)
    check_accounting(summary, outputs)
    commands = outputs[COMMANDS]
    kinds = [(c["command"], c["source"]) for c in commands]
    stop = kinds.index(("stop", "watchdog"))
    assert ("walk", "planner") in kinds[:stop]
    assert kinds[stop + 1] == ("resume", "watchdog")
    assert kinds[stop + 2] == ("walk", "planner")  # a fresh plan on the first fresh scan
    assert summary.watchdog_stops == 1
    # The stop follows the sender's last packet within the watchdog time (+ polling slack).
    stop_wall = commands[stop]["time"]
    sent_wall = time.time() - (time.monotonic() - stopped_at)
    assert stop_wall - sent_wall <= watchdog + 0.1
    assert stop_wall >= commands[stop - 1]["time"]
    assert commands[stop + 1]["time"] - stop_wall >= 0.4


def test_malformed_and_truncated_datagrams(real_bag: str, tmp_path: Path) -> None:
    """Short, long, flagless and garbage datagrams are counted; the stream carries on."""
    good = packets_of(real_bag)[0][1]
    bad = [good[:600], good[:1205], good + b"\x00" * 10, b"\x00" * 1206, b"hello", b"",
           good[:100] + b"\x00\x00" + good[102:]]  # fmt: skip
    with streaming(tmp_path, lambda: packets_of(real_bag), duration_s=2.5) as (live, _):
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
            for _ in range(5):
                for datagram in bad:
                    sock.sendto(datagram, (LOCALHOST, live.endpoint.port))
                time.sleep(0.2)
        summary = live.finish()
    outputs = read_outputs(tmp_path)
    check_accounting(summary, outputs)
    assert summary.malformed_datagrams == 5 * len(bad)
    assert outputs[SUMMARY]["malformed_datagrams"] == 5 * len(bad)
    assert summary.scans_processed >= 15 and summary.watchdog_stops == 0


class SlowPipeline:
    """The real pipeline plus a fixed delay per scan: processing slower than 3× the rate."""

    def __init__(self, delay_s: float) -> None:
        from octonav.runs.live.runner import build_pipeline

        # No odometry worker: this stand-in is about newest-wins skipping, not the pose.
        self.inner = build_pipeline(
            LiveOptions(endpoint=Endpoint(LOCALHOST, 0), target=(8.0, 0.0), out=Path("."),
                        odometry="none")
        )  # fmt: skip
        self.delay_s = delay_s
        self.seconds: list[float] = []  # each process() call, delay included

    @property
    def next_plan(self) -> float | None:
        return self.inner.next_plan

    @next_plan.setter
    def next_plan(self, value: float | None) -> None:
        self.inner.next_plan = value

    def process(self, frame: object) -> object:
        began = time.perf_counter()
        time.sleep(self.delay_s)
        result = self.inner.process(frame)
        self.seconds.append(time.perf_counter() - began)
        return result


def test_three_times_real_rate_skips_newest_wins(real_bag: str, tmp_path: Path) -> None:
    """At 3× the rate with processing slower than a scan: skipped counted, latency bounded."""
    delay = 0.05  # + perception: more than the 33 ms between scans at 3×
    slow = SlowPipeline(delay)
    with streaming(tmp_path, lambda: packets_of(real_bag), rate=3.0, duration_s=3.0,
                   pipeline=slow) as (live, _):  # fmt: skip
        summary = live.finish()
    outputs = read_outputs(tmp_path)
    check_accounting(summary, outputs)
    assert summary.scans_skipped >= 0.2 * summary.scans_assembled
    assert summary.scans_assembled >= 60
    # Newest wins: a scan waits at most for the one being processed, then is processed itself,
    # so its latency stays under two processing times (measured here, not assumed); a queue of
    # k scans would take k + 1 of them.
    longest_ms = max(slow.seconds) * 1e3
    assert outputs[SUMMARY]["latency_ms"]["p99"] < 2 * longest_ms + 10.0


def test_three_times_real_rate_full_pipeline(real_bag: str, tmp_path: Path) -> None:
    """At 3× the rate with the real pipeline: accounting holds and latency stays bounded.

    The receiver runs in its own process: a receiving thread shares the pipeline's GIL and at 3×
    falls behind (README, Live: 1.2 s at 3×), which is what `--receiver process` is for.
    """
    with streaming(tmp_path, lambda: packets_of(real_bag), rate=3.0, duration_s=2.5,
                   receiver="process") as (live, _):  # fmt: skip
        summary = live.finish()
    outputs = read_outputs(tmp_path)
    check_accounting(summary, outputs)
    assert summary.scans_assembled >= 50 and summary.watchdog_stops == 0
    assert outputs[SUMMARY]["latency_ms"]["p95"] < 3 * SCAN_S * 1e3


def test_port_in_use_is_a_clear_error(tmp_path: Path) -> None:
    """Binding a port another socket holds raises PortInUseError naming it; nothing written."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as busy:
        busy.bind((LOCALHOST, 0))
        port = busy.getsockname()[1]
        options = LiveOptions(endpoint=Endpoint(LOCALHOST, port), target=(1.0, 0.0),
                              out=tmp_path / "out", duration_s=0.5, status=False)  # fmt: skip
        with pytest.raises(PortInUseError, match=rf"udp://127.0.0.1:{port}: port {port} is "
                           "already in use"):  # fmt: skip
            LiveRun(options).run()
    assert not (tmp_path / "out").exists()


def test_loopback_walk_poses_from_lidar_odometry(tmp_path: Path) -> None:
    """A simulated hall walk's packets replayed into live: KISS-ICP in the worker places the
    robot where the simulator walked it; live.json says where it is and how far it has to go."""
    import json

    from octonav.config import load_robot
    from octonav.sim.recording import record_walk
    from octonav.sim.scenario import load_scenario

    scenario = load_scenario("hall").model_copy(update={"max_cycles": 1})
    bag = tmp_path / "hall"
    record_walk(scenario, load_robot(), bag, mode="vlp16", sensors=("vlp16",), pose=False)
    truth = json.loads((tmp_path / "hall.truth.json").read_text())["frames"]
    packets = packets_of(str(bag))
    span = (packets[-1][0] - packets[0][0]) / 0.5
    out = tmp_path / "live"
    # The replayed robot walks the recording's plan, not live's commands: no dead reckoning.
    with streaming(out, lambda: packets, rate=0.5, loop=False, duration_s=span + 2.0,
                   target=(11.0, 0.0), watchdog_s=1.0,
                   dead_reckoning=False) as (live, _):  # fmt: skip
        summary = live.finish(timeout=120.0)
    live_json = read_outputs(out)[SUMMARY]
    odometry = live_json["odometry"]
    assert odometry["source"] == "lidar" and odometry["failures"] == 0
    assert odometry["scans_registered"] >= 0.5 * summary.scans_processed >= 10
    walked = truth[-1]["pose"]["x"] - truth[0]["pose"]["x"]
    assert walked > 0.7
    # The last pose is one registration behind the last scan at most (0.02 m per scan here).
    assert abs(live_json["pose"]["x"] - walked) < 0.08 and abs(live_json["pose"]["y"]) < 0.05
    assert live_json["pose"]["source"] == "lidar"
    assert live_json["distance_to_target_m"] == pytest.approx(11.0 - live_json["pose"]["x"],
                                                              abs=0.05)  # fmt: skip
    assert live_json["status"] in ("walking", "stopped")
