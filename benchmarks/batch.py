"""Batch speed: a recorded VLP-16 bag through `octonav plan` as a multiple of real time on one
core, and the speed-up of `octonav batch` from one to two Dask workers.

The recording replays the real VLP-16 packets of ../shared/data (4 revolutions, cycled and
re-stamped at 10 Hz) as a ROS2 sqlite3 bag of VelodyneScan, so each frame is decoded, detected,
planned and walked like a real one. Run: `python benchmarks/batch.py [--quick]`.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from rich.console import Console
from rich.table import Table

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from octonav.runs.batch import run_batch  # noqa: E402
from octonav.runs.plan import run_plan  # noqa: E402
from octonav.sinks.bagio import BagWriter  # noqa: E402
from octonav.sources.rosbag import RosbagSource  # noqa: E402

REAL_BAG = REPO.parent / "shared" / "data" / "velodyne_vlp16_rosbag2" / "1673400471837873222"
TARGET = (4.0, 0.0)


def real_revolutions() -> list[list[bytes]]:
    """The packets of each revolution in the real bag."""
    with RosbagSource(REAL_BAG) as source:
        assert source.reader is not None
        revolutions = []
        for c, _, raw in source.raw_messages():
            scan: Any = source.reader.deserialize(raw, c.msgtype)
            revolutions.append([bytes(p.data) for p in scan.packets])
        return revolutions


def make_recording(path: Path, seconds: float) -> Path:
    """A 10 Hz VelodyneScan bag of `seconds`, cycling the real revolutions."""
    revolutions = real_revolutions()
    with BagWriter(path, fmt="sqlite3") as bag:
        for i in range(int(round(seconds * 10))):
            stamp = 1000.0 + 0.1 * i
            packets = revolutions[i % len(revolutions)]
            step = 0.1 / len(packets)
            timed = [(stamp + k * step, data) for k, data in enumerate(packets)]
            bag.velodyne_scan("/velodyne_packets", stamp, timed, frame_id="velodyne")
    return path


def _total(timing: dict[str, dict[str, float]], stage: str) -> float:
    row = timing.get(stage)
    return 0.0 if row is None else row["mean_ms"] * row["count"] / 1e3


def one_core(bag: Path, out: Path, repeats: int) -> dict[str, float]:
    """`run_plan` pinned to one CPU; median over `repeats`."""
    before = os.sched_getaffinity(0)
    os.sched_setaffinity(0, {min(before)})
    try:
        runs = [run_plan(bag, out, target=TARGET, show=False) for _ in range(repeats)]
    finally:
        os.sched_setaffinity(0, before)
    best = sorted(runs, key=lambda r: r["seconds"])[len(runs) // 2]
    recording = best["recording_s"]  # frames × frame period
    timing = json.loads((Path(best["results"]) / "timing.json").read_text())
    return {"frames": best["frames"], "recording_s": recording, "seconds": best["seconds"],
            "cpu_s": best["cpu_s"], "outputs_s": best["outputs_s"],
            "x_real_time": recording / best["seconds"],
            "x_real_time_cpu": recording / best["cpu_s"],
            "perception_ms_median": timing["perception"]["median_ms"],
            "planning_ms_median": timing.get("planning", {}).get("median_ms", 0.0),
            "planning_s_total": _total(timing, "planning"),
            "locomotion_s_total": _total(timing, "locomotion"),
            "perception_s_total": _total(timing, "perception"),
            "frame_total_ms_median": timing["total"]["median_ms"]}  # fmt: skip


def decode_only(bag: Path, repeats: int) -> dict[str, float]:
    """Reading and decoding the VelodyneScan frames alone, per frame, both ways in the same run:
    deserialised messages with a Python object per packet (before issue 17) and the packets
    read straight from the bytes with numpy (after); best of `repeats`."""
    result = {}
    for name, fast in (("deserialised_ms", False), ("from_bytes_ms", True)):
        best = float("inf")
        for _ in range(repeats):
            with RosbagSource(bag) as source:
                source.fast = fast
                began = time.perf_counter()
                frames = sum(1 for _ in source)
                best = min(best, (time.perf_counter() - began) / frames * 1e3)
        result[name] = best
    result["speedup"] = result["deserialised_ms"] / result["from_bytes_ms"]
    return result


def _warm() -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot  # noqa: F401

    import octonav.runs.plan  # noqa: F401


def dask_speedup(bags: list[Path], out: Path) -> dict[str, float]:
    """Wall time of the same batch on one and on two local workers (clusters started and
    workers' imports done beforehand; the start-up is reported beside)."""
    from dask.distributed import Client, LocalCluster

    walls, startup = {}, {}
    for workers in (1, 2):
        began = time.perf_counter()
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               host="127.0.0.1", dashboard_address=None)  # fmt: skip
        with cluster, Client(cluster) as client:
            client.run(_warm)
            startup[workers] = time.perf_counter() - began
            settings = {"force": True, "plan": {"target": TARGET}}
            began = time.perf_counter()
            report = run_batch(bags, out / f"w{workers}", settings=settings, client=client,
                               show=False)  # fmt: skip
            walls[workers] = time.perf_counter() - began
        assert all(r["status"] == "ok" for r in report["recordings"]), report
    return {"recordings": len(bags), "wall_1_worker_s": walls[1], "wall_2_workers_s": walls[2],
            "speedup": walls[1] / walls[2], "startup_1_worker_s": startup[1],
            "startup_2_workers_s": startup[2]}  # fmt: skip


def main() -> None:
    """Build the recordings, time them, print a table and write benchmarks/results/batch.json."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="5 s recordings, fewer repeats")
    args = parser.parse_args()
    seconds, repeats, copies = (5.0, 1, 4) if args.quick else (30.0, 3, 6)
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        bag = make_recording(root / "vlp16", seconds)
        decode = decode_only(bag, max(repeats, 3))
        single = one_core(bag, root / "single", repeats)
        bags = [make_recording(root / f"copy{i}", seconds) for i in range(copies)]
        dask = dask_speedup(bags, root / "dask")
    result = {"quick": args.quick, "cpus": os.cpu_count(), "load_average_1min": os.getloadavg()[0],
              "decode": decode, "one_core": single, "dask": dask}  # fmt: skip
    table = Table(title="octonav batch: VLP-16 VelodyneScan bag → plan (decode, detect, plan, "
                  "gait, annotated bag)")  # fmt: skip
    table.add_column("measure")
    table.add_column("value", justify="right")
    table.add_row("frames / recording", f"{single['frames']} / {single['recording_s']:.1f} s")
    table.add_row(
        "read + decode a frame: deserialised → from bytes",
        f"{decode['deserialised_ms']:.2f} → {decode['from_bytes_ms']:.2f} ms "
        f"({decode['speedup']:.1f}×)",
    )
    table.add_row("one core: processing time", f"{single['seconds']:.2f} s")
    table.add_row("one core: × real time (wall)", f"{single['x_real_time']:.1f}×")
    table.add_row("one core: CPU time", f"{single['cpu_s']:.2f} s")
    table.add_row("one core: × real time (CPU time)", f"{single['x_real_time_cpu']:.1f}×")
    table.add_row("per frame: perception median", f"{single['perception_ms_median']:.1f} ms")
    table.add_row("per frame: whole pipeline median", f"{single['frame_total_ms_median']:.1f} ms")
    table.add_row("per plan cycle: planning median", f"{single['planning_ms_median']:.1f} ms")
    table.add_row(
        "totals: perception / planning / gait",
        f"{single['perception_s_total']:.2f} / {single['planning_s_total']:.2f} / "
        f"{single['locomotion_s_total']:.2f} s",
    )
    table.add_row("outputs (jsonl, csv, figures, bag)", f"{single['outputs_s']:.2f} s")
    table.add_row(f"Dask, {copies} recordings, 1 worker", f"{dask['wall_1_worker_s']:.2f} s")
    table.add_row(f"Dask, {copies} recordings, 2 workers", f"{dask['wall_2_workers_s']:.2f} s")
    table.add_row("speed-up 1 → 2 workers", f"{dask['speedup']:.2f}×")
    table.add_row(
        "cluster start-up (1 / 2 workers)",
        f"{dask['startup_1_worker_s']:.1f} / {dask['startup_2_workers_s']:.1f} s",
    )
    table.add_row("load average (other users)", f"{result['load_average_1min']:.1f}")
    Console().print(table)
    out = REPO / "benchmarks" / "results" / "batch.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
