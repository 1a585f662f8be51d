"""A walk's results on disk: summary.json, plan.jsonl (one line per plan cycle)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from octonav.runs.closed_loop import WalkResult
from octonav.runs.safety import STOPPED
from octonav.sinks.atomic import atomic_path, atomic_write_text
from octonav.sinks.strict_json import dumps
from planning import CyclePlan, paper_deg_to_base_link


def _stats(values: list[float]) -> dict[str, float]:
    if not values:
        return {"median": 0.0, "mean": 0.0, "p95": 0.0, "max": 0.0}
    a = np.asarray(values)
    return {
        "median": round(float(np.median(a)), 4),
        "mean": round(float(a.mean()), 4),
        "p95": round(float(np.percentile(a, 95)), 4),
        "max": round(float(a.max()), 4),
    }


def _wrap_deg(angle: float) -> float:
    """Degrees wrapped to (-180, 180]."""
    return -((-angle + 180.0) % 360.0 - 180.0)


def cycle_record(plan: CyclePlan, start: np.ndarray, yaw: float, t: float) -> dict[str, Any]:
    """One plan.jsonl line: the chosen direction, every candidate's score, the predicted path."""
    decision = plan.decision
    if decision is None:
        raise ValueError("cycle_record: a walked plan cycle has a decision")
    chosen_bl = decision.heading - yaw
    return {
        "cycle": plan.cycle,
        "t": round(t, 4),
        "status": plan.status,
        "mode": plan.mode,
        "pose": {
            "x": round(float(start[0]), 4),
            "y": round(float(start[1]), 4),
            "yaw_deg": round(float(np.degrees(yaw)), 3),
        },
        "goal": [round(float(v), 4) for v in plan.goal],
        "direction_paper_deg": round(decision.paper_deg, 3),
        "direction_base_link_deg": round(_wrap_deg(float(np.degrees(chosen_bl))), 3),
        "distance_m": round(plan.distance_m, 4),
        "candidates": [
            {
                "paper_deg": round(float(c), 3),
                "base_link_deg": round(_wrap_deg(float(np.degrees(paper_deg_to_base_link(c)))), 3),
                "score": round(float(s), 6) if np.isfinite(s) else None,
                "feasible": bool(f),
                "target_direction": bool(g),
            }
            for c, s, f, g in zip(
                decision.candidates_deg,
                decision.scores,
                decision.feasible,
                decision.toward_goal,
                strict=True,
            )
        ],
        "predicted_path": [[round(float(x), 4), round(float(y), 4)] for x, y in plan.steps],
    }


def stop_record(stop: dict[str, Any], yaw: float) -> dict[str, Any]:
    """One plan.jsonl line of a cycle stopped because perception failed: it walks nothing."""
    return {
        "cycle": stop["cycle"],
        "t": round(float(stop["t"]), 4),
        "status": STOPPED,
        "reason": stop["reason"],
        "pose": {"x": round(stop["x"], 4), "y": round(stop["y"], 4),
                 "yaw_deg": round(float(np.degrees(yaw)), 3)},
        "direction_paper_deg": None,
        "direction_base_link_deg": None,
        "distance_m": 0.0,
        "candidates": [],
        "predicted_path": [],
    }  # fmt: skip


def summary(result: WalkResult, *, extra: dict[str, Any] | None = None) -> dict[str, Any]:
    """summary.json's content."""
    out: dict[str, Any] = {
        "scenario": result.scenario,
        "status": result.status,
        "reached": result.reached,
        "collided": result.collided,
        "min_clearance_m": round(float(result.min_clearance_m), 4),
        "cycles": len(result.plans),
        "path": [[round(float(x), 4), round(float(y), 4)] for x, y in result.path],
        "timing_ms": {
            "decision": _stats(result.decision_ms),
            "sensing": _stats(result.sensing_ms),
            "walking": _stats(result.walking_ms),
        },
    }
    if result.reason:
        out["reason"] = result.reason
    out["perception_stops"] = len(result.stops)
    if result.stops:
        reasons: dict[str, int] = {}
        for stop in result.stops:
            reasons[stop["reason"]] = reasons.get(stop["reason"], 0) + 1
        out["stop_reasons"] = reasons
    if result.perception is not None:
        out["perception"] = result.perception
    if extra:
        out.update(extra)
    return out


def write_walk(
    result: WalkResult, out_dir: Path, *, yaw: float, extra: dict[str, Any] | None = None
) -> dict[str, Any]:
    """Write plan.jsonl and summary.json into `out_dir`; returns the summary."""
    out_dir.mkdir(parents=True, exist_ok=True)
    stops = sorted(result.stops, key=lambda stop: stop["after"])
    with atomic_path(out_dir / "plan.jsonl") as tmp, tmp.open("w") as fh:
        t = 0.0
        for i, (plan, walked, start) in enumerate(
            zip(result.plans, result.walked, result.path[:-1], strict=True)
        ):
            while stops and stops[0]["after"] <= i:
                stop = stops.pop(0)
                fh.write(dumps(stop_record(stop, yaw)) + "\n")
                t = float(stop["t"]) + plan.step_s * plan.full_steps  # stood one plan cycle
            fh.write(dumps(cycle_record(plan, start, yaw, t)) + "\n")
            t = float(walked.times[-1])
        for stop in stops:  # stopped after the last walked cycle
            fh.write(dumps(stop_record(stop, yaw)) + "\n")
    content = summary(result, extra=extra)
    atomic_write_text(out_dir / "summary.json", dumps(content, indent=2) + "\n")
    return content
