"""`octonav live` and `octonav replay` as processes: signals end both cleanly, outputs whole."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

from typer.testing import CliRunner

from octonav.cli import app
from tests.octonav.test_live_support import LIVE_KEYS, LOCALHOST, REAL_BAG, read_outputs

OCTONAV = [sys.executable, "-c", "from octonav.cli import main; main()"]


def free_port() -> int:
    """A UDP port nobody holds right now."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind((LOCALHOST, 0))
        return int(sock.getsockname()[1])


def wait_for_port(port: int, timeout: float = 30.0) -> None:
    """Until a process has bound `port` (binding it ourselves fails)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
            try:
                probe.bind((LOCALHOST, port))
            except OSError:
                return
        time.sleep(0.05)
    raise AssertionError(f"nothing bound udp port {port}")


def _lines(path: Path) -> int:
    """Whole lines written so far (0 before the file exists)."""
    return path.read_text().count("\n") if path.is_file() else 0


def test_live_and_replay_processes_end_cleanly(shared_data: Path, tmp_path: Path) -> None:
    """live runs until SIGTERM, replay --loop until SIGINT; outputs whole, live.json printed."""
    port = free_port()
    url = f"udp://{LOCALHOST}:{port}"
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[2])}
    live = subprocess.Popen(
        [*OCTONAV, "live", "--velodyne", url, "--target", "5", "0", "--out", str(tmp_path),
         "--quiet"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
    )  # fmt: skip
    try:
        wait_for_port(port)
        sender = subprocess.Popen(
            [*OCTONAV, "replay", str(shared_data / REAL_BAG), "--to", url, "--loop"],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
        )  # fmt: skip
        # Until live has processed a few scans (the sender's own start takes seconds on a
        # loaded machine), then a little longer.
        deadline = time.monotonic() + 60.0
        while _lines(tmp_path / "obstacles.jsonl") < 5 and time.monotonic() < deadline:
            time.sleep(0.1)
        time.sleep(1.0)
        live.send_signal(signal.SIGTERM)
        out, err = live.communicate(timeout=30)
        sender.send_signal(signal.SIGINT)
        sent_out, sent_err = sender.communicate(timeout=30)
    finally:
        for proc in (live, locals().get("sender")):
            if proc is not None and proc.poll() is None:
                proc.kill()
    assert live.returncode == 0, err
    assert sender.returncode == 0, sent_err
    printed = json.loads(out.strip().splitlines()[-1])
    assert set(printed) == LIVE_KEYS
    outputs = read_outputs(tmp_path)
    assert outputs["live.json"] == printed
    assert printed["scans_processed"] >= 5 and printed["plans"] >= 1
    assert len(outputs["obstacles.jsonl"]) == printed["scans_processed"]
    assert "SIGTERM" in outputs["commands.jsonl"][-1]["reason"]
    assert json.loads(sent_out)["packets"] > 603


def test_live_cli_port_in_use(tmp_path: Path) -> None:
    """A busy port: exit 2 and a message naming it."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as busy:
        busy.bind((LOCALHOST, 0))
        port = busy.getsockname()[1]
        result = CliRunner().invoke(app, ["live", "--velodyne", f"udp://{LOCALHOST}:{port}",
                                          "--target", "1", "0", "--out", str(tmp_path / "o"),
                                          "--duration", "1", "--quiet"])  # fmt: skip
    assert result.exit_code == 2
    assert f"port {port} is already in use" in " ".join(result.output.split())


def test_live_cli_bad_options(tmp_path: Path) -> None:
    """A non-UDP address and an unknown sensor preset are clear errors."""
    runner = CliRunner()
    bad_url = runner.invoke(app, ["live", "--velodyne", "http://x:1", "--target", "1", "0",
                                  "--out", str(tmp_path)])  # fmt: skip
    assert bad_url.exit_code == 2 and "expected udp://HOST:PORT" in bad_url.output
    args = ["live", "--velodyne", f"udp://{LOCALHOST}:0", "--target", "1", "0", "--config",
            "nosuch", "--out", str(tmp_path)]  # fmt: skip
    bad_preset = runner.invoke(app, args)
    assert bad_preset.exit_code == 2 and "nosuch" in bad_preset.output
