"""Batch speed: a recorded VLP-16 bag through `octonav plan` as a multiple of real time on one
core, wall-clock of the whole command (start-up included), and `octonav batch` on one and two
Dask workers.

The recording replays the real VLP-16 packets of ../shared/data (4 revolutions, cycled and
re-stamped at 10 Hz) as a ROS2 sqlite3 bag of VelodyneScan, so each frame is decoded, detected,
planned and walked like a real one. `octonav plan` runs as a fresh process pinned to one CPU:
with `--odometry none` (the frames as recorded, the issue-17 measure) and with the default
(KISS-ICP odometry and the obstacle memory, whose cost is theirs). Beside it, in the same run:
the floors (the interpreter with the command's imports, reading the bag's bytes, the C++
decoder alone) and, with `--baseline CHECKOUT`, the same command from another checkout.
Run: `python benchmarks/batch.py [--quick] [--baseline /work/main]` (~3 min; --quick ~1 min).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from rich.console import Console
from rich.markup import escape
from rich.table import Table

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from octonav.runs.batch import run_batch  # noqa: E402
from octonav.sinks.bagio import BagWriter  # noqa: E402
from octonav.sources.rosbag import RosbagSource  # noqa: E402

SHARED = Path(os.environ.get("OCTONAV_SHARED_DATA", REPO.parent / "shared" / "data"))
REAL_BAG = SHARED / "velodyne_vlp16_rosbag2" / "1673400471837873222"
TARGET = (4.0, 0.0)
# What `octonav plan` imports before its first frame: the floor of its start-up.
PLAN_IMPORTS = (
    "import octonav.cli, octonav.runs.plan, octonav.runs.processing, octonav.sources.rosbag, "
    "perception, planning, locomotion, matplotlib.figure"
)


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


def _pinned() -> None:  # the child process on one CPU (the one this process may use first)
    os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})


def timed(command: list[str], cwd: Path) -> tuple[float, float, str]:
    """Wall-clock and CPU seconds (user + system) of `command` as a fresh pinned process."""
    env = {**os.environ, "PYTHONPATH": str(cwd)}  # that checkout's code, not the installed one
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    began = time.perf_counter()
    done = subprocess.run(command, check=True, capture_output=True, text=True, cwd=cwd,
                          env=env, preexec_fn=_pinned)  # fmt: skip
    wall = time.perf_counter() - began
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime
    return wall, cpu, done.stdout


def plan_command(bag: Path, out: Path, *extra: str) -> list[str]:
    """`octonav plan BAG --target 4 0 --out OUT ...`."""
    return [sys.executable, "-c", "from octonav.cli import main; main()", "plan", str(bag),
            "--target", *map(str, TARGET), "--out", str(out), *extra]  # fmt: skip


def plan_row(runs: list[tuple[float, float, str]]) -> dict[str, Any]:
    """The median run (by wall-clock) of `octonav plan`, with its report and stage totals."""
    wall, cpu, stdout = sorted(runs, key=lambda r: r[0])[len(runs) // 2]
    report = json.loads(stdout.strip().splitlines()[-1])
    timing = json.loads((Path(report["results"]) / "timing.json").read_text())
    recording = report["recording_s"]  # frames × frame period
    return {"frames": report["frames"], "recording_s": recording, "wall_s": wall, "cpu_s": cpu,
            "walls_s": sorted(r[0] for r in runs),
            "x_real_time": recording / wall, "x_real_time_cpu": recording / cpu,
            "in_run_s": report["seconds"], "outputs_s": report["outputs_s"],
            "startup_s": wall - report["seconds"],
            "perception_ms_median": timing["perception"]["median_ms"],
            "planning_ms_median": timing.get("planning", {}).get("median_ms", 0.0),
            "totals_s": {stage: _total(timing, stage) for stage in
                         ("perception", "odometry", "transform", "planning", "locomotion")},
            "final_status": report["final_status"], "perception_stops": report["perception_stops"],
            "frame_total_ms_median": timing["total"]["median_ms"]}  # fmt: skip


def one_core(bag: Path, out: Path, repeats: int, baseline: Path | None) -> dict[str, Any]:
    """`octonav plan` on one CPU, fresh processes, interleaved with the floors and the
    baseline checkout's same command so that the machine's load hits them alike."""
    checkouts = {"": REPO} | ({" (baseline)": baseline.resolve()} if baseline else {})
    runs: dict[str, list[tuple[float, float, str]]] = {}
    floors: dict[str, list[float]] = {"interpreter": [], "plan imports": []}
    for k in range(repeats):
        floors["interpreter"].append(timed([sys.executable, "-c", "pass"], REPO)[0])
        floors["plan imports"].append(timed([sys.executable, "-c", PLAN_IMPORTS], REPO)[0])
        for label, cwd in checkouts.items():
            runs.setdefault(f"odometry none{label}", []).append(
                timed(plan_command(bag, out / f"n{k}{label}", "--odometry", "none"), cwd)
            )
            runs.setdefault(f"1 frame, odometry none{label}", []).append(
                timed(plan_command(bag, out / f"o{k}{label}", "--odometry", "none",
                                   "--n-frames", "1"), cwd))  # fmt: skip
            if k == 0:  # KISS-ICP on every frame: ~10× slower, once
                runs.setdefault(f"default (lidar odometry, memory){label}", []).append(
                    timed(plan_command(bag, out / f"d{k}{label}"), cwd)
                )
    result: dict[str, Any] = {name: plan_row(r) for name, r in runs.items()}
    result["floors_s"] = {name: statistics.median(v) for name, v in floors.items()}
    return result


def decode_only(bag: Path, repeats: int) -> dict[str, float]:
    """Per frame, best of `repeats`, in the same run: reading the bag's bytes alone (the file
    floor); deserialised messages with a Python object per packet (before issue 17); packets
    read from the bytes with numpy and decoded (now); velodyne_decoder's C++ decode of packets
    already in its vector (the decoder floor)."""
    import velodyne_decoder as vd

    from octonav.sources.velodyne_cdr import parse_scan

    result: dict[str, float] = {}
    best = float("inf")
    for _ in range(repeats):
        with RosbagSource(bag) as source:
            began = time.perf_counter()
            frames = sum(1 for _ in source.raw_messages())
            best = min(best, (time.perf_counter() - began) / frames * 1e3)
    result["read_bytes_ms"] = best
    for name, fast in (("deserialised_ms", False), ("from_bytes_ms", True)):
        best = float("inf")
        for _ in range(repeats):
            with RosbagSource(bag) as source:
                source.fast = fast
                began = time.perf_counter()
                frames = sum(1 for _ in source)
                best = min(best, (time.perf_counter() - began) / frames * 1e3)
        result[name] = best
    with RosbagSource(bag) as source:
        vectors = []
        for _, _, raw in source.raw_messages():
            scan = parse_scan(raw, ros1=False)
            assert scan is not None
            vectors.append(vd.PacketVector([
                vd.VelodynePacket(t, bytes(p))
                for t, p in zip(scan.stamps, scan.packets, strict=True)
            ]))  # fmt: skip
    decoder = vd.ScanDecoder(vd.Config(model=vd.Model.VLP16))
    best = float("inf")
    for _ in range(repeats):
        began = time.perf_counter()
        for vector in vectors:
            decoder.decode(vector)
        best = min(best, (time.perf_counter() - began) / len(vectors) * 1e3)
    result["decoder_cpp_ms"] = best
    result["speedup"] = result["deserialised_ms"] / result["from_bytes_ms"]
    return result


def _warm() -> None:
    import octonav.runs.plan  # noqa: F401
    import octonav.sinks.plots  # noqa: F401


def dask_speedup(bags: list[Path], out: Path) -> dict[str, float]:
    """Wall time of the same batch (`--odometry none`) on one and on two local workers
    (clusters started and workers' imports done beforehand; the start-up is reported beside)."""
    from dask.distributed import Client, LocalCluster

    walls, startup = {}, {}
    for workers in (1, 2):
        began = time.perf_counter()
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               host="127.0.0.1", dashboard_address=None)  # fmt: skip
        with cluster, Client(cluster) as client:
            client.run(_warm)
            startup[workers] = time.perf_counter() - began
            settings = {"force": True, "plan": {"target": TARGET, "odometry": "none"}}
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
    parser.add_argument("--quick", action="store_true", help="10 s recordings, fewer repeats")
    parser.add_argument("--baseline", type=Path, help="another checkout, timed alike")
    args = parser.parse_args()
    seconds, repeats, copies = (10.0, 1, 4) if args.quick else (30.0, 3, 6)
    load_before = os.getloadavg()
    began = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        bag = make_recording(root / "vlp16", seconds)
        decode = decode_only(bag, max(repeats, 3))
        single = one_core(bag, root / "single", repeats, args.baseline)
        bags = [make_recording(root / f"copy{i}", seconds) for i in range(copies)]
        dask = dask_speedup(bags, root / "dask")
    result = {"quick": args.quick, "cpus": os.cpu_count(), "load_before": load_before,
              "load_after": os.getloadavg(), "load_average_1min": os.getloadavg()[0],
              "baseline": None if args.baseline is None else str(args.baseline),
              "benchmark_s": time.perf_counter() - began,
              "decode": decode, "one_core": single, "dask": dask}  # fmt: skip
    table = Table(title="octonav plan on one core: VLP-16 VelodyneScan bag (decode, detect, plan, "
                  "gait, annotated bag); wall-clock of the whole command")  # fmt: skip
    for column in ("measure", "value"):
        table.add_column(column, justify="left" if column == "measure" else "right")
    table.add_row("recording", f"{seconds:.0f} s, {int(seconds * 10)} frames")
    table.add_row(
        "per frame: read bytes | deserialised → from bytes | C++ decoder alone",
        f"{decode['read_bytes_ms']:.2f} | {decode['deserialised_ms']:.2f} → "
        f"{decode['from_bytes_ms']:.2f} | {decode['decoder_cpp_ms']:.2f} ms",
    )
    floors = single.pop("floors_s")
    table.add_row("floor: interpreter | the plan command's imports",
                  f"{floors['interpreter']:.2f} | {floors['plan imports']:.2f} s")  # fmt: skip
    for name, row in single.items():
        totals = " / ".join(f"{v:.2f}" for v in row["totals_s"].values())
        table.add_row(
            escape(f"{name}: wall (× real time) | CPU (×)"),
            f"{row['wall_s']:.2f} s ({row['x_real_time']:.1f}×) | {row['cpu_s']:.2f} s "
            f"({row['x_real_time_cpu']:.1f}×)",
        )
        table.add_row(escape(f"{name}: start-up | outputs | perception/odometry/transform/"
                             "planning/gait"),
                      f"{row['startup_s']:.2f} | {row['outputs_s']:.2f} | {totals} s")  # fmt: skip
    single["floors_s"] = floors
    table.add_row(f"Dask, {copies} recordings, 1 → 2 workers",
                  f"{dask['wall_1_worker_s']:.2f} → {dask['wall_2_workers_s']:.2f} s "
                  f"({dask['speedup']:.2f}×)")  # fmt: skip
    table.add_row(
        "cluster start-up (1 / 2 workers)",
        f"{dask['startup_1_worker_s']:.1f} / {dask['startup_2_workers_s']:.1f} s",
    )
    table.add_row("load average before → after (1 min)",
                  f"{load_before[0]:.1f} → {result['load_after'][0]:.1f}")  # fmt: skip
    table.add_row("benchmark's own time", f"{result['benchmark_s']:.0f} s")
    Console().print(table)
    out = REPO / "benchmarks" / "results" / "batch.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
