"""Live's CPU priority: what `--priority` obtains, that it is inherited by the threads live makes,
restored afterwards, never passed on to the odometry worker; bad values are one-line errors."""

from __future__ import annotations

import os
import threading

import pytest
from typer.testing import CliRunner

from octonav.runs.live.scheduling import PriorityError, describe, live_priority, ordinary


def _may_realtime() -> bool:
    try:
        os.sched_setscheduler(0, os.SCHED_RR, os.sched_param(1))
    except OSError:
        return False
    os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    return True


def test_auto_takes_what_it_may_and_restores() -> None:
    before, permitted = describe(), _may_realtime()
    with live_priority("auto") as got:
        assert got["requested"] == "auto"
        assert got["granted"] in ("realtime", "high", "normal")
        now = describe()
        assert now["policy"] == got["policy"]
        if got["granted"] == "realtime":
            assert now["policy"] == "SCHED_RR" and now["rt_priority"] >= 1
        elif got["granted"] == "high":
            assert now["nice"] < 0
        assert (got["granted"] == "realtime") == permitted  # real-time whenever permitted
        seen: list[dict[str, object]] = []
        thread = threading.Thread(target=lambda: seen.append(describe()))
        thread.start()
        thread.join()
        assert seen[0]["policy"] == now["policy"]  # a receiver thread made now inherits it
    assert describe() == before


def test_normal_changes_nothing() -> None:
    before = describe()
    with live_priority("normal") as got:
        assert got["granted"] == "normal" and describe() == before


def test_unknown_priority_is_refused() -> None:
    with pytest.raises(PriorityError, match="--priority must be one of"):
        with live_priority("urgent"):
            pass


def test_explicit_realtime_without_permission_is_an_error() -> None:
    if _may_realtime():
        with live_priority("realtime") as got:
            assert got["granted"] == "realtime" and describe()["policy"] == "SCHED_RR"
    else:
        with pytest.raises(PriorityError, match="not permitted"):
            with live_priority("realtime"):
                pass


def test_ordinary_drops_real_time_and_only_raises_niceness() -> None:
    """What the odometry worker does first: a real-time run's policy is not inherited by it."""
    result: list[dict[str, object]] = []

    def child() -> None:  # a thread stands in for the process: both are tasks to the kernel
        with live_priority("auto"):
            ordinary(10)
            result.append(describe())

    thread = threading.Thread(target=child)
    thread.start()
    thread.join()
    assert result[0]["policy"] == "SCHED_OTHER"
    assert int(result[0]["nice"]) >= 10  # type: ignore[call-overload]


def test_cli_refuses_an_unknown_priority(tmp_path: object) -> None:
    from octonav.cli import app

    result = CliRunner().invoke(
        app,
        [
            "live",
            "--velodyne",
            "udp://127.0.0.1:0",
            "--target",
            "1",
            "0",
            "--priority",
            "urgent",
            "--out",
            str(tmp_path),
        ],
    )
    assert result.exit_code == 2
    assert "--priority must be one of auto, realtime, high, normal" in result.output
