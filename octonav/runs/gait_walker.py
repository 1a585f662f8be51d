"""Walk each plan cycle by tripod gait steps (paper §4), collecting the 18 joint lengths."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from locomotion import GaitState, RobotModel, initial_state, walk_cycle
from octonav.config import RobotConfig
from octonav.runs.closed_loop import WalkedCycle
from planning import CyclePlan

# Clearance is checked against the truth every this many 1 ms samples (and at each cycle's end).
_CLEARANCE_EVERY = 20


@dataclass
class GaitWalker:
    """A closed-loop walker: the body moves by gait steps, not by teleporting."""

    model: RobotModel
    state: GaitState
    times: list[NDArray[np.float64]] = field(default_factory=list)
    joints: list[NDArray[np.float64]] = field(default_factory=list)
    gait_steps: int = 0
    min_stability_margin_m: float = float("inf")

    @classmethod
    def for_robot(cls, robot: RobotConfig) -> GaitWalker:
        """A walker standing on the robot's neutral footholds."""
        if robot.locomotion is None:
            raise ValueError(f"robot '{robot.name}' has no locomotion section")
        model = RobotModel.from_config(robot.locomotion)
        return cls(model=model, state=initial_state(model))

    def __call__(self, plan: CyclePlan, x: float, y: float, yaw: float, t: float) -> WalkedCycle:
        """Walk the plan's distance along its direction; positions in the map frame."""
        if plan.decision is None:
            raise ValueError("gait walker: a plan cycle to walk has a decision")
        direction = plan.decision.heading - yaw  # base_link direction (heading is kept)
        motion = walk_cycle(self.model, self.state, direction, plan.distance_m)
        self.state = motion.state
        self.gait_steps += motion.gait_steps
        self.min_stability_margin_m = min(
            self.min_stability_margin_m, motion.min_stability_margin_m
        )
        self.times.append(t + motion.times)
        self.joints.append(motion.joints)
        rot = np.array([[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]])
        body = motion.body_xy @ rot.T + np.array([x, y])
        keep = np.unique(np.r_[np.arange(0, len(body), _CLEARANCE_EVERY), len(body) - 1])
        return WalkedCycle(
            positions=body[keep],
            times=t + motion.times[keep],
            extras={"gait_steps": motion.gait_steps},
        )

    def joint_table(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """All samples so far: times (T,) and the 18 lengths (T, 18)."""
        if not self.times:
            return np.zeros(0), np.zeros((0, len(self.model.joint_names)))
        # Each cycle starts where the previous one ended: drop the repeated boundary sample.
        times = [self.times[0]] + [t[1:] for t in self.times[1:]]
        joints = [self.joints[0]] + [q[1:] for q in self.joints[1:]]
        return np.concatenate(times), np.vstack(joints)
