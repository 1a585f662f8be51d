"""Start-up: `octonav --help` and a one-frame `detect`, wall-clock of whole processes.

    python benchmarks/startup.py [--quick] [--baseline CHECKOUT]

Each command runs as a fresh process (what a user waits for), repeated, interleaved with the
floors it cannot go under, measured in the same run: the bare interpreter, typer with its
rich help (what `--help` renders with), and the imports a PCD detection needs (perception,
numpy + scipy.ndimage). `--baseline` times the same commands from another checkout (e.g. the
main branch before a change) in the same run. Median and best of the repeats beside the
targets (issue 17: `--help` ≤ 0.3 s, a one-frame detect ≤ 0.6 s), with the load average.
Takes ~1 min (`--quick` ~20 s).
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
if not FRAME.exists():  # a worktree beside the checkout: the shared data from the environment
    FRAME = Path(os.environ.get("OCTONAV_SHARED_DATA", "/work/shared/data")) / FRAME.relative_to(
        REPO.parent / "shared" / "data"
    )
TARGETS = {"octonav --help": 0.3, "octonav detect (one PCD frame)": 0.6}


OCTONAV = [sys.executable, "-c", "from octonav.cli import main; main()"]
PLAIN = "TYPER_USE_RICH=0 "  # typer's plain click help: what --help costs without rich's


def commands(checkout: Path) -> dict[str, list[str]]:
    """The timed commands, run from `checkout` (its code first on sys.path)."""
    return {
        "octonav --help": [*OCTONAV, "--help"],
        "octonav detect (one PCD frame)": [*OCTONAV, "detect", str(FRAME), "--config", "vlp16"],
    }


FLOORS = {
    "python -c pass (the interpreter)": "pass",
    "import typer + its rich help (floor of --help)": "import typer, typer.rich_utils",
    "import numpy, scipy.ndimage (floor of detect)": "import numpy, scipy.ndimage",
    "import perception (the stage detect runs)": "import perception",
}


def wall_s(command: list[str], cwd: Path, extra_env: dict[str, str] | None = None) -> float:
    """Wall-clock seconds of `command` as a fresh process."""
    env = {**os.environ, "PYTHONPATH": str(cwd), **(extra_env or {})}  # that checkout's code
    began = time.perf_counter()
    subprocess.run(command, check=True, capture_output=True, cwd=cwd, env=env)
    return time.perf_counter() - began


def main() -> None:
    """Time the commands and floors (interleaved, so load hits all alike); print and save."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repetitions")
    parser.add_argument("--baseline", type=Path, help="another checkout, timed alike")
    args = parser.parse_args()
    repeat = 3 if args.quick else 9
    rows: dict[str, tuple[list[str], Path]] = {
        name: ([sys.executable, "-c", code], REPO) for name, code in FLOORS.items()
    }
    rows |= {name: (command, REPO) for name, command in commands(REPO).items()}
    rows[f"{PLAIN}octonav --help (plain click help, for scale)"] = ([*OCTONAV, "--help"], REPO)
    if args.baseline is not None:
        rows |= {f"{name} (baseline)": (command, args.baseline.resolve())
                 for name, command in commands(args.baseline).items()}  # fmt: skip
    load_before = os.getloadavg()
    times: dict[str, list[float]] = {name: [] for name in rows}
    for _ in range(repeat):
        for name, (command, cwd) in rows.items():
            plain = {"TYPER_USE_RICH": "0"} if name.startswith(PLAIN) else None
            times[name].append(wall_s(command, cwd, plain))
    table = Table(title=f"start-up ({repeat} fresh processes each, interleaved)")
    for column in ("command", "median (s)", "best (s)", "target (s)"):
        table.add_column(column, justify="left" if column == "command" else "right")
    out_rows = {}
    for name, values in times.items():
        target = TARGETS.get(name.removesuffix(" (baseline)"))
        median, best = statistics.median(values), min(values)
        table.add_row(
            name, f"{median:.3f}", f"{best:.3f}", "—" if target is None else f"≤ {target}"
        )
        out_rows[name] = {"seconds": median, "best_s": best, "target_s": target}
    Console().print(table)
    load = os.getloadavg()
    print(f"load average before {load_before[0]:.2f}, after {load[0]:.2f} (1 min)")
    RESULTS.mkdir(exist_ok=True)
    out = {
        "machine": {"platform": platform.platform(), "cpus": os.cpu_count(),
                    "load_before": load_before, "load": load},
        "repeat": repeat,
        "baseline": None if args.baseline is None else str(args.baseline),
        "rows": out_rows,
    }  # fmt: skip
    (RESULTS / "startup.json").write_text(json.dumps(out, indent=1))
    print(f"wrote {RESULTS / 'startup.json'}")


if __name__ == "__main__":
    main()
