"""Baselines to compare the paper's planner with: VFH+, a potential field, follow-the-gap.

Each uses the paper's robot model (the envelope circles of eq. 1) and walking capability (Fig. 6),
decides once per plan cycle and is stepped like `planning.Navigator`:
`nav.step(position_xy, yaw, obstacles) -> CyclePlan`.
"""

from planning.baselines.apf import PotentialField
from planning.baselines.base import BaselineNavigator
from planning.baselines.gap import FollowTheGap
from planning.baselines.vfh import VfhPlus

BASELINES: dict[str, type[BaselineNavigator]] = {
    "vfh+": VfhPlus,
    "apf": PotentialField,
    "ftg": FollowTheGap,
}

__all__ = ["BASELINES", "BaselineNavigator", "FollowTheGap", "PotentialField", "VfhPlus"]
