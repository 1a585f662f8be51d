"""The paper's walking-direction optimiser (§3.2): eqs. (2)–(6), all candidates in one pass."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planning.angles import fold_to_half_plane, paper_deg_to_heading
from planning.config import PlannerConfig
from planning.geometry import as_circles, robot_circle_offsets


@dataclass(frozen=True)
class Decision:
    """One plan cycle's choice: the scored candidates and the winner."""

    status: str  # "ok" or "blocked" (every candidate breaks d_min, eq. 4 as a hard constraint)
    index: int  # winner's index into the candidate arrays (-1 when blocked)
    candidates_deg: NDArray[np.float64]  # paper convention, degrees
    headings: NDArray[np.float64]  # map frame, radians
    reach_m: NDArray[np.float64]  # |w_i| scaled: metres per plan cycle
    scores: NDArray[np.float64]  # eq. (6)
    feasible: NDArray[np.bool_]  # every look-ahead distance > d_min
    min_distance_m: NDArray[np.float64]  # smallest eq. (1) distance over the look-ahead
    toward_goal: NDArray[np.bool_]  # the candidate is u_T itself

    @property
    def heading(self) -> float:
        """Chosen map-frame heading (radians); NaN when blocked."""
        return float(self.headings[self.index]) if self.index >= 0 else float("nan")

    @property
    def paper_deg(self) -> float:
        """Chosen direction in the paper's convention (degrees); NaN when blocked."""
        return float(self.candidates_deg[self.index]) if self.index >= 0 else float("nan")


def target_direction(
    position: NDArray[np.float64], target: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Eq. (2): unit vector from the robot to the target."""
    delta = np.asarray(target, dtype=np.float64) - np.asarray(position, dtype=np.float64)
    norm = float(np.hypot(delta[0], delta[1]))
    if norm == 0.0:
        return np.array([0.0, 0.0])
    return delta / norm


def walking_capability(
    paper_deg: NDArray[np.float64], config: PlannerConfig
) -> NDArray[np.float64]:
    """|w(θ)| in metres per plan cycle (Fig. 6), backward directions mirrored onto forward ones."""
    table = np.asarray(config.walking_capability, dtype=np.float64)
    return np.interp(fold_to_half_plane(paper_deg), table[:, 0], table[:, 1])


def direction_term(
    dots: NDArray[np.float64], reach: NDArray[np.float64], kind: str
) -> NDArray[np.float64]:
    """Eq. (3). `dot`: 1/(1 + u_i·u_T) (reproduces Table 2); `printed`: 1/(1 + u_i·u_T·|w_i|)."""
    if kind == "printed":
        return 1.0 / np.maximum(1.0 + dots * reach, 1e-9)
    return 1.0 / np.maximum(1.0 + dots, 1e-9)


def penalty(d: NDArray[np.float64], d_min: float, d_max: float, kind: str) -> NDArray[np.float64]:
    """Eq. (5): 1 at or below d_min, 0 at or beyond d_max.

    `printed`: ½(1 + tanh(1/(d − d_min))) in between — ≥ 0.99999 everywhere, in effect a step at
    d_max. `graded`: a linear fall from 1 at d_min to 0 at d_max, the curve of Fig. 8.
    """
    if kind == "printed":
        with np.errstate(divide="ignore", over="ignore"):
            inside = 0.5 * (1.0 + np.tanh(1.0 / np.maximum(d - d_min, 1e-300)))
        return np.where(d <= d_min, 1.0, np.where(d < d_max, inside, 0.0))
    return np.clip((d_max - d) / (d_max - d_min), 0.0, 1.0)


def candidate_set(
    grid_deg: NDArray[np.float64], target_deg: float | None
) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """The pre-defined directions plus u_T (the paper's n + 1 candidates)."""
    if target_deg is None:
        return grid_deg, np.zeros(len(grid_deg), dtype=bool)
    candidates = np.append(grid_deg, target_deg)
    toward = np.zeros(len(candidates), dtype=bool)
    toward[-1] = True
    return candidates, toward


def relevant_obstacles(
    position: NDArray[np.float64],
    obstacles: NDArray[np.float64],
    reach: float,
    config: PlannerConfig,
    body: float | None = None,
) -> NDArray[np.float64]:
    """Obstacles one plan cycle can come within d_max of; the rest add nothing to eq. (6).
    `body`: the footprint's reach (`geometry.body_reach`), when known."""
    if len(obstacles) == 0:
        return obstacles
    if body is None:
        body = max(np.hypot(c.x, c.y) + c.r for c in config.robot_circles)
    speed = np.hypot(obstacles[:, 3], obstacles[:, 4]) if obstacles.shape[1] >= 5 else 0.0
    gap = np.hypot(obstacles[:, 0] - position[0], obstacles[:, 1] - position[1]) - obstacles[:, 2]
    return obstacles[gap < reach + body + config.d_max + speed * config.cycle_s]


@dataclass(frozen=True)
class _GridTable:
    """What `choose_direction` reads off a candidate grid, the config and the heading: the
    same every plan cycle (the robot keeps its heading), so worked out once."""

    config: PlannerConfig  # kept: its id is the cache key
    grid: NDArray[np.float64]  # paper degrees
    headings: NDArray[np.float64]
    units: NDArray[np.complex128]
    reach: NDArray[np.float64]  # scaled
    toward: NDArray[np.bool_]  # for the grid plus u_T
    capability: tuple[NDArray[np.float64], NDArray[np.float64]]  # |w(θ)|'s table
    steps: NDArray[np.float64]  # 1..n_T
    offsets: NDArray[np.complex128]
    radii: NDArray[np.float64]
    body: float
    # grid, headings, units, reach with a last slot for u_T
    with_slot: tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.complex128],
                     NDArray[np.float64]]  # fmt: skip


def _grid_table(
    config: PlannerConfig, grid_deg: NDArray[np.float64] | None, reach_scale: float, yaw: float
) -> _GridTable:
    """The `_GridTable` of a grid (None: the configured one), reach scale and heading."""
    key = (id(config), None if grid_deg is None else np.asarray(grid_deg).tobytes(),
           reach_scale, yaw)  # fmt: skip
    known = _TABLES.get(key)
    if known is not None and known.config is config:
        return known
    grid = np.asarray(config.candidates_deg if grid_deg is None else grid_deg, dtype=np.float64)
    headings = paper_deg_to_heading(grid, yaw)
    table = np.asarray(config.walking_capability, dtype=np.float64)
    offsets, radii = robot_circle_offsets(config, yaw)
    toward = np.zeros(len(grid) + 1, dtype=bool)
    toward[-1] = True
    made = _GridTable(
        config, grid, headings, np.exp(1j * headings),
        walking_capability(grid, config) * reach_scale, toward, (table[:, 0], table[:, 1]),
        np.arange(1, config.n_t + 1, dtype=np.float64), offsets, radii,
        max(float(np.hypot(c.x, c.y) + c.r) for c in config.robot_circles),
        (np.append(grid, 0.0), np.append(headings, 0.0), np.append(np.exp(1j * headings), 0j),
         np.append(walking_capability(grid, config) * reach_scale, 0.0)),
    )  # fmt: skip
    for array in (made.grid, made.headings, made.units, made.reach, made.toward, made.steps):
        array.flags.writeable = False  # shared by every decision's arrays
    if len(_TABLES) >= 256:  # headings and configs made on the fly (tests, sweeps)
        _TABLES.clear()
    _TABLES[key] = made
    return made


_TABLES: dict[tuple[int, bytes | None, float, float], _GridTable] = {}


def choose_direction(
    position: NDArray[np.float64],
    yaw: float,
    goal: NDArray[np.float64],
    obstacles: NDArray[np.float64],
    config: PlannerConfig,
    *,
    grid_deg: NDArray[np.float64] | None = None,
    reach_scale: float = 1.0,
    include_goal: bool | None = None,
) -> Decision:
    """Score every candidate direction by eq. (6) and pick the feasible minimum.

    `obstacles` is `(Q, 3)` x, y, r or `(Q, 5)` with velocities vx, vy (m/s), map frame; moving
    obstacles are predicted over the look-ahead. `grid_deg` overrides the configured candidates,
    `include_goal` the configured `include_target_direction`.
    """
    return choose_directions(position, yaw, goal, obstacles, config, grid_deg=grid_deg,
                             reach_scales=(reach_scale,), include_goal=include_goal)[0]  # fmt: skip


def choose_directions(
    position: NDArray[np.float64],
    yaw: float,
    goal: NDArray[np.float64],
    obstacles: NDArray[np.float64],
    config: PlannerConfig,
    *,
    grid_deg: NDArray[np.float64] | None = None,
    reach_scales: tuple[float, ...] = (1.0,),
    include_goal: bool | None = None,
) -> list[Decision]:
    """`choose_direction` at each of `reach_scales`, all candidates scored in one pass (each
    candidate's score is its own; obstacles relevant at the longest reach are scored for all,
    which adds nothing to the shorter ones' scores or feasibility)."""
    position = np.asarray(position, dtype=np.float64)
    dx, dy = float(goal[0]) - float(position[0]), float(goal[1]) - float(position[1])
    norm = math.hypot(dx, dy)
    u_t = (dx / norm, dy / norm) if norm != 0.0 else (0.0, 0.0)  # eq. (2)
    with_goal = config.include_target_direction if include_goal is None else include_goal
    sets = []
    for reach_scale in reach_scales:
        table = _grid_table(config, grid_deg, reach_scale, yaw)
        if with_goal and norm != 0.0:
            # u_T joins the grid (the paper's n + 1 candidates); scalars with `math`, as
            # `heading_to_paper_deg`, `paper_deg_to_heading` and `walking_capability` do.
            target_deg = math.degrees(math.atan2(u_t[1], u_t[0]) - yaw) + 90.0
            target_deg %= 360.0
            heading = yaw + math.radians(target_deg - 90.0)
            folded = 360.0 - target_deg if target_deg > 180.0 else target_deg
            # The grid's arrays with one slot more, copied and the slot filled (no np.append).
            candidates, headings = table.with_slot[0].copy(), table.with_slot[1].copy()
            units, reach = table.with_slot[2].copy(), table.with_slot[3].copy()
            candidates[-1], headings[-1] = target_deg, heading
            units[-1] = complex(math.cos(heading), math.sin(heading))
            reach[-1] = float(np.interp(folded, *table.capability)) * reach_scale
            toward = table.toward
        else:
            candidates, headings = table.grid, table.headings
            units, reach = table.units, table.reach
            toward = np.zeros(len(candidates), dtype=bool)
        if len(candidates) == 0:
            raise ValueError("no candidate directions: give grid_deg or include the goal direction")
        sets.append((candidates, headings, units, reach, toward))
    if len(sets) == 1:
        units, reach = sets[0][2], sets[0][3]
    else:
        units = np.concatenate([c[2] for c in sets])
        reach = np.concatenate([c[3] for c in sets])
    dots = units.real * u_t[0] + units.imag * u_t[1]
    scores = direction_term(dots, reach, config.direction_term)

    obstacles = as_circles(obstacles)
    near = relevant_obstacles(position, obstacles, float(reach.max()), config, table.body)
    k = len(units)
    if len(near) == 0:
        min_d = np.full(k, np.inf)
        feasible = np.ones(k, dtype=bool)
    else:
        steps = table.steps  # time-steps r = 1..n_T
        offsets, radii = table.offsets, table.radii
        # Robot circle centres at every candidate and time-step: (K, R, P).
        walked = (reach / config.n_t)[:, None] * steps[None, :] * units[:, None]
        centres = complex(position[0], position[1]) + walked[:, :, None] + offsets[None, None, :]
        # Obstacle centres at every time-step (constant velocity): (R, Q); static ones once.
        obs_c = near[:, 0] + 1j * near[:, 1]
        if near.shape[1] >= 5 and np.any(near[:, 3:5]):
            dt = config.cycle_s / config.n_t
            obs_c = obs_c[None, :] + (near[:, 3] + 1j * near[:, 4])[None, :] * (steps * dt)[:, None]
            diff = centres[:, :, :, None] - obs_c[None, :, None, :]
        else:
            diff = centres[:, :, :, None] - obs_c
        # Eq. (1) for every (candidate, time-step, robot circle, obstacle): one pass each.
        d = np.abs(diff)
        d -= radii[:, None]
        d -= near[:, 2]
        flat = d.reshape(k, -1)
        if config.penalty == "graded":
            # `penalty`'s graded fall, in place: a ufunc pass each, no temporaries.
            fall = config.d_max - flat
            fall /= config.d_max - config.d_min
            np.clip(fall, 0.0, 1.0, out=fall)
            scores = scores + fall.sum(axis=1)
        else:
            scores = scores + penalty(flat, config.d_min, config.d_max, config.penalty).sum(axis=1)
        min_d = flat.min(axis=1)
        feasible = min_d > config.d_min

    decisions = []
    first = 0
    for candidates, headings, _, reach_k, toward in sets:
        part = slice(first, first + len(candidates))
        first += len(candidates)
        ok = feasible[part]
        if not ok.any():
            index, status = -1, "blocked"
        else:
            index = int(np.argmin(np.where(ok, scores[part], np.inf)))
            status = "ok"
        decisions.append(Decision(status, index, candidates, headings, reach_k, scores[part],
                                  ok, min_d[part], toward))  # fmt: skip
    return decisions
