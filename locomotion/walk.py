"""One plan cycle through the gait: equal tripod steps along a direction, sampled at 1 kHz."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from locomotion.body_planner import max_body_step
from locomotion.errors import LocomotionError
from locomotion.footholds import plan_footholds
from locomotion.gait import GaitState
from locomotion.kinematics import check_speeds, check_strokes, inverse_kinematics
from locomotion.model import RobotModel
from locomotion.stability import edge_lines, stability_margin, support_polygon
from locomotion.swing import cycloid, semi_ellipse

Array = NDArray[np.float64]

MAX_STEPS = 64  # per plan cycle
_TOL = 1e-9  # m


@dataclass(frozen=True, eq=False)
class StepPlan:
    """One walking stage: who supports, the body displacement and where the swinging feet land."""

    stage: int
    support: NDArray[np.bool_]  # (6,)
    start_feet_xy: Array  # (6, 2) body frame at the step's start, m
    end_feet_xy: Array  # (6, 2) body frame at the step's end, m
    displacement: Array  # (2,) body displacement in the step-start frame, m


@dataclass(frozen=True, eq=False)
class StepMotion:
    """One step sampled: times, body xy, feet (step-start ground frame), joints."""

    times: Array  # (T,)
    body_xy: Array  # (T, 2)
    feet: Array  # (T, 6, 3) ground frame at the step start (z = 0 on the ground)
    joints: Array  # (T, 6, 3)
    margin: float


@dataclass(frozen=True, eq=False)
class CycleMotion:
    """A walked plan cycle, in the cycle's start base_link frame (heading kept)."""

    times: Array  # (T,) s from the cycle start
    body_xy: Array  # (T, 2) m
    joints: Array  # (T, 18) prismatic lengths, m
    joint_names: tuple[str, ...]
    state: GaitState  # the stance at the end
    gait_steps: int
    min_stability_margin_m: float
    feet: Array  # (T, 6, 3) foot positions, ground frame (z up from the ground), m
    support: NDArray[np.bool_]  # (T, 6) True where the foot supports


def initial_state(model: RobotModel) -> GaitState:
    """Standing on the neutral footholds, about to walk WS-I."""
    return GaitState(feet_xy=model.neutral_feet.copy(), stage=0)


def plan_steps(
    model: RobotModel, state: GaitState, direction: Array, lengths: list[float]
) -> list[StepPlan] | None:
    """Plan steps of the given lengths along `direction`; None if one exceeds eqs. (7)-(12)."""
    feet = state.feet_xy.copy()
    plans = []
    n_stages = len(model.gait.stages)
    for k, length in enumerate(lengths):
        stage = (state.stage + k) % n_stages
        support = model.gait.stages[stage].support
        if length > 0.0 and max_body_step(model, feet, support, direction) < length - _TOL:
            return None
        shift = length * direction
        end = feet - shift  # every foot seen from the end body position
        swing = ~support
        if swing.any():
            next_support = model.gait.stages[(stage + 1) % n_stages].support
            end = plan_footholds(model, end, swing, next_support, direction)
        plans.append(StepPlan(stage, support, feet, end, shift))
        feet = end
    return plans


def _choose_steps(
    model: RobotModel, state: GaitState, direction: Array, distance: float
) -> list[StepPlan]:
    """Fewest equal steps covering `distance`, optionally after one stepping-in-place stage."""
    for total in range(1, MAX_STEPS + 1):
        plans = plan_steps(model, state, direction, [distance / total] * total)
        if plans is None and total > 1:  # re-place the swinging feet first, then walk
            plans = plan_steps(
                model, state, direction, [0.0] + [distance / (total - 1)] * (total - 1)
            )
        if plans is not None:
            return plans
    raise LocomotionError(
        f"cannot walk {distance:.3f} m along "
        f"{math.degrees(math.atan2(direction[1], direction[0])):.1f} deg "
        f"within {MAX_STEPS} steps from this stance"
    )


def sample_step(model: RobotModel, plan: StepPlan, duration_s: float, t0: float) -> StepMotion:
    """Sample one step at the control rate (end point excluded) and solve the 18 joint lengths."""
    n = max(1, round(duration_s * model.rate_hz))
    frac = np.arange(n) / n
    body = cycloid(frac)[:, None] * plan.displacement  # (T, 2), m
    feet = np.empty((n, 6, 3))
    feet[:, :, :2] = plan.start_feet_xy  # support feet stay put on the ground
    feet[:, :, 2] = 0.0
    for leg in np.flatnonzero(~plan.support):
        landing = plan.end_feet_xy[leg] + plan.displacement  # in the step-start ground frame
        start = plan.start_feet_xy[leg][None]
        feet[:, leg] = semi_ellipse(start, landing[None], model.lift_height_m, frac)[:, 0]
    times = t0 + frac * duration_s
    feet_b = feet - np.array([0.0, 0.0, model.hip_height_m])
    feet_b[..., :2] -= body[:, None, :]
    joints = inverse_kinematics(model, model.feet_in_leg_frames(feet_b))
    check_strokes(model, joints, times)
    # Eq. (9) at every sample: distance of the CoG to each support edge is affine in body xy.
    normals, offsets = edge_lines(support_polygon(plan.start_feet_xy[plan.support]))
    margin = float(((model.cog_xy + body) @ normals.T + offsets).min())
    return StepMotion(frac * duration_s, body, feet, joints, margin)


def _end_joints(model: RobotModel, feet_xy: Array) -> Array:
    """Joint lengths (1, 6, 3) standing on footholds (6, 2) of the body frame."""
    feet_b = np.column_stack([feet_xy, np.full(6, -model.hip_height_m)])
    return inverse_kinematics(model, model.feet_in_leg_frames(feet_b[None]))


def walk_cycle(
    model: RobotModel,
    state: GaitState,
    direction_rad: float,
    distance_m: float,
    *,
    rate_hz: float = 1000.0,
) -> CycleMotion:
    """Walk exactly `distance_m` along `direction_rad` (base_link: 0 forward, CCW) by gait steps."""
    if not (math.isfinite(direction_rad) and math.isfinite(distance_m)) or distance_m < 0.0:
        raise LocomotionError(
            f"walk_cycle needs a finite direction and distance >= 0 "
            f"(got direction_rad={direction_rad}, distance_m={distance_m})"
        )
    if not rate_hz > 0.0:
        raise LocomotionError(f"rate_hz must be positive, got {rate_hz}")
    if rate_hz != model.rate_hz:
        model = _with_rate(model, rate_hz)
    u = np.array([math.cos(direction_rad), math.sin(direction_rad)])
    plans = _choose_steps(model, state, u, distance_m) if distance_m > 0.0 else []
    pieces_t, pieces_body, pieces_feet, pieces_joints, pieces_support = [], [], [], [], []
    origin, t0, margins = np.zeros(2), 0.0, []
    for plan in plans:
        duration = model.step_time_s
        for _ in range(8):  # stretch the step until no actuator exceeds its speed limit
            step = sample_step(model, plan, duration, t0)
            end = _end_joints(model, plan.end_feet_xy)
            peak = _peak_speed(step.joints, end, 1.0 / model.rate_hz)
            if peak <= model.max_speed_m_s:
                break
            duration = math.ceil(duration * peak / model.max_speed_m_s * 1.02 * 100) / 100
        else:  # still too fast after stretching: name the joint and the time
            check_speeds(
                model,
                np.concatenate([step.joints, end]),
                np.append(t0 + step.times, t0 + duration),
            )
        pieces_t.append(t0 + step.times)
        pieces_body.append(origin + step.body_xy)
        feet = step.feet.copy()
        feet[..., :2] += origin
        pieces_feet.append(feet)
        pieces_joints.append(step.joints)
        pieces_support.append(np.broadcast_to(plan.support, (len(step.times), 6)))
        margins.append(step.margin)
        origin, t0 = origin + plan.displacement, t0 + duration
    final_feet = plans[-1].end_feet_xy if plans else state.feet_xy
    feet_end = np.column_stack([final_feet + origin, np.zeros(6)])
    pieces_t.append(np.array([t0]))
    pieces_body.append(origin[None])
    pieces_feet.append(feet_end[None])
    pieces_joints.append(_end_joints(model, final_feet))
    pieces_support.append(np.ones((1, 6), dtype=bool))
    check_strokes(model, pieces_joints[-1], pieces_t[-1])  # the steps were checked as sampled
    times = np.concatenate(pieces_t)
    joints = np.concatenate(pieces_joints)
    if not margins:
        support = model.gait.stages[state.stage % len(model.gait.stages)].support
        polygon = support_polygon(state.feet_xy[support])
        margins.append(float(stability_margin(polygon, model.cog_xy)))
    stage = (state.stage + len(plans)) % len(model.gait.stages)
    return CycleMotion(
        times=times,
        body_xy=np.concatenate(pieces_body),
        joints=joints.reshape(len(times), 18),
        joint_names=model.joint_names,
        state=GaitState(feet_xy=final_feet.copy(), stage=stage),
        gait_steps=len(plans),
        min_stability_margin_m=float(min(margins)),
        feet=np.concatenate(pieces_feet),
        support=np.concatenate(pieces_support),
    )


def _peak_speed(joints: Array, end: Array, dt: float) -> float:
    """Largest joint speed (m/s) over a step's samples and on to its end point."""
    path = np.concatenate([joints, end])
    return float(np.abs(np.diff(path, axis=0)).max() / dt)


def _with_rate(model: RobotModel, rate_hz: float) -> RobotModel:
    """The same model sampled at another control rate."""
    from dataclasses import replace

    return replace(model, rate_hz=rate_hz)
