"""The paper's experiments walked with ideal perception: Table 2 reproduced, d_min kept."""

from __future__ import annotations

import numpy as np
import pytest

from octonav.config import load_robot
from octonav.runs.closed_loop import run_closed_loop
from octonav.sim.scenario import load_scenario

ROBOT = load_robot()


def test_experiment1_reproduces_table2() -> None:
    scenario = load_scenario("experiment1")
    result = run_closed_loop(scenario, ROBOT)
    assert result.status == "reached"
    table2 = np.array(scenario.reference_path)
    assert len(result.path) - 1 == len(table2) == 13
    errors = np.hypot(*(result.path[1:] - table2).T)
    # Tolerance from PAPER-FACTS.md: RMS <= 5 mm, max <= 10 mm.
    assert float(np.sqrt(np.mean(errors**2))) <= 0.005
    assert float(errors.max()) <= 0.010
    assert result.min_clearance_m > ROBOT.planner.d_min
    assert all(plan.mode == "direct" for plan in result.plans)  # the navigator never had to step in


def test_printed_formulas_do_not_reproduce_table2() -> None:
    # The printed eq. (3) and eq. (5) give a different walk: the readings in PLANNER-NOTES matter.
    scenario = load_scenario("experiment1")
    planner = ROBOT.planner.model_copy(update={"penalty": "printed", "direction_term": "printed"})
    result = run_closed_loop(scenario, ROBOT.model_copy(update={"planner": planner}))
    table2 = np.array(scenario.reference_path)
    n = min(len(table2), len(result.path) - 1)
    errors = np.hypot(*(result.path[1 : n + 1] - table2[:n]).T)
    assert float(errors.max()) > 0.05


def test_experiment2_first_cycle_is_lateral_then_reaches() -> None:
    result = run_closed_loop(load_scenario("experiment2"), ROBOT)
    first = result.path[1] - result.path[0]
    assert abs(first[0]) > 2.0 * abs(first[1])  # sideways (map x) more than twice forward (map y)
    assert result.status == "reached"
    assert result.min_clearance_m > ROBOT.planner.d_min


@pytest.mark.parametrize("name", ["experiment3", "experiment4"])
def test_moving_chair_and_rods_are_avoided(name: str) -> None:
    result = run_closed_loop(load_scenario(name), ROBOT)
    assert result.status == "reached"
    assert result.min_clearance_m > ROBOT.planner.d_min
