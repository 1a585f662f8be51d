"""Artificial potential field (Khatib, IJRR 1986): walk down the gradient of U_att + U_rep.

Attraction: F_att = k_att·(p_goal − p), conic (constant magnitude k_att·d*) beyond d*.
Repulsion from every obstacle whose eq. (1) clearance ρ to the nearest robot circle is below
ρ0: F_rep = k_rep·(1/ρ − 1/ρ0)/ρ²·n̂, n̂ pointing from the obstacle to that robot circle.
The heading is F's direction; the step is the walking capability in it. The field's local
minima (a dead end facing the target) are this planner's known failure.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planning.baselines.base import BaselineNavigator
from planning.geometry import robot_circle_offsets


@dataclass
class PotentialField(BaselineNavigator):
    """Gradient descent on an attractive + repulsive potential, one heading per plan cycle."""

    name: str = "apf"
    k_att: float = 1.0  # 1/s² scale of the attraction (only ratios matter)
    conic_m: float = 1.0  # d*: beyond this the attraction stops growing
    k_rep: float = 0.005  # m³ scale of the repulsion
    rho0_m: float = 0.4  # influence distance of an obstacle (clearance, m)

    def force(
        self, position: NDArray[np.float64], yaw: float, obstacles: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """−∇U at the robot: attraction plus repulsions (2,)."""
        delta = self.target - position
        distance = float(np.hypot(*delta))
        force = self.k_att * delta * (1.0 if distance <= self.conic_m else self.conic_m / distance)
        if len(obstacles) == 0:
            return force
        offsets, radii = robot_circle_offsets(self.config, yaw)
        centres = complex(position[0], position[1]) + offsets  # robot circles (P,)
        obs = obstacles[:, 0] + 1j * obstacles[:, 1]
        away = centres[:, None] - obs[None, :]  # (P, Q) obstacle → robot circle
        gap = np.abs(away) - radii[:, None] - obstacles[None, :, 2]  # eq. (1)
        nearest = np.argmin(gap, axis=0)  # the robot circle each obstacle pushes
        q = np.arange(len(obstacles))
        rho = np.maximum(gap[nearest, q], 1e-3)
        unit = away[nearest, q] / np.maximum(np.abs(away[nearest, q]), 1e-9)
        mag = np.where(
            rho < self.rho0_m, self.k_rep * (1.0 / rho - 1.0 / self.rho0_m) / rho**2, 0.0
        )
        push = (mag * unit).sum()
        return force + np.array([push.real, push.imag])

    def heading(
        self, position: NDArray[np.float64], yaw: float, obstacles: NDArray[np.float64]
    ) -> tuple[float, float] | None:
        """The force's direction, full speed (the walking capability sets the step)."""
        f = self.force(position, yaw, obstacles)
        if float(np.hypot(*f)) < 1e-9:
            return None  # a stationary point of the potential
        return float(np.arctan2(f[1], f[0])), 1.0
