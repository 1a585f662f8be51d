"""`replay`: a recording's Velodyne packets over UDP at the recorded pace (bag, pcap, loop)."""

from __future__ import annotations

import socket
import threading
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

from octonav.cli import app
from octonav.runs.live import Endpoint, ReplayError
from octonav.runs.replay import recording_packets, replay
from tests.octonav.test_live_support import LOCALHOST, REAL_BAG, packets_of


class Catcher:
    """A UDP socket on a free port collecting what arrives, with arrival times."""

    def __init__(self) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
        self.sock.bind((LOCALHOST, 0))
        self.sock.settimeout(0.05)
        self.got: list[tuple[float, bytes]] = []
        self.done = threading.Event()
        self.thread = threading.Thread(target=self._main, daemon=True)
        self.thread.start()

    @property
    def endpoint(self) -> Endpoint:
        return Endpoint(LOCALHOST, self.sock.getsockname()[1])

    def _main(self) -> None:
        while not self.done.is_set():
            try:
                self.got.append((time.monotonic(), self.sock.recv(65535)))
            except TimeoutError:
                continue

    def close(self) -> list[tuple[float, bytes]]:
        time.sleep(0.1)
        self.done.set()
        self.thread.join()
        self.sock.close()
        return self.got


@pytest.fixture
def catcher() -> Catcher:
    return Catcher()


def test_bag_packets_through_the_bag_source(shared_data: Path) -> None:
    """The real ROS 2 bag (no embedded definitions): 603 packets of 1206 bytes in time order."""
    packets = list(recording_packets(shared_data / REAL_BAG))
    assert len(packets) == 151 * 3 + 150
    assert all(len(data) == 1206 for _, data in packets)
    stamps = [s for s, _ in packets]
    assert stamps == sorted(stamps) and stamps[-1] - stamps[0] == pytest.approx(0.4, abs=0.01)


def test_replay_paces_and_loops(shared_data: Path, catcher: Catcher) -> None:
    """At --rate 2 the 0.4 s recording takes ~0.2 s per pass; three loops send it three times."""
    path = shared_data / REAL_BAG
    stats = replay(path, catcher.endpoint, rate=2.0, loop=True, loops=3)
    got = catcher.close()
    original = packets_of(str(path))
    assert stats.packets == 3 * len(original) and stats.loops == 3
    assert [data for _, data in got] == [data for _, data in original] * 3
    span = got[-1][0] - got[0][0]
    assert span == pytest.approx(3 * stats.recording_s / 2.0, rel=0.15)
    # Seamless across each loop boundary: the next pass is sent from memory, not re-read.
    n = len(original)
    boundary_gaps = [got[k * n][0] - got[k * n - 1][0] for k in (1, 2)]
    assert max(boundary_gaps) < 0.05


def test_replay_pcap(shared_data: Path, tmp_path: Path, catcher: Catcher) -> None:
    """A .pcap capture replays its 1206-byte payloads (other packets ignored)."""
    from octonav.sinks.bagio import write_velodyne_pcap

    original = packets_of(str(shared_data / REAL_BAG))[:200]
    pcap = tmp_path / "capture.pcap"
    write_velodyne_pcap(pcap, original)
    stats = replay(pcap, catcher.endpoint, rate=4.0)
    got = catcher.close()
    assert stats.packets == 200 and [d for _, d in got] == [d for _, d in original]


def test_replay_stop_event(shared_data: Path, catcher: Catcher) -> None:
    """A looping replay ends promptly when asked."""
    stop = threading.Event()
    packets = packets_of(str(shared_data / REAL_BAG))
    threading.Timer(0.3, stop.set).start()
    began = time.monotonic()
    stats = replay("real", catcher.endpoint, loop=True, stop=stop, packets=lambda: packets)
    catcher.close()
    assert time.monotonic() - began < 0.5 and 0 < stats.packets < 603


def test_replay_errors(shared_data: Path, tmp_path: Path) -> None:
    """Recordings without Velodyne packets and bad rates are clear errors."""
    target = Endpoint(LOCALHOST, 9)
    pcd = next(shared_data.rglob("*.pcd"))
    with pytest.raises(ReplayError, match="holds no Velodyne packets"):
        replay(pcd, target)
    with pytest.raises(ReplayError, match="no such file"):
        replay(tmp_path / "missing.bag", target)
    with pytest.raises(ReplayError, match="rate must be > 0"):
        replay(shared_data / REAL_BAG, target, rate=0.0)
    empty = tmp_path / "empty.pcap"
    from octonav.sinks.bagio import write_velodyne_pcap

    write_velodyne_pcap(empty, [])
    with pytest.raises(ReplayError, match="no 1206-byte Velodyne packets"):
        replay(empty, target)


def test_replay_cli(shared_data: Path, catcher: Catcher) -> None:
    """`octonav replay RECORDING --to udp://HOST:PORT --rate R` prints what it sent."""
    url = catcher.endpoint.url
    result = CliRunner().invoke(app, ["replay", str(shared_data / REAL_BAG), "--to", url,
                                      "--rate", "4"])  # fmt: skip
    catcher.close()
    assert result.exit_code == 0, result.output
    assert '"packets": 603' in result.output and '"loops": 1' in result.output
    bad = CliRunner().invoke(app, ["replay", str(shared_data / REAL_BAG), "--to", "tcp://x:1"])
    assert bad.exit_code == 2 and "expected udp://HOST:PORT" in bad.output


def test_bag_packets_pick_the_scan_topic_beside_a_cloud(tmp_path: Path) -> None:
    """A bag whose default sensor topic is a cloud replays its VelodyneScan; cloud only: error."""
    import numpy as np

    from octonav.sinks.bagio import BagWriter

    cloud = np.zeros((4, 3), dtype=np.float32)
    packets = [(1.0 + 1e-3 * k, bytes([k]) * 1206) for k in range(3)]
    with BagWriter(tmp_path / "both", fmt="sqlite3") as bag:
        bag.pointcloud("/velodyne_points", 1.0, cloud, frame_id="velodyne")
        bag.velodyne_scan("/velodyne_packets", 1.0, packets, frame_id="velodyne")
    assert [data for _, data in recording_packets(tmp_path / "both")] == [d for _, d in packets]
    with BagWriter(tmp_path / "cloud", fmt="sqlite3") as bag:
        bag.pointcloud("/velodyne_points", 1.0, cloud, frame_id="velodyne")
    with pytest.raises(ReplayError, match="no velodyne_msgs/VelodyneScan topic to replay"):
        list(recording_packets(tmp_path / "cloud"))


def test_sends_nobody_receives_are_counted_not_fatal() -> None:
    """To a closed port on 127.0.0.1 the host refuses sends: the replay goes on and counts them."""
    from octonav.runs.replay import send_packets

    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    probe.bind((LOCALHOST, 0))
    port = probe.getsockname()[1]
    probe.close()  # nothing listens there now
    packets = [(k * 0.002, bytes(1206)) for k in range(40)]
    sent = send_packets(iter(packets), Endpoint(LOCALHOST, port), rate=1.0)
    assert sent.count == len(packets)
    assert 0 < sent.refused < len(packets)  # the first send gets through; its ICMP refuses the next
