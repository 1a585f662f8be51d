"""The closed loop through `octonav live`: simulated VLP-16 packets in, live's commands walked.

Each test runs `octonav live` as a process (KISS-ICP odometry in its worker, the default) and the
simulator in this one, in real time (live's clock is the host's): the robot reaches the target,
or stops on a featureless floor.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from octonav.sim.live_loop import TRUTH, run_live_loop
from octonav.sim.scenario import load_scenario
from tests.octonav.test_live_support import LIVE_KEYS

# Live's pose against the simulated truth once the robot stands at the end: at most 2 % of the
# distance walked + 5 cm (14 runs on the shared 2-core machine: 0.8–7.4 cm over ~3.5 m; the
# same walk offline, every scan registered in the foreground: 1.7 cm). The background worker
# registers the newest scan only, so on a busy machine live plans on a pose some scans old.
FINAL_ERROR = (0.02, 0.05)
# Per plan cycle while walking, the error is mostly the pose's age (speed × lag): reported in
# loop.json's cycle_errors_m (median 1–10 cm, max 0.6 m under load 8), not bounded here.


@pytest.mark.slow
def test_live_walks_the_pillar_yard_to_its_target(tmp_path: Path) -> None:
    """walking → reached; the pose follows the truth; every registration counted."""
    scenario = load_scenario("pillar-yard")
    out = tmp_path / "loop"
    result = run_live_loop(scenario, out, timeout_s=90.0)
    live = json.loads((out / "live.json").read_text())
    assert set(live) == LIVE_KEYS and live == result.live
    assert result.reached and not result.timed_out and live["status"] == "reached"
    assert live["error"] is None and live["state"] == "ended"
    # Status as live.json said it while the loop polled it, and per plan cycle.
    assert result.statuses[:2] == ["waiting", "walking"] and result.statuses[-1] == "reached"
    # A busy machine leaves the pose some scans old: live can say reached short of the target,
    # walk on, overshoot and come back (circling: live.json's blocked) before it settles. It is
    # never stopped: odometry and perception hold throughout.
    assert set(result.statuses) <= {"waiting", "walking", "reached", "blocked"}
    assert result.plan_statuses[-2:] == ["reached"] * 2  # said again on a fresh, standing pose
    assert result.plan_statuses[:4] == ["walking"] * 4
    assert set(result.plan_statuses) <= {"walking", "reached", "circling"}
    assert live["perception_stops"] == 0  # (a starved receiver may trip the watchdog: resumed)
    # Odometry: KISS-ICP placed the scans (never failed), counted in live.json.
    odometry = live["odometry"]
    assert odometry["source"] == "lidar" and odometry["failures"] == 0
    # Each scan registered or left out (the worker busy: newest wins); one may be in flight.
    registered, left_out = odometry["scans_registered"], odometry["scans_left_out"]
    assert live["scans_processed"] - 1 <= registered + left_out <= live["scans_processed"]
    assert registered >= 30
    assert live["pose"]["source"] == "lidar"
    # The simulated robot walked the commands to the target ...
    target = np.array(scenario.target)
    truth = np.array([result.final_truth["x"], result.final_truth["y"]])
    distance = float(np.hypot(*truth))
    assert distance > 3.0 and result.robot["walks"] >= 4 and result.robot["gait_steps"] >= 8
    bound = FINAL_ERROR[0] * result.walked_m + FINAL_ERROR[1]
    assert float(np.hypot(*(truth - target))) <= 0.1 + bound  # live's tolerance + its error
    # ... and live knew where it was: the final pose and each plan cycle's.
    assert result.final_error_m is not None and result.final_error_m <= bound
    assert abs(live["pose"]["yaw"]) < math.radians(1.0)
    assert live["distance_to_target_m"] <= 0.1
    assert len(result.cycle_errors_m) == len(result.plan_statuses)
    # The first plan cycle comes before any walk: odom is the first scan registered, and the
    # pose is the newest registration of the standing robot (that scan's, or a later one when
    # the worker got two in before the first plan): the origin up to registration noise.
    assert result.cycle_errors_m[0] <= 0.02
    # The last plan cycle came after the robot had stood a plan cycle: its pose is fresh.
    assert result.cycle_errors_m[-1] <= bound
    assert result.time_to_reach_s is not None and 10.0 < result.time_to_reach_s < 90.0
    assert json.loads((out / TRUTH).read_text())["reached"] is True


def test_live_stops_on_a_featureless_floor(tmp_path: Path) -> None:
    """No structure to register against: odometry fails, live says stopped, the robot stands."""
    out = tmp_path / "loop"
    result = run_live_loop(load_scenario("flat-floor"), out, timeout_s=20.0, until=("stopped",))
    live = result.live
    assert not result.timed_out and live["status"] == "stopped" and not result.reached
    odometry = live["odometry"]
    assert odometry["scans_registered"] == 0 and odometry["failures"] >= 1
    assert "featureless" in odometry["last_failure"]
    assert "stopped" in result.plan_statuses and result.plan_statuses[-1] == "stopped"
    assert live["perception_stops"] >= 1 and result.robot["stops"] >= 1
    commands = [json.loads(line) for line in (out / "commands.jsonl").read_text().splitlines()]
    stops = [c for c in commands if c["command"] == "stop" and c["source"] == "perception"]
    assert stops and "odometry failed" in stops[0]["reason"]
    # No plan before the worker's first answer (the robot waits), so no walk at all: the first
    # command is the stop, and the robot never left its start.
    assert "walk" not in [c["command"] for c in commands]
    assert commands[0]["command"] == "stop" and "odometry failed" in commands[0]["reason"]
    assert result.robot["walks"] == 0 and result.statuses[0] == "waiting"
    xy = np.array([[row["x"], row["y"]] for row in result.truth])
    np.testing.assert_array_equal(xy, np.zeros_like(xy))


def test_simulate_live_bad_input_is_one_line_exit_2(tmp_path: Path) -> None:
    """`simulate --live` with a file as --out, or an unusable --foxglove: exit 2, one line."""
    from typer.testing import CliRunner

    from octonav.cli import app

    afile = tmp_path / "taken"
    afile.write_text("x")
    for extra, words in (([], "must be a folder"), (["--foxglove", "host:port"], "[HOST:]PORT")):
        out = afile if not extra else tmp_path / "loop"
        result = CliRunner().invoke(app, ["simulate", "pillar-yard", "--live", "--out", str(out),
                                          *extra])  # fmt: skip
        assert result.exit_code == 2, result.output
        assert words in result.output and len(result.output.strip().splitlines()) <= 2
    assert not (tmp_path / "loop").exists()
