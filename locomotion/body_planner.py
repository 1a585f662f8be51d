"""Body motion planner, eqs. (7)-(12): the farthest body displacement along alpha in one step."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from locomotion.stability import max_travel_inside, stability_margin, support_polygon
from locomotion.workspace import in_annulus, max_travel_in_annulus

if TYPE_CHECKING:
    from locomotion.model import RobotModel

Array = NDArray[np.float64]


def max_body_step(
    model: RobotModel, feet_xy: Array, support: NDArray[np.bool_], direction: Array
) -> float:
    """Closed form of eqs. (7)-(12): max d(P_B(0), P_B(T_S)) along unit `direction` (m).

    The body translates by t*u with the supporting feet fixed on the ground, so in the body frame
    each foot moves by -t*u (eqs. 10-12: it must stay in its annulus along the whole way, which is
    not convex) while the CoG projection moves by +t*u relative to the support polygon (eq. 9:
    linear in t, so the bound is a ratio per edge). Returns -inf if the start is already infeasible.
    """
    u = np.asarray(direction, dtype=float)
    rel = feet_xy[support] - model.hips[support, :2]
    t_ws = max_travel_in_annulus(rel, -u, model.omega_min_m, model.omega_max_m).min()
    polygon = support_polygon(feet_xy[support])
    t_stab = max_travel_inside(polygon, model.cog_xy, u, model.stability_margin_m)
    return float(min(t_ws, t_stab))


def step_is_feasible(
    model: RobotModel, feet_xy: Array, support: NDArray[np.bool_], displacement: Array
) -> NDArray[np.bool_]:
    """Eqs. (9)-(12) at body displacements (N, 2): CoG margin >= delta_S and feet in the annulus."""
    d = np.atleast_2d(displacement)
    polygon = support_polygon(feet_xy[support])
    stable = stability_margin(polygon, model.cog_xy + d) >= model.stability_margin_m - 1e-12
    rel = feet_xy[support][None, :, :] - d[:, None, :] - model.hips[support, :2][None]
    reach = in_annulus(rel, model.omega_min_m, model.omega_max_m).all(axis=1)
    return stable & reach


def search_body_step(
    model: RobotModel,
    feet_xy: Array,
    support: NDArray[np.bool_],
    direction: Array,
    *,
    resolution_m: float = 0.001,
    reach_m: float | None = None,
) -> float:
    """The paper's discrete search (Fig. 11): candidates every `resolution_m` along alpha.

    A candidate is valid when it and every candidate before it satisfy eqs. (9)-(12), so the body
    never passes through an infeasible position on its way. Returns the farthest valid one (m).
    """
    u = np.asarray(direction, dtype=float)
    reach = 2.0 * model.omega_max_m if reach_m is None else reach_m
    candidates = np.arange(0.0, reach + resolution_m, resolution_m)
    valid = step_is_feasible(model, feet_xy, support, candidates[:, None] * u)
    if not valid[0]:
        return -np.inf
    first_bad = np.argmin(valid) if not valid.all() else len(valid)
    return float(candidates[first_bad - 1])
