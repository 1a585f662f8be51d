"""Start-up: `octonav --help` and a one-frame `detect`, wall-clock of whole processes.

    python benchmarks/startup.py [--quick]

Each command runs as a fresh process (what a user waits for), repeated; the median is reported
beside the targets (issue 17: `--help` ≤ 0.3 s, a one-frame detect ≤ 0.6 s) and the bare
interpreter's start in the same run, the floor nothing can go under.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path

from rich.console import Console
from rich.table import Table

REPO = Path(__file__).resolve().parents[1]
RESULTS = Path(__file__).resolve().parent / "results"
FRAME = REPO.parent / "shared" / "data" / "velodyne_vlp16_rosbag2" / "1673400472138016708.pcd"


def wall_s(command: list[str], repeat: int) -> float:
    """Median wall-clock seconds of `command` as a fresh process."""
    times = []
    for _ in range(repeat):
        began = time.perf_counter()
        subprocess.run(command, check=True, capture_output=True, cwd=REPO)
        times.append(time.perf_counter() - began)
    return statistics.median(times)


def main() -> None:
    """Time the commands and print / save the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repetitions")
    args = parser.parse_args()
    repeat = 3 if args.quick else 10
    octonav = [sys.executable, "-c", "from octonav.cli import main; main()"]
    rows = {
        "python -c pass (the floor)": (wall_s([sys.executable, "-c", "pass"], repeat), None),
        "octonav --help": (wall_s([*octonav, "--help"], repeat), 0.3),
        "octonav detect (one PCD frame)": (
            wall_s([*octonav, "detect", str(FRAME), "--config", "vlp16"], repeat),
            0.6,
        ),
    }
    table = Table(title=f"start-up (median of {repeat} fresh processes)")
    for column in ("command", "wall (s)", "target (s)"):
        table.add_column(column, justify="left" if column == "command" else "right")
    for name, (seconds, target) in rows.items():
        table.add_row(name, f"{seconds:.3f}", "—" if target is None else f"≤ {target}")
    Console().print(table)
    RESULTS.mkdir(exist_ok=True)
    out = {
        "machine": {"platform": platform.platform(), "cpus": os.cpu_count(),
                    "load": os.getloadavg()},
        "repeat": repeat,
        "rows": {k: {"seconds": v, "target_s": t} for k, (v, t) in rows.items()},
    }  # fmt: skip
    (RESULTS / "startup.json").write_text(json.dumps(out, indent=1))
    print(f"wrote {RESULTS / 'startup.json'}; load {os.getloadavg()}")


if __name__ == "__main__":
    main()
