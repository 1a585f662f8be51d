"""Live's CPU priority: the receiver and the plan ahead of other work on a loaded machine.

On a shared 2-core machine a normal-priority live loop waits its turn behind every other
runnable process (a busy neighbour, other sessions' jobs): its p99 latency becomes the
scheduler's, hundreds of ms. A robot's control loop runs real-time instead (what ROS 2's
real-time guides do): `SCHED_RR` at a low real-time priority preempts ordinary processes the
moment a scan completes, and the kernel's real-time throttling (`sched_rt_runtime_us`, 95 %
by default) keeps the machine responsive even if the loop spun. The policy is set on the
thread that starts the run, before the receiver (thread or process) is made: both inherit it;
the odometry worker sets its own low priority (`octonav.runs.odometry`).
"""

from __future__ import annotations

import contextlib
import logging
import os
from collections.abc import Iterator
from typing import Any

log = logging.getLogger(__name__)

PRIORITIES = ("auto", "realtime", "high", "normal")
RT_PRIORITY = 10  # low among real-time priorities (the kernel's own threads use 50 and up)
HIGH_NICE = -10  # `high`: ahead of ordinary processes of the same session, not real-time


class PriorityError(ValueError):
    """A priority this process may not take (`--priority realtime` without the permission)."""


def _policy_name(policy: int) -> str:
    names = {getattr(os, n, None): n for n in ("SCHED_OTHER", "SCHED_RR", "SCHED_FIFO",
                                                "SCHED_BATCH", "SCHED_IDLE")}  # fmt: skip
    return names.get(policy, str(policy))


def describe() -> dict[str, Any]:
    """The calling thread's policy, real-time priority and niceness (live.json's `scheduling`)."""
    if not hasattr(os, "sched_getscheduler"):
        return {"policy": "unknown", "rt_priority": 0, "nice": 0}
    policy = os.sched_getscheduler(0)
    return {"policy": _policy_name(policy), "rt_priority": os.sched_getparam(0).sched_priority,
            "nice": os.getpriority(os.PRIO_PROCESS, 0)}  # fmt: skip


def _realtime() -> str:
    os.sched_setscheduler(0, os.SCHED_RR, os.sched_param(RT_PRIORITY))
    return "realtime"


def _high() -> str:
    os.setpriority(os.PRIO_PROCESS, 0, min(HIGH_NICE, os.getpriority(os.PRIO_PROCESS, 0)))
    return "high"


@contextlib.contextmanager
def live_priority(kind: str) -> Iterator[dict[str, Any]]:
    """Run the block at priority `kind`; yields what was obtained (`describe()` + `granted`).

    `auto`: real-time where permitted, else `high`, else `normal` (said once in the log);
    `realtime` and `high` raise PriorityError when not permitted. The thread's policy and
    niceness are restored afterwards (a benchmark starts its next sender from it).
    """
    if kind not in PRIORITIES:
        raise PriorityError(f"--priority must be one of {', '.join(PRIORITIES)}, not {kind!r}")
    saved = _save()
    granted, why = "normal", ""
    if kind != "normal" and saved is not None:
        steps = {"auto": (_realtime, _high), "realtime": (_realtime,), "high": (_high,)}[kind]
        for step in steps:
            try:
                granted = step()
                break
            except (OSError, AttributeError) as exc:
                why = f"{step.__name__.strip('_')}: {exc}"
        else:
            if kind != "auto":
                raise PriorityError(
                    f"--priority {kind}: not permitted here ({why}); it needs root, "
                    "CAP_SYS_NICE or an rtprio/nice limit (limits.conf); use --priority normal"
                )
            log.warning("live runs at normal priority (%s): latency depends on the load", why)
    try:
        yield {"requested": kind, "granted": granted, **describe()}
    finally:
        _restore(saved)


def _save() -> tuple[int, int, int] | None:
    if not hasattr(os, "sched_getscheduler"):
        return None
    return (os.sched_getscheduler(0), os.sched_getparam(0).sched_priority,
            os.getpriority(os.PRIO_PROCESS, 0))  # fmt: skip


def _restore(saved: tuple[int, int, int] | None) -> None:
    if saved is None:
        return
    policy, priority, nice = saved
    with contextlib.suppress(OSError):
        os.sched_setscheduler(0, policy, os.sched_param(priority))
    with contextlib.suppress(OSError):
        os.setpriority(os.PRIO_PROCESS, 0, nice)


def take(granted: str) -> None:
    """Take the level a run was granted (`realtime`, `high`), in a process of that run (its
    receiver); a level that cannot be taken leaves the process as it is."""
    steps = {"realtime": _realtime, "high": _high}
    if granted in steps:
        with contextlib.suppress(OSError, AttributeError):
            steps[granted]()


def ordinary(nice: int = 0) -> None:
    """Make the calling process an ordinary one at niceness ≥ `nice` (a child of a real-time
    run that must not be real-time, such as the odometry worker)."""
    if hasattr(os, "sched_setscheduler") and os.sched_getscheduler(0) != os.SCHED_OTHER:
        with contextlib.suppress(OSError):
            os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    with contextlib.suppress(OSError):
        os.setpriority(os.PRIO_PROCESS, 0, max(nice, os.getpriority(os.PRIO_PROCESS, 0)))


__all__ = ["PRIORITIES", "PriorityError", "describe", "live_priority", "ordinary", "take"]
