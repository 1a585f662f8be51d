"""Foothold planner, eqs. (13)-(18): the farthest footholds along alpha for the swinging legs."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from locomotion.errors import LocomotionError
from locomotion.stability import stability_margin, support_polygon
from locomotion.workspace import farthest_in_annulus

if TYPE_CHECKING:
    from locomotion.model import RobotModel

Array = NDArray[np.float64]


def plan_footholds(
    model: RobotModel,
    feet_end_xy: Array,
    swing: NDArray[np.bool_],
    next_support: NDArray[np.bool_],
    direction: Array,
    *,
    shrink_steps: int = 50,
) -> Array:
    """Footholds (6, 2) in the body frame at the step's end, P_B(T_S) at the origin.

    `feet_end_xy` holds every foot where it is at the step's end (swinging feet where they took
    off, seen from the end body position). Each swinging foot lands at q_i + tau_i * u, where q_i is
    its neutral foothold (`foothold_reference: neutral`) or its take-off point (`start`, eq. 14
    literally), with tau_i the farthest the annulus allows (eqs. 16-18, objective eq. 13). If the
    CoG would then sit less than delta_S inside the next support polygon (eq. 15), all strides are
    shrunk together (the paper's discrete search) until it does.
    """
    u = np.asarray(direction, dtype=float)
    base = model.neutral_feet if model.foothold_reference == "neutral" else feet_end_xy
    q = base[swing]
    rel = q - model.hips[swing, :2]
    tau = farthest_in_annulus(rel, u, model.omega_min_m, model.omega_max_m)  # (n_swing,), m
    if not np.all(np.isfinite(tau)):
        bad = [model.leg_names[i] for i in np.flatnonzero(swing)[~np.isfinite(tau)]]
        raise LocomotionError(f"no foothold in the workspace along the direction for {bad}")
    feet = feet_end_xy.copy()
    for scale in np.linspace(1.0, 0.0, shrink_steps + 1):
        feet[swing] = q + (scale * tau)[:, None] * u
        polygon = support_polygon(feet[next_support])
        if stability_margin(polygon, model.cog_xy) >= model.stability_margin_m - 1e-12:
            return feet
    raise LocomotionError(
        "no footholds keep the centre of gravity delta_S inside the next support polygon (eq. 15)"
    )
