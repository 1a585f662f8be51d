"""Fail-safe motion: a plan cycle whose perception is not `ok` is `stopped`, never walked."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:  # `detect` wires perception only: planning is imported when a plan stops
    from planning import CyclePlan

STOPPED = "stopped"  # a plan cycle that stands still because its input cannot be trusted


def perception_failure(detection: Any) -> str | None:
    """Why a detection cannot be planned on (its status and message), or None when `ok`."""
    status = getattr(detection, "status", None)
    if status == "ok":
        return None
    message = getattr(detection, "message", "") or ""
    return f"perception {status}" + (f": {message}" if message else "")


def stopped_plan(
    config: Any, target: Any, reason: str, *, cycle: int = 0, mode: str = "direct"
) -> CyclePlan:
    """A plan cycle that does not walk: status `stopped`, no decision, no time-step.

    The navigator is not stepped: its cycle count, progress history and route stay as they
    were, so a robot that stood still is not judged to be circling or out of cycles.
    """
    from planning import CyclePlan

    return CyclePlan(
        cycle, STOPPED, mode, None, np.asarray(target, dtype=np.float64), np.zeros((0, 2)),
        config.cycle_s / config.n_t, reason=reason, full_steps=config.n_t,
    )  # fmt: skip


def navigator_stop(navigator: Any, config: Any, target: Any, reason: str) -> CyclePlan:
    """`stopped_plan` numbered like the navigator's cycles (any navigator, or a baseline)."""
    cycle = int(getattr(navigator, "cycle", 0))
    return stopped_plan(
        config, target, reason, cycle=cycle, mode=getattr(navigator, "mode", "direct")
    )


__all__ = ["STOPPED", "navigator_stop", "perception_failure", "stopped_plan"]
