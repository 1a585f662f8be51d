"""Live building blocks: endpoints, datagram checks, assembly, hand-off, watchdog, outputs."""

from __future__ import annotations

import json
import threading
from pathlib import Path

import pytest

from octonav.runs.live import EndpointError, parse_endpoint
from octonav.runs.live.handoff import LatestSlot
from octonav.runs.live.outputs import LiveOutputs
from octonav.runs.live.receiver import IDLE_FLUSH_S, ScanAssembler, malformation
from octonav.runs.live.status import percentiles, render
from octonav.runs.live.watchdog import Watchdog
from octonav.sources.velodyne import decoder_config
from tests.octonav.test_live_support import REAL_BAG, packets_of

DT = 0.00066  # between two dual-return VLP-16 packets


@pytest.fixture(scope="module")
def real(shared_data: Path) -> list[tuple[float, bytes]]:
    """The 603 packets of the real recording."""
    return packets_of(str(shared_data / REAL_BAG))


def test_parse_endpoint() -> None:
    """udp://HOST:PORT, the Velodyne port by default, clear errors otherwise."""
    assert parse_endpoint("udp://127.0.0.1:2400") == parse_endpoint("127.0.0.1:2400")
    assert parse_endpoint("udp://0.0.0.0").port == 2368
    assert parse_endpoint("udp://:2368").host == "0.0.0.0"
    assert parse_endpoint("udp://[::1]:5000").url == "udp://[::1]:5000"
    for bad, match in [("tcp://1.2.3.4:1", "expected udp"), ("udp://h:99999", "port"),
                       ("udp://h:1/x", "nothing after")]:  # fmt: skip
        with pytest.raises(EndpointError, match=match):
            parse_endpoint(bad)


def test_malformation(real: list[tuple[float, bytes]]) -> None:
    """Size and block flags decide; the reason says which."""
    good = real[0][1]
    assert malformation(good) is None
    assert "truncated datagram of 1000 bytes" in str(malformation(good[:1000]))
    assert "oversized" in str(malformation(good + b"x"))
    assert "byte 500" in str(malformation(good[:500] + b"\x00\x00" + good[502:]))


def feed_all(assembler: ScanAssembler, packets: list[tuple[float, bytes]], t0: float) -> list:
    scans = []
    for k, (_, data) in enumerate(packets):
        scan = assembler.feed(data, 1000.0 + t0 + k * DT, t0 + k * DT)
        if scan is not None:
            scans.append(scan)
    return scans


def test_assembler_splits_revolutions(real: list[tuple[float, bytes]]) -> None:
    """StreamDecoder splits at the message boundaries; the last revolution flushes when idle."""
    assembler = ScanAssembler(decoder_config(), gap_s=0.3)
    scans = feed_all(assembler, real, 0.0)
    assert [s.packets for s in scans] == [151, 151, 151]
    assert all(len(s.points) > 14000 for s in scans)
    assert scans[0].last_packet == pytest.approx(150 * DT)  # the last packet of the scan
    end = (len(real) - 1) * DT
    assert assembler.idle(end + IDLE_FLUSH_S / 2) is None  # not paused long enough
    last = assembler.idle(end + IDLE_FLUSH_S * 2)
    assert last is not None and last.packets == 150 and last.index == 3
    assert assembler.scans == 4 and assembler.malformed == 0


def test_assembler_drops_partial_after_gap(real: list[tuple[float, bytes]]) -> None:
    """Half a revolution, an outage, then fresh data: the half is dropped, never mixed in."""
    assembler = ScanAssembler(decoder_config(), gap_s=0.3)
    assert feed_all(assembler, real[:80], 0.0) == []
    assert assembler.idle(1.0) is None  # half a turn is not a scan
    scans = feed_all(assembler, real[151:], 2.0)
    assert assembler.partials_dropped == 1
    assert [s.packets for s in scans] == [151, 151]
    assert scans[0].first_packet == pytest.approx(2.0)


def test_assembler_counts_bad_packets(real: list[tuple[float, bytes]]) -> None:
    """Rejected datagrams are counted and never reach the decoder."""
    assembler = ScanAssembler(decoder_config(), gap_s=0.3)
    mixed = []
    for k, (stamp, data) in enumerate(real[:160]):
        mixed.append((stamp, data))
        if k % 20 == 0:
            mixed.append((stamp, data[:700]))
    scans = feed_all(assembler, mixed, 0.0)
    assert assembler.malformed == 8 and len(scans) == 1 and scans[0].packets == 151


def test_latest_slot_newest_wins() -> None:
    """Unread items are replaced and counted; take() waits, then returns the newest."""
    slot: LatestSlot[int] = LatestSlot()
    assert slot.take(timeout=0.01) is None
    assert slot.put(1) is False and slot.put(2) is True and slot.put(3) is True
    assert slot.take(0) == 3 and slot.skipped == 2 and slot.put_count == 3
    threading.Timer(0.05, slot.put, args=(4,)).start()
    assert slot.take(timeout=2.0) == 4
    slot.put(5)
    assert slot.drop() is True and slot.skipped == 3 and slot.take(0) is None


def test_watchdog_transitions() -> None:
    """Armed by the first scan; one stop per outage; resume only on a scan begun after it."""
    dog = Watchdog(0.3)
    assert dog.check(100.0) is None and dog.deadline() is None
    dog.saw_scan(1.0)
    assert dog.check(1.2) is None and dog.deadline() == pytest.approx(1.3)
    stop = dog.check(1.35)
    assert stop is not None and stop.command == "stop" and stop.silence_s == pytest.approx(0.35)
    assert dog.check(5.0) is None and dog.stops == 1 and dog.stopped
    assert not dog.is_fresh(1.3)
    assert dog.is_fresh(1.4)
    resume = dog.fresh_scan(1.5)
    assert resume is not None and resume.command == "resume" and not dog.stopped
    assert dog.fresh_scan(1.6) is None
    with pytest.raises(ValueError, match="> 0"):
        Watchdog(0.0)


def test_outputs_written_as_they_go(tmp_path: Path) -> None:
    """Lines are flushed under their final names as they go; a failed run keeps them."""
    with LiveOutputs(tmp_path / "a") as out:
        out.obstacles.write({"stamp": 1.0, "bad": float("nan")})
        line = json.loads((tmp_path / "a" / "obstacles.jsonl").read_text())
        assert line == {"stamp": 1.0, "bad": None, "bad_reason": "not a number"}
        assert not list((tmp_path / "a").glob(".*.part"))
    with pytest.raises(RuntimeError), LiveOutputs(tmp_path / "b") as out:
        out.plan.write({"cycle": 1})
        raise RuntimeError("crash")
    assert json.loads((tmp_path / "b" / "plan.jsonl").read_text()) == {"cycle": 1}


def test_percentiles_and_status() -> None:
    """Percentiles in ms (None without samples); the status line carries the counters."""
    assert percentiles([]) == {"p50": None, "p95": None, "p99": None}
    assert percentiles([float(v) for v in range(1, 101)])["p50"] == pytest.approx(50.5)
    text = render(url="udp://x:1", state="walking", rate=9.9, latency_ms=7.25, obstacles=4,
                  processed=10, skipped=2, malformed=1, stops=0).plain  # fmt: skip
    assert "9.9 scans/s" in text and "7.2 ms" in text and "skip 2" in text
