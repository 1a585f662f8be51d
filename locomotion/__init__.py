"""Locomotion (paper §4): walking direction -> tripod gait -> foot paths -> 18 joint lengths."""

from locomotion.body_planner import max_body_step, search_body_step
from locomotion.capability import derive_capability, paper_capability
from locomotion.config import LEG_NAMES, LocomotionConfig
from locomotion.errors import LocomotionError, UnreachableError
from locomotion.footholds import plan_footholds
from locomotion.gait import GaitState, GaitTable, Stage
from locomotion.kinematics import forward_kinematics, inverse_kinematics
from locomotion.model import RobotModel
from locomotion.walk import CycleMotion, initial_state, walk_cycle

__all__ = [
    "LEG_NAMES",
    "CycleMotion",
    "GaitState",
    "GaitTable",
    "LocomotionConfig",
    "LocomotionError",
    "RobotModel",
    "Stage",
    "UnreachableError",
    "derive_capability",
    "forward_kinematics",
    "initial_state",
    "inverse_kinematics",
    "max_body_step",
    "paper_capability",
    "plan_footholds",
    "search_body_step",
    "walk_cycle",
]
