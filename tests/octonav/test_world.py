"""The simulated world: terrain heights, obstacle meshes, moving obstacles and truth."""

from __future__ import annotations

import numpy as np
import pytest

from octonav.sim.scenario import Box, Cylinder, Wall, load_scenario
from octonav.sim.world import GROUND_ID, NO_HIT, Terrain, World, WorldError, build_world


def test_sloped_and_rough_ground() -> None:
    sloped = World(
        terrain=Terrain(kind="sloped", slope_deg=10.0, slope_axis=(0.0, 1.0)), obstacles=[]
    )
    hit = sloped.cast(np.array([0.0, 3.0, 5.0]), np.array([[0.0, 0.0, -1.0]]))
    assert hit.t_hit[0] == pytest.approx(5.0 - 3.0 * np.tan(np.radians(10.0)), abs=1e-4)
    rough = Terrain(kind="rough", extent=(-5.0, 5.0, -5.0, 5.0))
    z = rough.height(*np.meshgrid(np.linspace(-4, 4, 50), np.linspace(-4, 4, 50)))
    assert 0.005 < z.std() < 0.02 and np.abs(z).max() < 0.05
    world = World(terrain=rough, obstacles=[])
    hit = world.cast(np.array([1.23, -0.7, 2.0]), np.array([[0.0, 0.0, -1.0]]))
    assert hit.t_hit[0] == pytest.approx(2.0 - float(rough.height(1.23, -0.7)), abs=2e-3)


def test_shapes_and_moving_obstacle() -> None:
    obstacles = [
        Cylinder(x=3.0, y=0.0, r=0.2, vx=0.0, vy=0.5),
        Box(shape="box", x=0.0, y=3.0, yaw_deg=0.0, size=(1.0, 0.4, 0.8)),
        Wall(shape="wall", start=(-3.0, -2.0), end=(-3.0, 2.0), thickness=0.2),
    ]
    world = World(terrain=Terrain(), obstacles=obstacles)
    origin = np.array([0.0, 0.0, 0.5])
    rays = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, -1.0, -0.2]])
    hit = world.cast(origin, rays, t=0.0)
    assert hit.obstacle.tolist() == [0, 1, 2, GROUND_ID]
    assert hit.t_hit[:3] == pytest.approx([2.8, 2.8, 2.9], abs=1e-3)
    later = world.cast(origin, rays[:1], t=2.0)  # the cylinder moved 1 m along +y
    assert later.obstacle[0] == NO_HIT or later.obstacle[0] == GROUND_ID
    assert world.truth_at(2.0)[0]["y"] == pytest.approx(1.0)
    with pytest.raises(WorldError):
        world.cast(origin, np.array([[np.nan, 0.0, 0.0]]))


def test_build_world_from_scenario() -> None:
    scenario = load_scenario("experiment1")
    world = build_world(scenario)
    truth = world.truth_at(0.0)
    assert [(o["x"], o["y"], o["r"]) for o in truth] == [
        (c[0], c[1], c[2]) for c in scenario.circles_at(0.0)
    ]
