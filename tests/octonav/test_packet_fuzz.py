"""Fuzzing the packet checks and the live assembler: random, truncated and bit-flipped datagrams
are counted as malformed, never a traceback; valid traffic around them still makes scans."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from octonav.runs.live.receiver import ScanAssembler, malformation
from octonav.sources.velodyne import VelodyneSettings
from tests.octonav.test_live_support import REAL_BAG, packets_of

DT = 0.00066  # between two dual-return VLP-16 packets
FUZZ = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@pytest.fixture(scope="module")
def real(shared_data: Path) -> list[bytes]:
    return [data for _, data in packets_of(str(shared_data / REAL_BAG))]


def mutate(kind: str, data: bytes, rng: np.random.Generator) -> bytes:
    """A datagram damaged one way: random bytes, cut short or long, bits flipped."""
    if kind == "random":
        return rng.integers(0, 256, int(rng.integers(0, 2000)), dtype=np.uint8).tobytes()
    if kind == "truncated":
        return data[: int(rng.integers(0, len(data)))]
    if kind == "extended":
        return data + rng.integers(0, 256, int(rng.integers(1, 100)), dtype=np.uint8).tobytes()
    flipped = bytearray(data)
    for bit in rng.integers(0, len(data) * 8, int(rng.integers(1, 40))):
        flipped[bit // 8] ^= 1 << (bit % 8)
    return bytes(flipped)


datagrams = st.lists(
    st.tuples(st.sampled_from(["random", "truncated", "extended", "flipped", "valid"]),
              st.integers(0, 602), st.integers(0, 2**31)),  # fmt: skip
    min_size=1, max_size=120,
)  # fmt: skip


@FUZZ
@given(datagrams, st.sampled_from([None, "VLP16", "VLP32C", "HDL64E_S3"]))
def test_assembler_never_raises_and_counts_every_rejection(
    real: list[bytes], plan: list[tuple[str, int, int]], model: str | None
) -> None:
    assembler = ScanAssembler(VelodyneSettings(model=model), gap_s=0.3)
    rejected = 0
    for k, (kind, which, seed) in enumerate(plan):
        data = real[which] if kind == "valid" else mutate(kind, real[which],
                                                           np.random.default_rng(seed))  # fmt: skip
        reason = malformation(data, assembler.model)
        before = assembler.malformed
        scan = assembler.feed(data, 1000.0 + k * DT, k * DT)
        assembler.idle(k * DT + 1.0)
        if reason is not None:
            rejected += 1
            assert assembler.malformed == before + 1
        if scan is not None:
            assert np.isfinite(scan.points[:, :3]).all()
    assert assembler.malformed >= rejected


@FUZZ
@given(st.integers(0, 2**31), st.floats(0.0, 0.5))
def test_valid_stream_with_damaged_datagrams_mixed_in(
    real: list[bytes], seed: int, share: float
) -> None:
    """Damaged datagrams between the real ones: counted; the real revolutions still come out
    (dropped only where over a fifth of a revolution's packets were rejected)."""
    rng = np.random.default_rng(seed)
    assembler = ScanAssembler(VelodyneSettings(), gap_s=0.3)
    scans, damaged, k = [], 0, 0
    for data in real:
        while rng.random() < share:
            bad = mutate(str(rng.choice(["random", "truncated", "flipped"])), data, rng)
            if malformation(bad, "VLP16") is not None:
                damaged += 1
            # A damaged copy can pass every check (a flipped low bit of a distance): it may then
            # be the packet that completes a revolution.
            scan = assembler.feed(bad, 1000.0 + k * DT, k * DT)
            scans += [scan] if scan is not None else []
            k += 1
        scan = assembler.feed(data, 1000.0 + k * DT, k * DT)
        k += 1
        scans += [scan] if scan is not None else []
    last = assembler.idle(k * DT + 1.0)
    scans += [last] if last is not None else []
    assert assembler.model == "VLP16" and assembler.malformed >= damaged
    assert len(scans) + assembler.scans_dropped >= 3  # the recording holds 4 revolutions
    if share < 0.15:
        assert assembler.scans_dropped == 0 and len(scans) >= 3


def test_forged_scan_is_dropped_and_counted(real: list[bytes]) -> None:
    """A revolution where every other datagram is a forged packet with the right flags."""
    rng = np.random.default_rng(1)
    assembler = ScanAssembler(VelodyneSettings(), gap_s=0.3)
    scans, k = [], 0
    for index, data in enumerate(real):
        if 151 <= index < 302:  # the second revolution: a forgery after every real packet
            forged = bytearray(rng.integers(0, 256, 1206, dtype=np.uint8).tobytes())
            for offset in range(0, 1200, 100):
                forged[offset : offset + 2] = b"\xff\xee"
            forged[-2:] = data[-2:]  # even the factory bytes copied
            assembler.feed(bytes(forged), 1000.0 + k * DT, k * DT)
            k += 1
        scan = assembler.feed(data, 1000.0 + k * DT, k * DT)
        k += 1
        scans += [scan] if scan is not None else []
    assert assembler.malformed == 151 and assembler.scans_dropped == 1
    assert len(scans) == 2  # revolutions 1 and 3 (the 4th is pending until idle)


def test_a_foreign_model_packet_after_valid_traffic_is_counted(real: list[bytes]) -> None:
    """The issue's fatal case: a final datagram with another model's factory bytes."""
    assembler = ScanAssembler(VelodyneSettings(), gap_s=0.3)
    for k, data in enumerate(real[:200]):
        assembler.feed(data, 1000.0 + k * DT, k * DT)
    foreign = real[200][:-1] + b"\x28"  # a VLP-32C's product id
    assert assembler.feed(foreign, 1000.0 + 200 * DT, 200 * DT) is None
    assert assembler.malformed == 1 and "not those of the VLP16" in assembler.last_reason
    scan = None
    for k, data in enumerate(real[200:400], start=201):
        scan = assembler.feed(data, 1000.0 + k * DT, k * DT) or scan
    assert scan is not None and assembler.scans >= 2
