"""Live under faults: a receiver that dies keeps every output; SIGKILL leaves readable files."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time
from pathlib import Path

import pytest

from octonav.runs.live import LiveError
from octonav.runs.live.outputs import COMMANDS, OBSTACLES, PLAN, SUMMARY, read_jsonl
from octonav.runs.live.receiver import ScanAssembler
from tests.octonav.test_live_cli import OCTONAV, free_port, wait_for_port
from tests.octonav.test_live_support import REAL_BAG, LiveThread, Sender, packets_of


def _wait(predicate, timeout: float = 60.0) -> None:  # noqa: ANN001
    deadline = time.monotonic() + timeout
    while not predicate():
        assert time.monotonic() < deadline, "timed out"
        time.sleep(0.05)


def _children(pid: int) -> list[int]:
    """Processes whose parent is `pid` (Linux /proc)."""
    found = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:  # ended meanwhile
            continue
        if int(fields[1]) == pid:
            found.append(int(stat.parent.name))
    return found


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"  # a zombie has ended (its new parent reaps it)


def _lines(path: Path) -> int:
    return sum(1 for _ in read_jsonl(path)) if path.is_file() else 0


def test_receiver_failure_sends_stop_keeps_outputs(
    shared_data: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The defect: `receiver failed …` left an empty folder and no stop. Now: stop, files kept."""
    packets = packets_of(str(shared_data / REAL_BAG))
    feed = ScanAssembler.feed
    armed = {"on": False}

    def failing_feed(self: ScanAssembler, data: bytes, wall: float, now: float):  # noqa: ANN202
        if armed["on"]:
            raise RuntimeError("decoder state corrupted")
        return feed(self, data, wall, now)

    monkeypatch.setattr(ScanAssembler, "feed", failing_feed)
    live = LiveThread(tmp_path, duration_s=None).start()
    sender = Sender(live.endpoint, lambda: packets)
    _wait(lambda: _lines(tmp_path / OBSTACLES) >= 2)
    armed["on"] = True
    live.thread.join(30.0)
    sender.stop()
    assert isinstance(live.error, LiveError) and "receiver failed" in str(live.error)
    assert _lines(tmp_path / OBSTACLES) >= 2
    commands = list(read_jsonl(tmp_path / COMMANDS))
    last = commands[-1]
    assert last["command"] == "stop" and last["source"] == "error"
    assert last["velocity"] == {"vx": 0.0, "vy": 0.0, "yaw_rate": 0.0}
    summary = json.loads((tmp_path / SUMMARY).read_text())
    assert summary["state"] == "failed" and "decoder state corrupted" in summary["error"]
    assert summary["scans_processed"] == _lines(tmp_path / OBSTACLES)
    assert not list(tmp_path.glob(".*"))  # nothing left under a temporary name


def test_sigkill_leaves_readable_outputs(shared_data: Path, tmp_path: Path) -> None:
    """The defect: after SIGKILL only hidden `.part` files remained. Now the lines are there."""
    port = free_port()
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[2])}
    live = subprocess.Popen(
        [*OCTONAV, "live", "--velodyne", f"udp://127.0.0.1:{port}", "--target", "5", "0",
         "--out", str(tmp_path), "--quiet"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        env=env,
    )  # fmt: skip
    sender = None
    try:
        wait_for_port(port, timeout=60.0)
        from octonav.runs.live import Endpoint

        packets = packets_of(str(shared_data / REAL_BAG))
        sender = Sender(Endpoint("127.0.0.1", port), lambda: packets)
        _wait(lambda: _lines(tmp_path / PLAN) >= 1 and (tmp_path / SUMMARY).is_file())
        children = _children(live.pid)  # the receiver process (the default) and odometry worker
        live.send_signal(signal.SIGKILL)
        live.wait(30)
        # No orphan keeps the port or a core: the receiver dies with its parent (PDEATHSIG),
        # the odometry worker at the end of its pipe.
        _wait(lambda: not any(_alive(pid) for pid in children), 15.0)
    finally:
        if sender is not None:
            sender.stop()
        if live.poll() is None:
            live.kill()
        live.communicate()
    assert live.returncode == -signal.SIGKILL
    assert len(children) >= 2
    for name in (OBSTACLES, PLAN, COMMANDS):
        text = (tmp_path / name).read_text()
        whole = text[: text.rfind("\n") + 1]
        assert whole and all(json.loads(line) for line in whole.splitlines())
    summary = json.loads((tmp_path / SUMMARY).read_text())  # refreshed while running: whole
    assert summary["state"] == "running" and summary["error"] is None
    assert not list(tmp_path.glob(".*.part"))


def test_plan_sigkill_leaves_readable_lines(tmp_path: Path) -> None:
    """`plan` flushes its JSON lines as it goes: a killed run's `.part` folder holds whole lines."""
    from tests.octonav.test_plan_cli import pole_bag

    bag = pole_bag(tmp_path / "long.bag", "ros1", frames=400)
    out = tmp_path / "out"
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[2])}
    proc = subprocess.Popen([*OCTONAV, "plan", str(bag), "--target", "6", "0", "--out", str(out),
                             "--no-bag"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            env=env)  # fmt: skip
    try:
        _wait(lambda: any(_lines(p / OBSTACLES) >= 3 for p in out.glob(".*.part")), 120.0)
        proc.send_signal(signal.SIGKILL)
        proc.wait(30)
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.communicate()
    (part,) = out.glob(".*.part")
    assert not (out / "latest").exists()  # a killed run never looks whole
    assert _lines(part / OBSTACLES) >= 3 and _lines(part / PLAN) >= 1
