"""ChunkedStreamDecoder against velodyne_decoder's StreamDecoder: the same revolutions (boundaries,
stamps, points) on the real VLP-16 stream and on synthetic streams of every encodable model,
single and dual return, whatever the piece size; overlong revolutions and `finish` as its."""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np
import velodyne_decoder as vd
from hypothesis import given, settings
from hypothesis import strategies as st

from octonav.runs.live.chunked_decoder import ChunkedStreamDecoder
from octonav.sources.velodyne import VelodyneSettings
from octonav.sources.velodyne_packets import ENCODABLE, encode_blocks, ideal_calibration
from tests.octonav.test_live_support import REAL_BAG

SAME = [0, 1, 2, 3, 5, 6, 7]  # x y z intensity column ring return_type: bit for bit
TIME = 4  # relative to the revolution's last packet: re-based, to float32 rounding


def config_of(model: str) -> vd.Config:
    return vd.Config(model=getattr(vd.Model, model), calibration=ideal_calibration(model))


def revolutions(decoder: Any, packets: Iterable[tuple[float, bytes]]) -> list[tuple]:
    out = [r for stamp, data in packets if (r := decoder.decode(stamp, data)) is not None]
    last = decoder.finish()
    return out + ([last] if last is not None else [])


def check_same(expected: list[tuple], got: list[tuple]) -> None:
    assert len(got) == len(expected) > 0
    for (pair_a, a), (pair_b, b) in zip(expected, got, strict=True):
        assert pair_b.host == pair_a.host and pair_b.device == pair_a.device
        assert a.shape == b.shape
        np.testing.assert_array_equal(b[:, SAME], a[:, SAME])
        np.testing.assert_allclose(b[:, TIME], a[:, TIME], atol=1e-6)


def synthetic_stream(model: str, dual: bool, start_deg: float, turns: float, seed: int):
    spec = ENCODABLE[model]
    per_packet = 12 // (2 if dual else 1)
    step = 0.2 if spec.lasers == 16 else 0.1  # a VLP-16 block is two firings
    blocks = int(turns * 360.0 / step) // per_packet * per_packet
    rng = np.random.default_rng(seed)
    azimuth = np.asarray((start_deg + np.arange(blocks) * step) % 360.0, dtype=np.float64)
    ranges = np.round(rng.uniform(0.5, 40.0, (blocks, 32)) / 0.002) * 0.002
    ranges[rng.random((blocks, 32)) < 0.3] = 0.0  # no return
    ranges[rng.random(blocks) < 0.1] = 0.0  # whole firings without a return (sky, the body)
    intensity = rng.integers(0, 256, (blocks, 32), dtype=np.uint8)
    last = ranges * rng.uniform(1.0, 1.2, ranges.shape) if dual else None
    return encode_blocks(model, azimuth, ranges, intensity, stamp=100.0, last_ranges=last)


@settings(max_examples=12, deadline=None)
@given(
    model=st.sampled_from(sorted(ENCODABLE)), dual=st.booleans(),
    start=st.floats(0.0, 359.9), turns=st.floats(1.2, 3.4), chunk=st.integers(1, 40),
    seed=st.integers(0, 2**16),
)  # fmt: skip
def test_synthetic_streams_decode_as_stream_decoder(
    model: str, dual: bool, start: float, turns: float, chunk: int, seed: int
) -> None:
    packets = synthetic_stream(model, dual, start, turns, seed)
    config = config_of(model)
    expected = revolutions(vd.StreamDecoder(config), packets)
    got = revolutions(ChunkedStreamDecoder(config_of(model), chunk_packets=chunk), packets)
    check_same(expected, got)


def test_real_vlp16_stream_decodes_as_stream_decoder(shared_data: Path) -> None:
    from octonav.runs.live.receiver import MODEL_OF_PRODUCT
    from octonav.runs.replay import recording_packets

    # Looped, as replay sends it.
    data = [packet for _, packet in recording_packets(shared_data / REAL_BAG)] * 2
    packets = [(1000.0 + 0.00066 * i, packet) for i, packet in enumerate(data)]
    config = VelodyneSettings().config(MODEL_OF_PRODUCT[data[0][-1]])
    expected = revolutions(vd.StreamDecoder(config), packets)
    for chunk in (1, 8, 33):
        got = revolutions(ChunkedStreamDecoder(config, chunk_packets=chunk), packets)
        check_same(expected, got)
    assert len(expected) >= 6


def test_an_overlong_revolution_closes_as_stream_decoder() -> None:
    """A stalled turn (the azimuth barely moves): closed when it would span more than 0.3 s, the
    packet that overran opening the next, as velodyne_decoder's batcher does."""
    base = synthetic_stream("VLP16", False, 10.0, 1.0, 3)
    slow = [(100.0 + 0.011 * i, base[i % 3][1]) for i in range(120)]  # 3 packets over and over
    config = config_of("VLP16")
    expected = revolutions(vd.StreamDecoder(config), slow)
    got = revolutions(ChunkedStreamDecoder(config_of("VLP16"), chunk_packets=5), slow)
    check_same(expected, got)
    assert len(expected) >= 3


def test_a_piece_that_does_not_decode_is_dropped_and_the_stream_goes_on() -> None:
    """A packet the decoder refuses (another model's, past the receiver's checks) raises once,
    for its piece; the revolutions after it decode as before (the decoder is never stuck)."""
    good = synthetic_stream("VLP16", False, 10.0, 3.2, 5)
    foreign = good[9][1][:-1] + bytes([ENCODABLE["VLP32C"].product])  # same azimuth, wrong model
    decoder = ChunkedStreamDecoder(config_of("VLP16"), chunk_packets=4)
    stream = good[:10] + [(good[9][0] + 1e-4, foreign)] + good[10:]
    raised, got = 0, []
    for stamp, data in stream:
        try:
            result = decoder.decode(stamp, data)
        except RuntimeError:
            raised += 1
            continue
        if result is not None:
            got.append(result)
    assert raised == 1
    reference = vd.StreamDecoder(config_of("VLP16"))
    expected = [r for stamp, data in good if (r := reference.decode(stamp, data)) is not None]
    assert len(got) == len(expected) >= 2
    check_same(expected[1:], got[1:])  # the revolutions after the one that lost a piece
