"""Walking capability |w(theta)|: metres one plan cycle covers per paper direction."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from locomotion.body_planner import max_body_step
from locomotion.gait import GaitState
from locomotion.model import RobotModel
from locomotion.walk import initial_state, plan_steps

Array = NDArray[np.float64]


def paper_capability(paper_deg: Array) -> Array:
    """What the paper's Table 2 reveals: |w| = 0.75 - 0.005 |theta - 90 deg| m per plan cycle."""
    theta = np.asarray(paper_deg, dtype=float)
    folded = np.abs(((theta + 180.0) % 360.0) - 180.0)  # backward directions mirror forward ones
    return 0.75 - 0.005 * np.abs(folded - 90.0)


def steady_step(model: RobotModel, direction: Array, *, warmup_steps: int = 6) -> float:
    """Longest step (m) the gait repeats in steady walking along unit `direction`.

    Walks `warmup_steps` maximal steps from the neutral stance (eqs. 7-18 greedily) and returns
    the smallest of the last two, which covers both tripods.
    """
    state: GaitState = initial_state(model)
    lengths = []
    for _ in range(warmup_steps):
        support = model.gait.stages[state.stage % len(model.gait.stages)].support
        length = max(max_body_step(model, state.feet_xy, support, direction), 0.0)
        plans = plan_steps(model, state, direction, [length])
        if plans is None:  # the step is the planner's own maximum: infeasible is a bug
            raise RuntimeError(f"derive_capability: warm-up step {length:.3f} m infeasible")
        state = GaitState(feet_xy=plans[0].end_feet_xy, stage=state.stage + 1)
        lengths.append(length)
    return float(min(lengths[-2:]))


def derive_capability(
    model: RobotModel, *, plan_cycle_s: float, step_deg: float = 15.0
) -> tuple[Array, Array]:
    """(paper_deg (K,), metres (K,)): |w(theta)| per plan cycle for theta = 0, step_deg, ..., 180.

    Paper directions: 0 = right, 90 = forward, 180 = left (base_link angle = theta - 90 deg).
    One plan cycle (the planner's `cycle_s`, s) holds plan_cycle_s / step_time_s steady steps.
    """
    paper_deg = np.arange(0.0, 180.0 + 1e-9, step_deg)
    steps_per_cycle = plan_cycle_s / model.step_time_s
    metres = np.empty_like(paper_deg)
    for i, theta in enumerate(paper_deg):
        heading = math.radians(theta - 90.0)
        u = np.array([math.cos(heading), math.sin(heading)])
        metres[i] = steps_per_cycle * steady_step(model, u)
    return paper_deg, metres
