"""Moving obstacles: predicted over this cycle and a stand after it; wait, sidestep or back off."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from planning.config import PlannerConfig
from planning.direction import Decision, choose_directions
from planning.geometry import body_reach, min_gap, robot_circle_offsets

# Slower than this (m/s) an obstacle counts as static: the route goes around it.
STATIC_MPS = 0.02


def split_movers(obstacles: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(static, moving) obstacles of a `(Q, 3)` or `(Q, 5)` array."""
    if obstacles.shape[1] < 5 or len(obstacles) == 0:
        return obstacles, obstacles[:0]
    moving = np.hypot(obstacles[:, 3], obstacles[:, 4]) > STATIC_MPS
    return obstacles[~moving], obstacles[moving]


def mover_gap(
    walks: NDArray[np.float64], movers: NDArray[np.float64], yaw: float, config: PlannerConfig
) -> NDArray[np.float64]:
    """Smallest eq. (1) distance to the movers of each walk `(K, n_t, 2)`, then standing.

    Movers go on at constant velocity; the robot walks this cycle, then stands at its end
    for `navigator.mover_stand_cycles` more. One cycle is what it can count on before it
    decides again; more is the time it needs to get out of a mover's way: a mover faster than
    the robot's sidestep (0.08 m/s) that comes up along its lane cannot be escaped within one
    cycle of seeing it.
    """
    dt = config.cycle_s / config.n_t
    standing = config.navigator.mover_stand_cycles * config.n_t
    stand = np.repeat(walks[:, -1:, :], standing, axis=1)
    both = np.concatenate([walks, stand], axis=1)  # (K, n_t + standing, 2)
    times = dt * np.arange(1, config.n_t + standing + 1, dtype=np.float64)
    return min_gap(both, times, movers, config, yaw)


def candidate_walks(
    position: NDArray[np.float64], decision: Decision, config: PlannerConfig, cycles: int = 1
) -> NDArray[np.float64]:
    """Every candidate's time-step positions over `cycles` cycles `(K, cycles n_t, 2)`."""
    steps = np.arange(1, cycles * config.n_t + 1, dtype=np.float64) / config.n_t
    reach = decision.reach_m[:, None] * steps[None, :]
    return np.stack(
        [
            position[0] + reach * np.cos(decision.headings)[:, None],
            position[1] + reach * np.sin(decision.headings)[:, None],
        ],
        axis=-1,
    )


def safe_choice(
    position: NDArray[np.float64],
    yaw: float,
    decision: Decision,
    movers: NDArray[np.float64],
    config: PlannerConfig,
    gap: NDArray[np.float64] | None = None,
) -> Decision | None:
    """The best-scoring feasible candidate of `decision` that keeps d_min from the movers
    (`gap`: its candidates' `mover_gap`, when known)."""
    if gap is None:
        gap = mover_gap(candidate_walks(position, decision, config), movers, yaw, config)
    usable = decision.feasible & (gap > config.d_min)
    if not usable.any():
        return None
    index = int(np.argmin(np.where(usable, decision.scores, np.inf)))
    return replace(decision, index=index, status="ok")


def evade(
    position: NDArray[np.float64],
    yaw: float,
    goal: NDArray[np.float64],
    static: NDArray[np.float64],
    movers: NDArray[np.float64],
    config: PlannerConfig,
    full_circle: NDArray[np.float64],
    fallback: Callable[[], Decision],
    known: Decision | None = None,
    known_gap: NDArray[np.float64] | None = None,
) -> tuple[Decision, bool]:
    """Wait, sidestep or back off: the best-scoring way that keeps d_min from the movers.

    Every direction of `full_circle` at full and half reach (d_min kept from the static
    obstacles) is given its smallest distance to the movers over this cycle and the stand
    after it, or, when better, over walking on the same way (backing out of a mover's lane
    can take more than a cycle). Of those that keep d_min the objective's best is taken,
    else the one with the most room; standing still wins when it keeps as much room. The
    second value is True for standing still (then the decision is only what `fallback`
    gives when nothing else keeps d_min). `known`: the full circle's decision at full reach
    toward `goal` over `static`, when the caller has it, and `known_gap` its candidates'
    `mover_gap`.
    """
    best: tuple[float, Decision, bool] | None = None
    stand = np.repeat(position[None, None, :], config.n_t, axis=1)
    standing_gap = float(mover_gap(stand, movers, yaw, config)[0])
    # Both reaches' decisions in one pass (the full one reused where the caller has it).
    scales = (0.5,) if known is not None else (1.0, 0.5)
    decisions = choose_directions(position, yaw, goal, static, config, grid_deg=full_circle,
                                  reach_scales=scales)  # fmt: skip
    if known is not None:
        decisions.insert(0, known)
    decisions = [d for d in decisions if d.status == "ok"]
    if decisions:
        # Both reaches' candidates in one pass (each candidate's gaps are its own).
        both = replace(
            decisions[0],
            headings=np.concatenate([d.headings for d in decisions]),
            reach_m=np.concatenate([d.reach_m for d in decisions]),
            feasible=np.concatenate([d.feasible for d in decisions]),
        )
        if known_gap is not None and decisions[0] is known:
            rest = replace(
                both,
                headings=both.headings[len(known_gap) :],
                reach_m=both.reach_m[len(known_gap) :],
            )
            gaps = np.concatenate([
                known_gap, mover_gap(candidate_walks(position, rest, config), movers, yaw, config)
            ])  # fmt: skip
        else:
            gaps = mover_gap(candidate_walks(position, both, config), movers, yaw, config)
        gaps = np.maximum(gaps, _keep_walking_gap(position, yaw, both, static, movers, config))
        gaps = np.where(both.feasible, gaps, -np.inf)
        first = 0
        for decision in decisions:
            gap = gaps[first : first + len(decision.headings)]
            first += len(decision.headings)
            safe = gap > config.d_min
            # Among the ways that keep d_min, the one the objective likes best; else the most
            # room.
            k = int(np.argmin(np.where(safe, decision.scores, np.inf) if safe.any() else -gap))
            if best is None or _roomier(float(gap[k]), best[0], config.d_min):
                best = (float(gap[k]), replace(decision, index=k), False)
    if best is None or standing_gap >= min(best[0], config.d_max):
        # Standing is as good as moving (or nothing else keeps d_min): wait.
        return (best[1] if best is not None else fallback()), True
    return best[1], False


def _roomier(gap: float, than: float, d_min: float) -> bool:
    """A way that keeps d_min beats one that does not; between two alike, more room wins."""
    return (gap > d_min, gap) > (than > d_min, than)


def _keep_walking_gap(
    position: NDArray[np.float64],
    yaw: float,
    decision: Decision,
    static: NDArray[np.float64],
    movers: NDArray[np.float64],
    config: PlannerConfig,
) -> NDArray[np.float64]:
    """Each candidate's smallest distance to the movers when it is walked on and on.

    Over the horizon (this cycle and the stand cycles) time-step by time-step; after it, the
    closest approach of the two straight-line motions. A mover that gains on the robot along
    its way closes in after the horizon: that is a race the robot loses, not an escape.
    -inf where the horizon's walk comes within d_min of a static obstacle, and for the
    candidates `decision` already found infeasible (their first cycle does).
    """
    out = np.full(len(decision.headings), -np.inf)
    ok = np.nonzero(decision.feasible)[0]
    if len(ok) == 0:
        return out
    cycles = 1 + config.navigator.mover_stand_cycles
    walks = candidate_walks(position, decision, config, cycles)[ok]
    times = config.cycle_s / config.n_t * np.arange(1, walks.shape[1] + 1, dtype=np.float64)
    gap = min_gap(walks, times, movers, config, yaw)
    # Closest approach after the horizon: relative position p and velocity w per (walk,
    # robot circle, mover); tau = -p.w / |w|^2 clipped at 0 (complex numbers as 2-vectors).
    offsets, radii = robot_circle_offsets(config, yaw)
    end = (walks[:, -1, 0] + 1j * walks[:, -1, 1])[:, None, None] + offsets[None, :, None]
    moved = movers[:, 0] + 1j * movers[:, 1] + (movers[:, 3] + 1j * movers[:, 4]) * times[-1]
    p = end - moved[None, None, :]
    robot_v = decision.reach_m[ok] / config.cycle_s * np.exp(1j * decision.headings[ok])  # m/s
    w = robot_v[:, None, None] - (movers[:, 3] + 1j * movers[:, 4])[None, None, :]
    tau = np.clip(-(p * np.conj(w)).real / np.maximum(np.abs(w) ** 2, 1e-12), 0.0, None)
    approach = np.abs(p + w * tau) - radii[None, :, None] - movers[None, None, :, 2]
    gap = np.minimum(gap, approach.min(axis=(1, 2)))
    # Static obstacles: the first cycle's time-steps are the ones `decision` checked (its
    # feasible candidates keep d_min there); the cycles after it against the obstacles they
    # can come within d_min of (the same answer as testing all: a 30 m view holds many more).
    far = float(decision.reach_m.max()) * cycles + body_reach(config) + config.d_min
    ahead = np.hypot(static[:, 0] - position[0], static[:, 1] - position[1]) - static[:, 2]
    near = static[ahead <= far]
    out[ok] = np.where(_static_clear(walks[:, config.n_t :], near, config, yaw), gap, -np.inf)
    return out


def _static_clear(
    walks: NDArray[np.float64],
    static: NDArray[np.float64],
    config: PlannerConfig,
    yaw: float,
) -> NDArray[np.bool_]:
    """Whether each straight walk `(K, S, 2)` keeps d_min from the static obstacles at every
    time-step: `min_gap`'s answer. A robot circle's continuous path is a segment; where the
    segment keeps d_min from an obstacle so does every time-step on it, so only the walks
    whose segment does not are checked step by step."""
    if len(static) == 0 or walks.shape[1] == 0:
        return np.ones(len(walks), dtype=bool)
    offsets, radii = robot_circle_offsets(config, yaw)
    start = walks[:, 0, 0] + 1j * walks[:, 0, 1]  # the first time-step ...
    end = walks[:, -1, 0] + 1j * walks[:, -1, 1]  # ... to the last, along a straight line
    seg = (end - start)[:, None, None]
    a = start[:, None, None] + offsets[None, :, None]  # (K, P, Q)
    o = (static[:, 0] + 1j * static[:, 1])[None, None, :]
    u = np.clip(((o - a) * np.conj(seg)).real / np.maximum(np.abs(seg) ** 2, 1e-18), 0.0, 1.0)
    d = np.abs(a + u * seg - o) - radii[None, :, None] - static[None, None, :, 2]
    clear = d.min(axis=(1, 2)) > config.d_min
    doubt = np.nonzero(~clear)[0]
    if len(doubt):
        clear[doubt] = min_gap(walks[doubt], None, static, config, yaw) > config.d_min
    return clear
