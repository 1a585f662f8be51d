"""Locomotion: one tripod step's 18 joint trajectories at 1 kHz, as a multiple of real time.

    python benchmarks/locomotion.py [--quick]

Median of repeated runs on one core. Target (DESIGN.md): >= 500x real time.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import timeit
from collections.abc import Callable
from pathlib import Path

import numpy as np
from rich.console import Console
from rich.table import Table

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from locomotion import RobotModel, forward_kinematics, initial_state, walk_cycle  # noqa: E402
from locomotion.walk import plan_steps, sample_step  # noqa: E402
from octonav.config import load_robot  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results"


def median_s(fn: Callable[[], object], *, number: int, repeat: int) -> float:
    """Median over `repeat` runs of the mean time of `number` calls, in seconds."""
    return float(np.median(timeit.repeat(fn, number=number, repeat=repeat)) / number)


def main() -> None:
    """Time the step stages and print / save the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repetitions (CI smoke run)")
    args = parser.parse_args()
    number, repeat = (3, 5) if args.quick else (20, 15)

    model = RobotModel.from_config(load_robot().locomotion)  # type: ignore[arg-type]
    # A steady stance: walk one cycle forward first, then time a single full-length step.
    state = walk_cycle(model, initial_state(model), 0.0, 0.75).state
    u = np.array([1.0, 0.0])
    step_m = 0.375
    plan = plan_steps(model, state, u, [step_m])
    assert plan is not None
    step_s = model.step_time_s
    samples = round(step_s * model.rate_hz)

    rows = {
        "trajectories + IK (1 step)": median_s(
            lambda: sample_step(model, plan[0], step_s, 0.0), number=number, repeat=repeat
        ),
        "walk_cycle (1 step: plan + IK + checks)": median_s(
            lambda: walk_cycle(model, state, 0.0, step_m), number=number, repeat=repeat
        ),
        "walk_cycle (0.525 m at 45 deg)": median_s(
            lambda: walk_cycle(model, state, math.radians(45.0), 0.525),
            number=max(1, number // 2),
            repeat=repeat,
        ),
    }
    motion_45 = walk_cycle(model, state, math.radians(45.0), 0.525)
    joints = sample_step(model, plan[0], step_s, 0.0).joints
    fk_s = median_s(lambda: forward_kinematics(model, joints), number=number, repeat=repeat)

    table = Table(title=f"Locomotion at {model.rate_hz:.0f} Hz ({samples} samples x 18 joints)")
    for column in ("stage", "median (ms)", "walked (s)", "x real time"):
        table.add_column(column, justify="right" if column != "stage" else "left")
    results: dict[str, dict[str, float]] = {}
    walked = {"walk_cycle (0.525 m at 45 deg)": float(motion_45.times[-1])}
    for name, seconds in rows.items():
        real = walked.get(name, step_s)
        results[name] = {
            "median_ms": seconds * 1e3,
            "walked_s": real,
            "x_real_time": real / seconds,
        }
        table.add_row(name, f"{seconds * 1e3:.3f}", f"{real:.2f}", f"{real / seconds:,.0f}x")
    table.add_row("FK check of 1 step (Newton)", f"{fk_s * 1e3:.3f}", f"{step_s:.2f}", "-")
    Console().print(table)

    headline = results["walk_cycle (1 step: plan + IK + checks)"]["x_real_time"]
    payload = {
        "benchmark": "locomotion",
        "quick": args.quick,
        "target_x_real_time": 500.0,
        "x_real_time_one_step": headline,
        "meets_target": headline >= 500.0,
        "step_length_m": step_m,
        "step_time_s": step_s,
        "samples_per_step": samples,
        "fk_ms": fk_s * 1e3,
        "stages": results,
        "machine": {"python": platform.python_version(), "cpus": os.cpu_count()},
    }
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "locomotion.json").write_text(json.dumps(payload, indent=2) + "\n")
    print(f"one tripod step: {headline:,.0f}x real time (target >= 500x)")


if __name__ == "__main__":
    main()
