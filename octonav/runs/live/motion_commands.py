"""The commands a live run issues to the robot: walk, stop (zero velocity) and resume."""

from __future__ import annotations

import logging
import time
from typing import Any

log = logging.getLogger("octonav.runs.live")


def command_record(command: str, *, source: str, reason: str, **fields: Any) -> dict[str, Any]:
    """One `commands.jsonl` line; `stop` carries zero velocity (stand on the current support)."""
    record: dict[str, Any] = {"time": time.time(), "command": command, "source": source,
                              "reason": reason}  # fmt: skip
    if command == "stop":
        record["velocity"] = {"vx": 0.0, "vy": 0.0, "yaw_rate": 0.0}
    record.update(fields)
    return record


def plan_command(plan_line: dict[str, Any]) -> dict[str, Any]:
    """The command a plan cycle issues: walk along its direction, or stop when it cannot."""
    direction = plan_line["direction_base_link_rad"]
    distance = plan_line["distance_m"] or 0.0
    if direction is None or distance <= 0.0:
        status, why = plan_line["status"], plan_line.get("reason") or ""
        return command_record(
            "stop", source="perception" if status == "stopped" else "planner",
            reason=f"planner status {status}" + (f": {why}" if why else ""),
            cycle=plan_line["cycle"], stamp=plan_line["stamp"],
        )  # fmt: skip
    return command_record(
        "walk", source="planner", reason=f"plan cycle {plan_line['cycle']}",
        cycle=plan_line["cycle"], stamp=plan_line["stamp"], direction_rad=direction,
        distance_m=distance, gait_steps=plan_line["gait_steps"],
    )  # fmt: skip


def log_command(record: dict[str, Any]) -> None:
    """Log a stop/resume at WARNING/INFO, walks at DEBUG."""
    text = f"{record['command']} ({record['source']}: {record['reason']})"
    if record["command"] == "stop":
        log.warning("%s", text)
    elif record["command"] == "resume":
        log.info("%s", text)
    else:
        log.debug("%s", text)
