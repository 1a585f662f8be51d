"""Circles + pose + target → walking direction: the paper's §3 optimiser and a navigator."""

from planning.angles import (
    base_link_to_paper_deg,
    heading_to_paper_deg,
    paper_deg_to_base_link,
    paper_deg_to_heading,
)
from planning.config import NavigatorConfig, PlannerConfig, RobotCircle
from planning.direction import (
    Decision,
    choose_direction,
    penalty,
    target_direction,
    walking_capability,
)
from planning.geometry import circle_distance, min_clearance
from planning.navigator import (
    BLOCKED,
    CIRCLING,
    MAX_CYCLES,
    REACHED,
    TERMINAL,
    WALKING,
    CyclePlan,
    Navigator,
)

__all__ = [
    "BLOCKED",
    "CIRCLING",
    "MAX_CYCLES",
    "REACHED",
    "TERMINAL",
    "WALKING",
    "CyclePlan",
    "Decision",
    "NavigatorConfig",
    "Navigator",
    "PlannerConfig",
    "RobotCircle",
    "base_link_to_paper_deg",
    "choose_direction",
    "circle_distance",
    "heading_to_paper_deg",
    "min_clearance",
    "paper_deg_to_base_link",
    "paper_deg_to_heading",
    "penalty",
    "target_direction",
    "walking_capability",
]
