"""Replay the Velodyne (or Ouster) packets of a recording over UDP at the recorded pace."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from octonav.runs.live.endpoint import Endpoint, sending_socket
from octonav.runs.live.errors import ReplayError

PACKET_BYTES = 1206
CACHE_PACKETS = 200_000  # ~240 MB, ~2 min of a VLP-16 in dual-return mode
BURST_S = 0.0005  # packets due within this much of now are sent without sleeping
Packets = Iterable[tuple[float, bytes]]


@dataclass
class ReplayStats:
    """What a replay sent."""

    packets: int = 0
    refused: int = 0  # sends the host refused (nobody listening yet): dropped, as a sensor's are
    loops: int = 0
    seconds: float = 0.0
    recording_s: float = 0.0


def scan_topic(path: Path) -> str:
    """The bag's VelodyneScan topic (a bag may also hold decoded clouds)."""
    from octonav.sources.rosbag import SCAN, RosbagSource

    with RosbagSource(path) as probe:
        if probe.connection.msgtype == SCAN:
            return str(probe.connection.topic)
        scans = sorted(t for t, m in probe.topics().items() if m == SCAN)
        if not scans:
            raise ReplayError(
                f"{path}: no velodyne_msgs/VelodyneScan topic to replay (its sensor topic "
                f"{probe.connection.topic} holds {probe.connection.msgtype}: replay sends "
                "raw Velodyne packets, not decoded clouds)"
            )
        return scans[0]


def bag_packets(path: Path) -> Iterator[tuple[float, bytes]]:
    """`(packet stamp s, 1206 bytes)` of every VelodyneScan in a bag, through the bag source."""
    from octonav.sources.rosbag import RosbagSource

    with RosbagSource(path, topic=scan_topic(path)) as source:
        reader, connection = source.reader, source.connection
        if reader is None:
            raise ReplayError(f"{path}: the recording could not be opened")
        for conn, _, raw in reader.messages(connections=[connection]):
            message: Any = reader.deserialize(raw, conn.msgtype)
            for packet in message.packets:
                stamp = int(packet.stamp.sec) + int(packet.stamp.nanosec) * 1e-9
                yield stamp, bytes(packet.data)


def pcap_packets(path: Path) -> Iterator[tuple[float, bytes]]:
    """`(capture time s, payload)` of every 1206-byte UDP payload in a libpcap capture."""
    from velodyne_decoder.util import iter_pcap

    try:
        for stamp, payload in iter_pcap(str(path)):
            data = bytes(payload)
            if len(data) == PACKET_BYTES:
                yield float(stamp), data
    except (OSError, ValueError) as exc:
        raise ReplayError(f"{path}: cannot read pcap ({exc})") from None


def ouster_pcap_packets(path: Path, meta: Path | None) -> Iterator[tuple[float, bytes]]:
    """`(capture time s, payload)` of an Ouster pcap's lidar packets (size from its metadata)."""
    from velodyne_decoder.util import iter_pcap

    from octonav.sources.ouster import metadata_beside, read_metadata

    found = meta or metadata_beside(path)
    size = None
    if found is not None:
        from ouster.sdk import core

        size = int(core.PacketFormat(read_metadata(found)).lidar_packet_size)
    try:
        for stamp, payload in iter_pcap(str(path)):
            if size is None or len(payload) == size:
                yield float(stamp), bytes(payload)
    except (OSError, ValueError) as exc:
        raise ReplayError(f"{path}: cannot read pcap ({exc})") from None


def recording_packets(
    path: Path | str, *, model: str | None = None, meta: Path | None = None
) -> Iterator[tuple[float, bytes]]:
    """The Velodyne packets of a bag with VelodyneScan (a simulated one too) or a `.pcap`, or
    the lidar packets of an Ouster `.pcap` (metadata beside it or `meta`).

    `model`: the Velodyne model the packets must be (checked on the first ones).
    """
    from octonav.sources import SourceError, guess_source
    from octonav.sources.ouster import is_ouster_pcap
    from octonav.sources.pcap import VelodynePcapSource
    from octonav.sources.rosbag import RosbagSource

    path = Path(path)
    try:
        kind = guess_source(path)
        if kind is VelodynePcapSource and is_ouster_pcap(path, meta):
            return _checked(ouster_pcap_packets(path, meta), path)
    except SourceError as exc:
        raise ReplayError(str(exc)) from None
    if kind is VelodynePcapSource:
        return _of_model(pcap_packets(path), path, model)
    if kind is RosbagSource:
        return _of_model(_checked(bag_packets(path), path), path, model)
    raise ReplayError(
        f"{path}: a {kind.name} recording holds no Velodyne packets (replay reads bags with "
        "velodyne_msgs/VelodyneScan and .pcap captures)"
    )


def _of_model(
    packets: Iterator[tuple[float, bytes]], path: Path, model: str | None
) -> Iterator[tuple[float, bytes]]:
    """The packets, once the first ones are seen to be of `model` (a ReplayError otherwise)."""
    if model is None:
        return packets
    from itertools import chain, islice

    from octonav.sources.velodyne import as_array, stream_model

    head = list(islice(packets, 200))
    found = stream_model(as_array([data for _, data in head])) if head else None
    if found is not None and found != model and (model, found) not in _SAME_PRODUCT:
        raise ReplayError(f"{path}: the packets are a {found}'s, not a {model}'s (--sensor-model)")
    return chain(head, packets)


_SAME_PRODUCT = {("PuckLite", "VLP16"), ("AlphaPrime", "VLS128")}


def _checked(packets: Iterator[tuple[float, bytes]], path: Path) -> Iterator[tuple[float, bytes]]:
    from octonav.sources import SourceError

    try:
        yield from packets
    except SourceError as exc:
        raise ReplayError(str(exc)) from None


@dataclass
class Sent:
    """One pass over the packets: how many, their first and last stamps, the pace's origin."""

    count: int
    first: float
    last: float
    origin: float
    refused: int = 0


def send_packets(
    packets: Packets, endpoint: Endpoint, *, rate: float = 1.0,
    stop: threading.Event | None = None, origin: float | None = None,
    offset_s: float = 0.0, first_stamp: float | None = None,
) -> Sent:  # fmt: skip
    """Send packets paced by their stamps (÷ rate) from `origin` (default: the first packet)."""
    if not rate > 0:
        raise ReplayError(f"--rate must be > 0, got {rate}")
    stop = stop or threading.Event()
    clock = time.monotonic
    count, refused, first, last = 0, 0, first_stamp, first_stamp
    with sending_socket(endpoint) as sock:
        for stamp, data in packets:
            if origin is None:
                origin = clock()  # after the recording has opened: no burst at the start
            first = stamp if first is None else first
            delay = origin + (stamp - first + offset_s) / rate - clock()
            if delay > BURST_S and stop.wait(delay):
                break
            if stop.is_set():
                break
            try:
                sock.send(data)
            except ConnectionRefusedError:
                # Nobody listening yet (ICMP port unreachable on a connected socket): the
                # packet is lost, as a sensor's would be; counted, and the pace goes on.
                refused += 1
            count += 1
            last = stamp
    return Sent(count, first or 0.0, last or 0.0, clock() if origin is None else origin, refused)


def _caching(packets: Packets, cache: list[tuple[float, bytes]]) -> Iterator[tuple[float, bytes]]:
    """Pass packets through, keeping them in `cache` until it holds CACHE_PACKETS."""
    for item in packets:
        if len(cache) <= CACHE_PACKETS:
            cache.append(item)
        yield item


def replay(
    recording: Path | str, endpoint: Endpoint, *, rate: float = 1.0, loop: bool = False,
    stop: threading.Event | None = None, loops: int | None = None,
    packets: Callable[[], Packets] | None = None, model: str | None = None,
    meta: Path | None = None,
) -> ReplayStats:  # fmt: skip
    """Send a recording's packets at `rate` × the recorded pace; `loop` repeats it seamlessly.

    A recording of up to CACHE_PACKETS packets is kept in memory after the first pass, so that
    looping does not stall while the recording is re-opened.
    """
    stop = stop or threading.Event()
    read = packets or (lambda: recording_packets(recording, model=model, meta=meta))
    stats = ReplayStats()
    began = time.monotonic()
    cache: list[tuple[float, bytes]] = []
    offset, first, origin, spacing = 0.0, None, None, 0.0
    while not stop.is_set():
        if stats.loops == 0:
            source: Packets = _caching(read(), cache) if loop else read()
        else:
            source = cache if len(cache) <= CACHE_PACKETS else read()
        sent = send_packets(source, endpoint, rate=rate, stop=stop, origin=origin,
                            offset_s=offset, first_stamp=first)  # fmt: skip
        if sent.count == 0:
            if stats.loops == 0 and not stop.is_set():
                raise ReplayError(
                    f"{recording}: no {PACKET_BYTES}-byte Velodyne packets (nor Ouster lidar "
                    "packets) to send"
                )
            break
        if first is None:
            first, origin = sent.first, sent.origin
            spacing = (sent.last - sent.first) / max(sent.count - 1, 1)
            stats.recording_s = sent.last - sent.first + spacing
        stats.packets += sent.count
        stats.refused += sent.refused
        stats.loops += 1
        if not loop or (loops is not None and stats.loops >= loops):
            break
        offset += stats.recording_s
    stats.seconds = time.monotonic() - began
    return stats
