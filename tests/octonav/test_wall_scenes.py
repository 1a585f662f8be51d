"""Walls, L and U shapes raycast by the simulator for the Kinect and the VLP-16: circles hug."""

from __future__ import annotations

import numpy as np
import pytest

from octonav.evaluation.cover import inside_any, point_cover
from tests.octonav.wall_scenes import SimFrame, sim_frame, walls

MODES = ("kinect", "vlp16")
# A 1.4 m corridor along x (inner faces at y = ±0.7); an L (a wall across the view, one along
# it); a U-shaped niche 1.3 m wide and 1 m deep, its opening at x = 2.2 facing the sensor.
CORRIDOR = walls(((0.5, 0.75), (6.0, 0.75)), ((0.5, -0.75), (6.0, -0.75)))
L_SHAPE = walls(((3.0, -1.5), (3.0, 1.0)), ((3.0, 1.0), (1.5, 1.0)))
U_NICHE = walls(
    ((3.2, -0.65), (3.2, 0.65)), ((2.2, 0.65), (3.2, 0.65)), ((2.2, -0.65), (3.2, -0.65))
)
SCENES = {"corridor": CORRIDOR, "L": L_SHAPE, "U": U_NICHE}


@pytest.fixture(scope="module")
def frames() -> dict[tuple[str, str], SimFrame]:
    return {(s, m): sim_frame(obs, m) for s, obs in SCENES.items() for m in MODES}


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("scene", list(SCENES))
def test_circles_cover_the_walls_and_not_the_floor(frames, scene: str, mode: str) -> None:
    frame = frames[scene, mode]
    circles = frame.detection.circles
    assert frame.detection.status == "ok" and len(circles) > 0
    cover = point_cover(circles, frame.truth_xy("ground"), frame.truth_xy("obstacle"),
                        bulge_m=frame.max_bulge_m)  # fmt: skip
    assert cover.objects is not None and cover.objects >= 0.95, cover
    # Ground points inside a circle beyond the bulge allowance: free floor swallowed.
    assert cover.ground_beyond_bulge is not None and cover.ground_beyond_bulge <= 0.02, cover
    # Every obstacle-labelled point of the frame is inside a circle (the cover guarantee).
    labelled = frame.xyz[frame.detection.labels == 2, :2]
    assert inside_any(circles, labelled).all()


@pytest.mark.parametrize("mode", MODES)
def test_corridor_keeps_its_width(frames, mode: str) -> None:
    circles = frames["corridor", mode].detection.circles
    ahead = circles[(circles[:, 0] > 1.0) & (circles[:, 0] < 3.5)]
    left, right = ahead[ahead[:, 1] > 0], ahead[ahead[:, 1] < 0]
    assert len(left) and len(right)
    free = (left[:, 1] - left[:, 2]).min() - (right[:, 1] + right[:, 2]).max()
    assert free >= 1.2, free


@pytest.mark.parametrize("mode", MODES)
def test_l_shape_is_a_chain_along_both_arms(frames, mode: str) -> None:
    circles = frames["L", mode].detection.circles
    across = circles[np.abs(circles[:, 0] - 3.0) < 0.2]  # the arm across the view
    along = circles[np.abs(circles[:, 1] - 1.0) < 0.2]  # the arm along it
    assert len(across) >= 5 and len(along) >= 3
    # The inside of the corner stays free: no circle reaches 0.25 m into it.
    corner = np.array([[2.75, 0.75], [2.5, 0.5], [2.0, 0.6]])
    assert not inside_any(circles, corner).any()


@pytest.mark.parametrize("mode", MODES)
def test_u_niche_keeps_its_opening(frames, mode: str) -> None:
    circles = frames["U", mode].detection.circles
    # The niche's floor and its opening (x = 2.2) are not covered...
    inside = np.array([[2.7, 0.0], [2.2, 0.0], [2.4, 0.4], [2.4, -0.4], [3.0, 0.3], [3.0, -0.3]])
    assert not inside_any(circles, inside).any()
    # ...and its free width between the side walls' circles stays ≥ 1.2 − 2 × 0.1 m.
    side = circles[(circles[:, 0] > 2.3) & (circles[:, 0] < 3.0)]
    left, right = side[side[:, 1] > 0], side[side[:, 1] < 0]
    assert len(left) and len(right)
    assert (left[:, 1] - left[:, 2]).min() - (right[:, 1] + right[:, 2]).max() >= 1.0
