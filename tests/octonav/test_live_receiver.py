"""Live's receiver in a thread or in a process of its own: the same scans and counters, and the
kernel's arrival stamp of each scan's last packet (how late the receiver read it)."""

from __future__ import annotations

import socket
import time
from pathlib import Path

import pytest

from octonav.runs.live.outputs import SUMMARY
from tests.octonav.test_live_support import (
    LOCALHOST,
    REAL_BAG,
    check_accounting,
    packets_of,
    read_outputs,
    streaming,
)  # fmt: skip


@pytest.mark.parametrize("receiver", ["thread", "process"])
def test_receiver_counts_and_stamps(receiver: str, shared_data: Path, tmp_path: Path) -> None:
    bag = str(shared_data / REAL_BAG)
    good = packets_of(bag)[0][1]
    bad = [good[:600], b"\x00" * 1206, b"hello", good + b"\x00" * 10]
    with streaming(tmp_path, lambda: packets_of(bag), duration_s=3.0, odometry="none",
                   receiver=receiver) as (live, _):  # fmt: skip
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
            for _ in range(4):
                for datagram in bad:
                    sock.sendto(datagram, (LOCALHOST, live.endpoint.port))
                time.sleep(0.2)
        summary = live.finish()
    outputs = read_outputs(tmp_path)
    check_accounting(summary, outputs)
    assert summary.malformed_datagrams == outputs[SUMMARY]["malformed_datagrams"] == 4 * len(bad)
    assert summary.scans_processed >= 15 and summary.watchdog_stops == 0
    assert summary.datagrams >= 151 * summary.scans_assembled
    # Every processed scan has its last packet's kernel arrival, never after it was read.
    assert len(summary.receive_lags_ms) == summary.scans_processed
    assert all(0.0 <= lag < 1000.0 for lag in summary.receive_lags_ms)


def test_unknown_receiver_is_a_one_line_error(tmp_path: Path) -> None:
    from typer.testing import CliRunner

    from octonav.cli import app

    result = CliRunner().invoke(app, ["live", "--velodyne", "udp://127.0.0.1:0", "--target",
                                      "1", "0", "--receiver", "fiber", "--out",
                                      str(tmp_path / "x")])  # fmt: skip
    assert result.exit_code == 2
    assert "--receiver must be thread or process" in result.output
