"""Live: sensor packet → plan latency at the real rate, and a soak with latency and memory.

    python benchmarks/live.py [--quick] [--seconds S] [--odometry lidar,none] [--busy-neighbour]
                              [--receiver thread,process] [--priority auto,normal] [--soak 600]

The sender is a separate `octonav replay --loop` process (as a sensor would be), live runs
here on 127.0.0.1. Two 10 Hz streams: the real dual-return VLP-16 recording (cluttered, no
visible ground: every plan cycle is a perception stop) and a simulated single-return revolution
of experiment 1 (the robot walks: planner + tripod gait on plan cycles). Target: p99 ≤ 30 ms,
latency and memory flat.

The real stream runs once per odometry mode (`--odometry`, default `lidar,none`: KISS-ICP in
its worker process, the live default, against none), receiver (`--receiver`, default
`thread,process`; live's default is process) and priority (`--priority`, default `auto`: live's
default, real-time where permitted; `auto,normal` adds rows `..._priority_normal` run right
after each `auto` one, under the same load), all in the same run, and with `--busy-neighbour`
again while a process this benchmark starts keeps one core busy (a spinning loop; its CPU share
and the load average are recorded). Latency is from the last packet of a scan, as the receiver
read it, to the plan decided on that scan; the receiver's own lag (the kernel's arrival stamp →
read) and the latency from arrival are reported beside it. `pipeline_process_ms` is perception's
(`detect`) total per scan, `live_overhead_ms` the rest of the latency (assembly, hand-off,
odometry hand-over, the planner). Each window opens at the first scan processed.
Runs: modes × receivers × priorities × (1 + busy) + 1 + receivers, each `seconds` plus ~5–10 s
of start-up: with the defaults, `--seconds 15 --busy-neighbour` takes about 5 minutes, `--quick`
about 2.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
from rich.console import Console
from rich.table import Table

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from octonav.runs.live import Endpoint, LiveOptions, LiveRun  # noqa: E402
from octonav.runs.live.status import percentiles  # noqa: E402

RESULTS = REPO / "benchmarks" / "results"
SHARED = Path(os.environ.get("OCTONAV_SHARED_DATA", REPO.parent / "shared" / "data"))
REAL_BAG = SHARED / "velodyne_vlp16_rosbag2" / "1673400471837873222"
OCTONAV = [sys.executable, "-c", "from octonav.cli import main; main()"]
TARGET_P99_MS = 30.0
START_S = 60.0  # longest wait for the first scan (the sender's start on a loaded machine)


def rss_mb() -> float:
    """Resident memory of this process (MiB)."""
    with open("/proc/self/statm") as handle:
        pages = int(handle.read().split()[1])
    return pages * os.sysconf("SC_PAGE_SIZE") / 2**20


def simulated_stream(folder: Path) -> Path:
    """A ROS 2 bag holding one simulated VLP-16 revolution of experiment 1 (looped: 10 Hz)."""
    from octonav.config import load_robot
    from octonav.runs.replay import recording_packets
    from octonav.sim.recording import record_walk
    from octonav.sim.scenario import load_scenario
    from octonav.sinks.bagio import BagWriter

    walk = folder / "experiment1"
    record_walk(load_scenario("experiment1").model_copy(update={"max_cycles": 1}), load_robot(),
                walk, mode="vlp16", sensors=("vlp16",), duration_s=0.05)  # fmt: skip
    revolution = list(recording_packets(walk))[:75]
    out = folder / "revolution"
    with BagWriter(out, fmt="sqlite3") as bag:
        bag.velodyne_scan("/velodyne_packets", revolution[0][0], revolution, frame_id="velodyne")
    return out


def free_port() -> int:
    """A UDP port nobody holds now."""
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


class Neighbour:
    """A process spinning on one core (the busy neighbour), started and stopped by us."""

    def __init__(self) -> None:
        self.process = subprocess.Popen([sys.executable, "-c", "while True: pass"])
        self.began = time.monotonic()
        self.cpu_began = self._cpu_s()

    def _cpu_s(self) -> float:
        with open(f"/proc/{self.process.pid}/stat") as handle:
            fields = handle.read().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")

    def share(self) -> float:
        """The neighbour's CPU seconds per second since it started (1.0 = a whole core)."""
        return round((self._cpu_s() - self.cpu_began) / (time.monotonic() - self.began), 2)

    def stop(self) -> None:
        self.process.kill()
        self.process.wait(5)


def measure(
    recording: Path, target: tuple[float, float], *, seconds: float, rate: float = 1.0,
    sample_s: float | None = None, odometry: str = "lidar", busy: bool = False,
    receiver: str = "thread", priority: str = "auto",
) -> dict[str, Any]:  # fmt: skip
    """Run live for `seconds` against a replay process; optional samples every `sample_s`;
    `busy`: with a process spinning on one core meanwhile."""
    neighbour = Neighbour() if busy else None
    share = None
    try:
        record = _measure(recording, target, seconds=seconds, rate=rate, sample_s=sample_s,
                          odometry=odometry, receiver=receiver, priority=priority)  # fmt: skip
    finally:
        if neighbour is not None:
            share = neighbour.share()
            neighbour.stop()
    record["odometry_mode"] = odometry
    record["receiver"] = receiver
    record["priority"] = priority
    record["busy_neighbour_cpu"] = share  # CPU seconds per second it got (1.0: a whole core)
    return record


def _measure(
    recording: Path, target: tuple[float, float], *, seconds: float, rate: float,
    sample_s: float | None, odometry: str, receiver: str, priority: str,
) -> dict[str, Any]:  # fmt: skip
    port = free_port()
    with tempfile.TemporaryDirectory() as out:
        run = LiveRun(LiveOptions(endpoint=Endpoint("127.0.0.1", port), target=target,
                                  out=Path(out), status=False, odometry=odometry,
                                  receiver=receiver, priority=priority))  # fmt: skip
        samples: list[dict[str, float | None]] = []
        done = threading.Event()

        def timer() -> None:
            # The window opens at the first scan processed: the sender's start-up (seconds on
            # a loaded machine) is not part of it.
            began = time.monotonic()
            while run.summary.scans_processed == 0 and time.monotonic() - began < START_S:
                if done.wait(0.05):
                    return
            if not done.wait(seconds):
                run.request_stop(f"duration {seconds:g} s")

        clock = threading.Thread(target=timer, daemon=True)
        clock.start()

        def sampler() -> None:
            seen, began = 0, time.monotonic()
            while sample_s is not None and not done.wait(sample_s):
                window = run.summary.latencies_ms[seen:]
                seen += len(window)
                latency = {f"{k}_ms": v for k, v in percentiles(window).items()}
                samples.append({"t_s": round(time.monotonic() - began, 1),
                                "rss_mb": round(rss_mb(), 1), **latency})  # fmt: skip
                print(json.dumps(samples[-1]), flush=True)

        watcher = threading.Thread(target=sampler, daemon=True)
        watcher.start()
        sender = subprocess.Popen(
            [*OCTONAV, "replay", str(recording), "--to", f"udp://127.0.0.1:{port}", "--loop",
             "--rate", str(rate)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        )  # fmt: skip
        try:
            summary = run.run()
        finally:
            done.set()
            sender.terminate()
            sender.wait(10)
        watcher.join()
        clock.join()
        lines = (Path(out) / "obstacles.jsonl").read_text().splitlines()
        processing = [json.loads(line)["timing_ms"]["total"] for line in lines]
    overhead = [lat - proc for lat, proc in zip(summary.latencies_ms, processing, strict=True)]
    record = summary.live_json()
    record["pipeline_process_ms"] = percentiles(processing)
    record["live_overhead_ms"] = percentiles(overhead)
    record["load_average_1min"] = round(os.getloadavg()[0], 2)
    lags = summary.receive_lags_ms
    if lags:
        record["receiver_lag_ms"] = percentiles(lags)
    if lags and len(lags) == len(summary.latencies_ms):  # from the kernel's arrival instead
        total = [lat + lag for lat, lag in zip(summary.latencies_ms, lags, strict=True)]
        record["latency_from_arrival_ms"] = percentiles(total)
    record.update(scans_assembled=summary.scans_assembled, seconds=round(summary.seconds, 1),
                  rss_mb=round(rss_mb(), 1), samples=samples)  # fmt: skip
    return record


def drift(samples: list[dict[str, float | None]], key: str) -> float | None:
    """Last-quarter median minus first-quarter median of a sampled value (after warm-up)."""
    values = np.array([s[key] for s in samples[1:] if s.get(key) is not None], dtype=float)
    if len(values) < 4:
        return None
    quarter = len(values) // 4
    return round(float(np.median(values[-quarter:]) - np.median(values[:quarter])), 2)


def main() -> None:
    """Measure, print a table, write benchmarks/results/live.json."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="5 s per stream")
    parser.add_argument("--seconds", type=float, default=30.0, help="seconds per stream")
    parser.add_argument("--soak", type=float, default=None, help="soak seconds (e.g. 600)")
    parser.add_argument(
        "--odometry",
        default="lidar,none",
        help="live's odometry on the real stream, each in turn: lidar, none",
    )
    parser.add_argument(
        "--busy-neighbour",
        action="store_true",
        help="also run the real stream beside a process spinning on one core",
    )
    parser.add_argument(
        "--receiver", default="thread,process",
        help="where live receives on the real stream, each in turn: thread, process",
    )  # fmt: skip
    parser.add_argument(
        "--priority", default="auto",
        help="live's --priority on the real stream, each in turn: auto, realtime, high, normal "
             "(rows of priorities other than the first are suffixed _priority_NAME)",
    )  # fmt: skip
    parser.add_argument("--make-stream", type=Path, default=None, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.make_stream is not None:
        simulated_stream(args.make_stream)
        return
    seconds = 5.0 if args.quick else args.seconds
    modes = [mode.strip() for mode in args.odometry.split(",") if mode.strip()]
    if not modes or set(modes) - {"lidar", "none"}:
        parser.error(f"--odometry: lidar and/or none, comma-separated, not {args.odometry!r}")
    receivers = [name.strip() for name in args.receiver.split(",") if name.strip()]
    if not receivers or set(receivers) - {"thread", "process"}:
        parser.error(f"--receiver: thread and/or process, not {args.receiver!r}")
    priorities = [name.strip() for name in args.priority.split(",") if name.strip()]
    if not priorities or set(priorities) - {"auto", "realtime", "high", "normal"}:
        parser.error(f"--priority: auto, realtime, high and/or normal, not {args.priority!r}")
    figures: dict[str, Any] = {"machine": platform.processor() or platform.machine(),
                               "cpus": os.cpu_count(), "seconds_per_stream": seconds,
                               "odometry": modes, "busy_neighbour": args.busy_neighbour,
                               "priority": priorities,
                               "load_average": os.getloadavg()}  # fmt: skip
    with tempfile.TemporaryDirectory() as folder:
        # In a child process: Open3D's raycasting threads stay out of the measured process.
        subprocess.run([sys.executable, __file__, "--make-stream", folder], check=True)
        simulated = Path(folder) / "revolution"
        first = modes[0]
        # Priorities alternate innermost: each pair ran seconds apart (the same load).
        for busy in (False, True) if args.busy_neighbour else (False,):
            for mode in modes:
                for receiver in receivers:
                    for priority in priorities:
                        name = (f"real_vlp16_dual_odometry_{mode}_{receiver}"
                                + ("_busy" if busy else "")
                                + ("" if priority == priorities[0]
                                   else f"_priority_{priority}"))  # fmt: skip
                        figures[name] = measure(REAL_BAG, (5.0, 0.0), seconds=seconds,
                                                odometry=mode, busy=busy, receiver=receiver,
                                                priority=priority)  # fmt: skip
        figures["simulated_experiment1"] = measure(
            simulated,
            (8.0, 0.0),
            seconds=seconds,
            odometry=first,
            receiver=receivers[-1],
            priority=priorities[0],
        )
        for receiver in receivers:
            figures[f"real_vlp16_dual_3x_{receiver}"] = measure(
                REAL_BAG,
                (5.0, 0.0),
                seconds=seconds,
                rate=3.0,
                odometry=first,
                receiver=receiver,
                priority=priorities[0],
            )
        if args.soak:
            soak = measure(
                simulated,
                (8.0, 0.0),
                seconds=args.soak,
                sample_s=10.0,
                odometry=first,
                priority=priorities[0],
            )
            soak["latency_p99_drift_ms"] = drift(soak["samples"], "p99_ms")
            soak["rss_drift_mb"] = drift(soak["samples"], "rss_mb")
            figures["soak_simulated_experiment1"] = soak
    show(figures)
    RESULTS.mkdir(exist_ok=True)
    name = "live_soak.json" if args.soak else "live.json"
    (RESULTS / name).write_text(json.dumps(figures, indent=1) + "\n")


def show(figures: dict[str, Any]) -> None:
    """The table."""
    table = Table(title="live: last packet of a scan → its plan, 127.0.0.1, sender in a process")
    columns = ("stream", "scans", "skipped", "plans", "p50", "p95", "p99", "process p50",
               "receiver lag p99", "from arrival p99", "load", "priority", "target")  # fmt: skip
    for column in columns:
        table.add_column(column, justify="left" if column == "stream" else "right")
    for name, row in figures.items():
        if not isinstance(row, dict):
            continue
        lat = row["latency_ms"]
        lag = row.get("receiver_lag_ms", {}).get("p99")
        arrival = row.get("latency_from_arrival_ms", {}).get("p99")
        table.add_row(name, str(row["scans_processed"]), str(row["scans_skipped"]),
                      str(row["plans"]), *(f"{lat[k]} ms" for k in ("p50", "p95", "p99")),
                      f"{row['pipeline_process_ms']['p50']} ms",
                      "—" if lag is None else f"{lag} ms",
                      "—" if arrival is None else f"{arrival} ms", str(row["load_average_1min"]),
                      str(row.get("scheduling", {}).get("granted", "—")),
                      f"p99 ≤ {TARGET_P99_MS:g} ms")  # fmt: skip
        if "rss_drift_mb" in row:
            p99, rss = row["latency_p99_drift_ms"], row["rss_drift_mb"]
            table.add_row("  drift: last − first quarter", "", "", "", "", "", f"{p99} ms",
                          "", "", "", "", "", f"{rss} MiB")  # fmt: skip
    Console(width=170).print(table)


if __name__ == "__main__":
    main()
