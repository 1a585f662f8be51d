"""Body planner eqs. (7)-(12), foothold planner eqs. (13)-(18), gait table, capability, config."""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from locomotion import (
    GaitTable,
    LocomotionConfig,
    LocomotionError,
    RobotModel,
    derive_capability,
    initial_state,
    max_body_step,
    paper_capability,
    plan_footholds,
    search_body_step,
    walk_cycle,
)
from locomotion.body_planner import step_is_feasible
from locomotion.stability import stability_margin, support_polygon
from octonav.config import ConfigError, preset_path, validate

SETTINGS = settings(
    max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
angles = st.floats(min_value=-math.pi, max_value=math.pi, allow_nan=False)


def _unit(angle: float) -> np.ndarray:
    return np.array([math.cos(angle), math.sin(angle)])


@SETTINGS
@given(direction=angles, warm_direction=angles, warm=st.floats(0.0, 0.6))
def test_closed_form_equals_discrete_search(
    model: RobotModel, direction: float, warm_direction: float, warm: float
) -> None:
    state = walk_cycle(model, initial_state(model), warm_direction, warm).state
    support = model.gait.stages[state.stage].support
    u = _unit(direction)
    closed = max_body_step(model, state.feet_xy, support, u)
    searched = search_body_step(model, state.feet_xy, support, u, resolution_m=1e-4)
    assert closed >= -1e-12  # the stance handed on is always feasible
    # The discrete search never finds a valid candidate beyond the closed form, nor falls short.
    assert searched <= closed + 1e-9 and closed - searched <= 1e-4 + 1e-9
    assert step_is_feasible(model, state.feet_xy, support, max(closed, 0.0) * u)[0]


@SETTINGS
@given(direction=angles)
def test_footholds_farthest_in_workspace_and_stable(model: RobotModel, direction: float) -> None:
    u = _unit(direction)
    stage = model.gait.stages[0]
    feet = plan_footholds(model, model.neutral_feet.copy(), stage.swing, stage.swing, u)
    rel = feet[stage.swing] - model.hips[stage.swing, :2]
    d = np.linalg.norm(rel, axis=1)
    assert np.all(d >= model.omega_min_m - 1e-9) and np.all(d <= model.omega_max_m + 1e-9)
    margin = stability_margin(support_polygon(feet[stage.swing]), model.cog_xy)
    assert margin >= model.stability_margin_m - 1e-9
    stride = (feet - model.neutral_feet)[stage.swing]
    assert np.all(stride @ u >= -1e-12)  # eq. (14): strides along alpha
    assert np.allclose(stride @ np.array([-u[1], u[0]]), 0.0, atol=1e-12)
    assert np.allclose(feet[stage.support], model.neutral_feet[stage.support])


def test_a_step_along_alpha_moves_the_body_along_alpha(model: RobotModel) -> None:
    for deg in range(0, 360, 30):
        u = _unit(math.radians(deg))
        motion = walk_cycle(model, initial_state(model), math.radians(deg), 0.2)
        assert np.allclose(motion.body_xy[-1], 0.2 * u, atol=1e-12)


def test_gait_table_tripod_stages(model: RobotModel) -> None:
    table = GaitTable.tripod(model.leg_names)
    names = np.array(model.leg_names)
    assert [s.name for s in table.stages] == ["WS-I", "WS-II"]
    assert set(names[table.stages[0].support]) == {"FRF", "MLF", "RRF"}
    assert set(names[table.stages[1].support]) == {"FLF", "MRF", "RLF"}
    assert np.array_equal(table.swing_phases, model.gait.swing_phases)
    assert table.phase(1, np.array([0.5]))[0] == pytest.approx(0.75)


def test_gait_table_rejects_impossible_gaits(model: RobotModel) -> None:
    all_swing = {leg: (0.0, 0.5) for leg in model.leg_names}
    with pytest.raises(LocomotionError, match="fewer than 3 supporting legs"):
        GaitTable.from_phases(all_swing, model.leg_names)
    spanning = {leg: (0.0, 0.5) for leg in ("FRF", "MLF", "RRF")} | {
        "FLF": (0.5, 1.0),
        "MRF": (0.5, 0.75),
        "RLF": (0.75, 1.0),
    }
    with pytest.raises(LocomotionError, match="exactly one stage"):
        GaitTable.from_phases(spanning, model.leg_names)


def test_derived_capability_sideways_slower_than_forward(model: RobotModel) -> None:
    two_stages = 2.0 * model.step_time_s  # steady walking: one stage of each tripod
    paper_deg, metres = derive_capability(model, plan_cycle_s=two_stages)
    assert paper_deg[0] == 0.0 and paper_deg[-1] == 180.0 and len(paper_deg) == 13
    # a longer plan cycle holds proportionally more steady steps
    _, longer = derive_capability(model, plan_cycle_s=1.5 * two_stages)
    assert np.allclose(longer, 1.5 * metres)
    forward = metres[paper_deg == 90.0][0]
    assert metres[0] < forward and metres[-1] < forward
    assert np.allclose(metres, metres[::-1], atol=1e-9)  # left-right symmetric robot
    assert forward == pytest.approx(float(paper_capability(np.array([90.0]))[0]), rel=0.1)
    assert np.allclose(
        paper_capability(np.array([0.0, 45.0, 90.0, 270.0])), [0.3, 0.525, 0.75, 0.75]
    )


def test_model_matches_the_papers_size(model: RobotModel) -> None:
    length, width = model.feet_span()
    assert length == pytest.approx(1.3, abs=1e-6) and width == pytest.approx(0.9, abs=1e-6)
    assert model.joint_names[:4] == ("FRF_p1", "FRF_p2", "FRF_p3", "FLF_p1")
    assert len(model.joint_names) == 18


def _section() -> dict:
    return yaml.safe_load(preset_path("octopus3", "robots").read_text())["locomotion"]


def test_config_loads_with_the_pipeline_loader() -> None:
    cfg = validate(LocomotionConfig, _section(), "octopus3.yaml")
    assert RobotModel.from_config(cfg).step_time_s == cfg.gait.step_time_s


@pytest.mark.parametrize(
    ("path", "value", "key"),
    [
        (("workspace", "omega_min_m"), 0.5, "workspace"),
        (("mechanism", "p1", "min"), 2.0, "mechanism.p1"),
        (("gait", "step_time_s"), -1.0, "gait.step_time_s"),
        (("gait", "stability_margin_m"), -0.01, "gait.stability_margin_m"),
        (("gait", "swing", "FRF"), [0.7, 0.2], "gait.swing"),
        (("hip_height_m",), "high", "hip_height_m"),
        (("gait", "foothold_reference"), "anywhere", "gait.foothold_reference"),
        (("legs", "XYZ"), {"hip_xy": [0, 0], "yaw_deg": 0}, "legs"),
        (("mechanism", "colour"), "red", "mechanism.colour"),
    ],
)
def test_config_errors_name_the_key(path: tuple[str, ...], value: object, key: str) -> None:
    data = _section()
    node = data
    for part in path[:-1]:
        node = node[part]
    node[path[-1]] = value
    with pytest.raises(ConfigError, match=rf"octopus3\.yaml: {key}"):
        validate(LocomotionConfig, data, "octopus3.yaml")


def test_config_is_frozen() -> None:
    cfg = LocomotionConfig.model_validate(_section())
    with pytest.raises(ValueError, match="frozen"):
        cfg.hip_height_m = 2.0  # type: ignore[misc]
