"""Live: sensor packet → plan latency at the real rate, and a soak with latency and memory.

    python benchmarks/live.py [--quick] [--seconds S] [--soak 600]

The sender is a separate `octonav replay --loop` process (as a sensor would be), live runs
here on 127.0.0.1. Two 10 Hz streams: the real dual-return VLP-16 recording (cluttered, the
planner blocked) and a simulated single-return revolution of experiment 1 (the robot walks:
planner + tripod gait on plan cycles). Target: p99 ≤ 30 ms, latency and memory flat.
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
REAL_BAG = REPO.parent / "shared" / "data" / "velodyne_vlp16_rosbag2" / "1673400471837873222"
OCTONAV = [sys.executable, "-c", "from octonav.cli import main; main()"]
TARGET_P99_MS = 30.0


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


def measure(
    recording: Path, target: tuple[float, float], *, seconds: float, rate: float = 1.0,
    sample_s: float | None = None, odometry: str = "lidar",
) -> dict[str, Any]:  # fmt: skip
    """Run live for `seconds` against a replay process; optional samples every `sample_s`."""
    port = free_port()
    with tempfile.TemporaryDirectory() as out:
        run = LiveRun(LiveOptions(endpoint=Endpoint("127.0.0.1", port), target=target,
                                  out=Path(out), duration_s=seconds, status=False,
                                  odometry=odometry))  # fmt: skip
        samples: list[dict[str, float | None]] = []
        done = threading.Event()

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
        lines = (Path(out) / "obstacles.jsonl").read_text().splitlines()
        processing = [json.loads(line)["timing_ms"]["total"] for line in lines]
    overhead = [lat - proc for lat, proc in zip(summary.latencies_ms, processing, strict=True)]
    record = summary.live_json()
    record["pipeline_process_ms"] = percentiles(processing)
    record["live_overhead_ms"] = percentiles(overhead)
    record["load_average_1min"] = round(os.getloadavg()[0], 2)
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
    parser.add_argument("--odometry", default="lidar", help="live's odometry: lidar or none")
    parser.add_argument("--make-stream", type=Path, default=None, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.make_stream is not None:
        simulated_stream(args.make_stream)
        return
    seconds = 5.0 if args.quick else args.seconds
    figures: dict[str, Any] = {"machine": platform.processor() or platform.machine(),
                               "cpus": os.cpu_count(), "seconds_per_stream": seconds,
                               "odometry": args.odometry,
                               "load_average": os.getloadavg()}  # fmt: skip
    with tempfile.TemporaryDirectory() as folder:
        # In a child process: Open3D's raycasting threads stay out of the measured process.
        subprocess.run([sys.executable, __file__, "--make-stream", folder], check=True)
        simulated = Path(folder) / "revolution"
        streams = {"real_vlp16_dual": (REAL_BAG, (5.0, 0.0)),
                   "simulated_experiment1": (simulated, (8.0, 0.0))}  # fmt: skip
        for name, (recording, target) in streams.items():
            figures[name] = measure(recording, target, seconds=seconds, odometry=args.odometry)
        figures["real_vlp16_dual_3x"] = measure(
            REAL_BAG, (5.0, 0.0), seconds=seconds, rate=3.0, odometry=args.odometry
        )
        if args.soak:
            soak = measure(
                simulated, (8.0, 0.0), seconds=args.soak, sample_s=10.0, odometry=args.odometry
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
    for column in ("stream", "scans", "skipped", "plans", "p50", "p95", "p99", "target"):
        table.add_column(column, justify="left" if column == "stream" else "right")
    for name, row in figures.items():
        if not isinstance(row, dict):
            continue
        lat = row["latency_ms"]
        table.add_row(name, str(row["scans_processed"]), str(row["scans_skipped"]),
                      str(row["plans"]), *(f"{lat[k]} ms" for k in ("p50", "p95", "p99")),
                      f"p99 ≤ {TARGET_P99_MS:g} ms")  # fmt: skip
        if "rss_drift_mb" in row:
            p99, rss = row["latency_p99_drift_ms"], row["rss_drift_mb"]
            table.add_row("  drift: last − first quarter", "", "", "", "", "", f"{p99} ms",
                          f"{rss} MiB")  # fmt: skip
    Console().print(table)


if __name__ == "__main__":
    main()
