"""Every Velodyne model: synthetic VLP-32C / HDL-32E scans round-trip through the decoder, the model
comes from the factory bytes, foreign and forged packets are counted (never fatal), and bad
`--sensor-model` / `--calibration` are one-line errors (exit 2)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from octonav.cli import app
from octonav.sinks.bagio import BagWriter, write_velodyne_pcap
from octonav.sources import SourceError, open_source
from octonav.sources.velodyne import (
    MODELS,
    as_array,
    packet_problem,
    packet_problems,
    resolve_model,
)
from octonav.sources.velodyne_packets import (
    decode_packets,
    elevations_deg,
    encode_blocks,
    ideal_calibration,
)

BLOCKS = 1800  # one revolution of 0.2° blocks (a VLP-32C / HDL-32E at 600 rpm fires ~1800)
STEP_DEG = 360.0 / BLOCKS


def synthetic(model: str, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Block azimuths, ranges (m, 2 mm steps, 20 % no return) and intensities of one revolution."""
    rng = np.random.default_rng(seed)
    azimuth = np.arange(BLOCKS) * STEP_DEG
    ranges = np.round(rng.uniform(0.5, 60.0, (BLOCKS, 32)) / 0.002) * 0.002
    ranges[rng.random((BLOCKS, 32)) < 0.2] = 0.0
    intensity = rng.integers(0, 256, (BLOCKS, 32), dtype=np.uint8)
    return azimuth, ranges, intensity


def check_round_trip(model: str, decoded: np.ndarray, azimuth: np.ndarray, ranges: np.ndarray,
                     intensity: np.ndarray, *, return_type: int | None = None) -> None:  # fmt: skip
    """Each decoded point is the encoded return of its block and laser: same range (1 mm), the
    laser's elevation (0.01°), its block's azimuth up to one block step, the same intensity."""
    elevation = np.asarray(elevations_deg(model))
    lasers = len(elevation)  # a 16-laser block holds two firings (columns) of 16 records
    laser_of_ring = np.argsort(elevation)  # rings sort the lasers by elevation
    column = decoded[:, 5].astype(int)
    block, record = column // (32 // lasers), (column % (32 // lasers)) * lasers
    laser = laser_of_ring[decoded[:, 6].astype(int)]
    assert len(decoded) == int((ranges > 0).sum())
    assert len(set(zip(column.tolist(), laser.tolist(), strict=True))) == len(decoded)
    r = np.linalg.norm(decoded[:, :3], axis=1)
    np.testing.assert_allclose(r, ranges[block, record + laser], atol=1e-3)
    np.testing.assert_allclose(
        np.degrees(np.arcsin(decoded[:, 2] / r)), elevation[laser], atol=0.01
    )
    cw = np.degrees(np.arctan2(-decoded[:, 1], decoded[:, 0])) % 360.0  # Velodyne: clockwise
    offset = (cw - azimuth[block] + 180.0) % 360.0 - 180.0
    assert (offset > -1e-3).all() and (offset < STEP_DEG + 1e-3).all()
    np.testing.assert_array_equal(decoded[:, 3], intensity[block, record + laser])


@pytest.mark.parametrize("model", ["VLP32C", "HDL32E", "VLP16", "PuckHiRes"])
def test_synthetic_scan_decodes_to_the_encoded_points(model: str) -> None:
    azimuth, ranges, intensity = synthetic(model, seed=3)
    packets = encode_blocks(model, azimuth, ranges, intensity)
    product = {"VLP32C": 0x28, "HDL32E": 0x21, "VLP16": 0x22, "PuckHiRes": 0x24}[model]
    assert len(packets) == BLOCKS // 12 and packets[0][1][-1] == product
    decoded = decode_packets(packets, model=model, calibration=ideal_calibration(model),
                             min_range_m=0.1, max_range_m=200.0)  # fmt: skip
    check_round_trip(model, decoded, azimuth, ranges, intensity)


@pytest.mark.parametrize("model", ["VLP32C", "HDL32E"])
def test_dual_return_scan_decodes_both_returns(model: str) -> None:
    azimuth, ranges, intensity = synthetic(model, seed=4)
    last = np.where(ranges > 0, ranges + 1.0, 0.0)  # the last return 1 m behind the strongest
    packets = encode_blocks(model, azimuth[: BLOCKS // 2 * 2], ranges, intensity, last_ranges=last)
    assert packets[0][1][-2] == 0x39 and len(packets) == 2 * BLOCKS // 12
    decoded = decode_packets(packets, model=model, calibration=ideal_calibration(model),
                             min_range_m=0.1, max_range_m=200.0)  # fmt: skip
    kinds = sorted(set(decoded[:, 7].tolist()))
    assert len(kinds) == 2  # strongest and last are told apart
    strongest, farther = (decoded[decoded[:, 7] == k] for k in kinds)
    r_s, r_l = (np.linalg.norm(p[:, :3], axis=1).mean() for p in (strongest, farther))
    if r_s > r_l:
        strongest, farther = farther, strongest
    check_round_trip(model, strongest, azimuth, ranges, intensity)
    check_round_trip(model, farther, azimuth, last, intensity)


@pytest.mark.parametrize("model", ["VLP32C", "HDL32E", "PuckHiRes"])
def test_bag_and_pcap_take_the_model_from_the_factory_bytes(model: str, tmp_path: Path) -> None:
    """No --sensor-model: the packets say what they are; --sensor-model of another is refused."""
    azimuth, ranges, intensity = synthetic(model, seed=5)
    packets = []
    for turn in range(3):  # three revolutions, 0.1 s apart
        packets += [(t + 0.1 * turn, data) for t, data in
                    encode_blocks(model, azimuth, ranges, intensity, stamp=100.0)]  # fmt: skip
    per_scan = BLOCKS // 12
    with BagWriter(tmp_path / "scans.bag") as bag:
        for k in range(3):
            scan = packets[k * per_scan : (k + 1) * per_scan]
            bag.velodyne_scan("/velodyne_packets", 100.0 + 0.1 * k, scan, frame_id="velodyne")
    with open_source(tmp_path / "scans.bag") as src:
        frames = list(src)
        assert src.describe()["sensor_model"] == model
    assert len(frames) == 3 and all(len(f.points) == int((ranges > 0).sum()) for f in frames)
    write_velodyne_pcap(tmp_path / "scans.pcap", packets)
    with open_source(tmp_path / "scans.pcap") as src:
        frames = list(src)
        assert src.describe()["sensor_model"] == model
        assert src.describe()["malformed_packets"] == 0
    assert len(frames) >= 2
    other = "VLP16" if model != "VLP16" else "HDL32E"
    with open_source(tmp_path / "scans.bag", velodyne_model=other) as src:
        assert list(src) == []  # every packet is another model's: each scan dropped, counted
        assert src.describe()["dropped_scans"] == 3
        assert "not those of the " + other in src.errors[0]


def test_foreign_and_forged_packets_are_counted_not_fatal(tmp_path: Path) -> None:
    """One VLP-16 packet in a VLP-32C scan is malformed; a scan with many forged ones is dropped."""
    azimuth, ranges, intensity = synthetic("VLP32C", seed=6)
    packets = encode_blocks("VLP32C", azimuth, ranges, intensity)
    foreign = packets[10][1][:-1] + b"\x22"
    mixed = packets[:10] + [(packets[10][0], foreign)] + packets[11:]
    rng = np.random.default_rng(0)
    forged = []
    for t, _ in packets:  # right size and flags, random payload between them
        body = bytearray(rng.integers(0, 256, 1206, dtype=np.uint8).tobytes())
        for offset in range(0, 1200, 100):
            body[offset : offset + 2] = b"\xff\xee"
        forged.append((t, bytes(body)))
    half = [forged[k] if k % 2 else packets[k] for k in range(len(packets))]
    with BagWriter(tmp_path / "mixed.bag") as bag:
        bag.velodyne_scan("/velodyne_packets", 1.0, mixed, frame_id="velodyne")
        bag.velodyne_scan("/velodyne_packets", 1.1, half, frame_id="velodyne")
        bag.velodyne_scan("/velodyne_packets", 1.2, packets, frame_id="velodyne")
    with open_source(tmp_path / "mixed.bag") as src:
        frames = list(src)
        report = src.describe()
    assert [f.index for f in frames] == [0, 2]
    assert len(frames[0].points) == int((ranges > 0).sum()) - int((ranges[120:132] > 0).sum())
    assert report["malformed_packets"] == 1 + len(packets) // 2
    assert report["dropped_scans"] == 1 and "scan dropped" in src.errors[0]
    assert all(packet_problem(data, None) is not None for _, data in forged)


@settings(max_examples=300, deadline=None)
@given(st.integers(0, 2**32 - 1), st.sampled_from([None, 0x37, 0x39]))
def test_forged_payload_with_the_right_flags_is_malformed(seed: int, ret: int | None) -> None:
    """1206 bytes, 0xFFEE at every block, uniformly random payload (even with the right factory
    bytes): never a valid data packet (azimuths or distances give it away)."""
    data = bytearray(np.random.default_rng(seed).integers(0, 256, 1206, dtype=np.uint8).tobytes())
    for offset in range(0, 1200, 100):
        data[offset : offset + 2] = b"\xff\xee"
    if ret is not None:
        data[-2:] = bytes([ret, 0x22])
    assert packet_problem(bytes(data), "VLP16") is not None
    assert packet_problem(bytes(data), None) is not None


def test_real_vlp16_packets_pass_every_check(shared_data: Path) -> None:
    from tests.octonav.test_live_support import REAL_BAG, packets_of

    packets = packets_of(str(shared_data / REAL_BAG))
    structured = as_array([data for _, data in packets])
    assert packet_problems(structured, None) == [None] * len(packets)
    assert packet_problems(structured, "VLP16") == [None] * len(packets)
    assert all(r is not None for r in packet_problems(structured, "VLP32C"))


def test_model_names() -> None:
    assert resolve_model("VLP-32C") == "VLP32C" and resolve_model("hdl-64e s3") == "HDL64E_S3"
    assert resolve_model("Puck Hi-Res") == "PuckHiRes" and resolve_model(None) is None
    with pytest.raises(ValueError, match="unknown Velodyne model") as info:
        resolve_model("VLP-33")
    assert all(name in str(info.value) for name in MODELS)


@pytest.mark.parametrize("command", ["detect", "plan", "batch", "live", "replay"])
def test_unknown_sensor_model_is_a_one_line_error(
    command: str, shared_data: Path, tmp_path: Path
) -> None:
    bag = str(shared_data / "velodyne_vlp16_rosbag2" / "1673400471837873222")
    args = {
        "detect": ["detect", bag],
        "plan": ["plan", bag, "--target", "3", "0", "--out", str(tmp_path)],
        "batch": ["batch", bag, "--out", str(tmp_path / "b"), "--target", "3", "0"],
        "live": ["live", "--velodyne", "udp://127.0.0.1:0", "--target", "3", "0", "--duration",
                 "0.1", "--out", str(tmp_path / "live")],
        "replay": ["replay", bag, "--to", "udp://127.0.0.1:9"],
    }[command]  # fmt: skip
    result = CliRunner().invoke(app, [*args, "--sensor-model", "VLP-33"])
    assert result.exit_code == 2, result.output
    assert "unknown Velodyne model" in result.output and "VLP32C" in result.output
    assert "Traceback" not in result.output and len(result.output.strip().splitlines()) <= 3


@pytest.mark.parametrize("kind", ["missing", "malformed", "not yaml", "wrong lasers"])
def test_bad_calibration_is_a_one_line_error(kind: str, shared_data: Path, tmp_path: Path) -> None:
    path = tmp_path / "calib.yaml"
    if kind == "malformed":
        path.write_text("lasers: [1, 2]\n")
    elif kind == "not yaml":
        path.write_text(":::: [\n")
    elif kind == "wrong lasers":
        path.write_text(ideal_calibration("VLP32C").to_string())
    bag = str(shared_data / "velodyne_vlp16_rosbag2" / "1673400471837873222")
    live = ["live", "--velodyne", "udp://127.0.0.1:0", "--target", "3", "0", "--duration", "0.1",
            "--out", str(tmp_path / "l")]  # fmt: skip
    for args in (["detect", bag], live):
        extra = ["--sensor-model", "VLP16"] if kind == "wrong lasers" else []
        result = CliRunner().invoke(app, [*args, "--calibration", str(path), *extra])
        assert result.exit_code == 2, result.output
        assert "--calibration" in result.output and str(path.name) in result.output
        assert "Traceback" not in result.output
    if kind == "wrong lasers":  # without --sensor-model: found out once the packets say VLP-16
        with pytest.raises(SourceError, match="32 lasers, but the packets are a VLP16"):
            with open_source(bag, velodyne_calibration=path) as src:
                for _ in src:
                    pass


@pytest.mark.parametrize("fmt", ["sqlite3", "ros1", "mcap"])
def test_scan_bytes_parse_like_the_deserialiser(
    fmt: str, shared_data: Path, tmp_path: Path
) -> None:
    """The numpy read of VelodyneScan bytes equals rosbags' message, field by field, and the
    frames of both paths are identical."""
    from octonav.sources.rosbag import RosbagSource
    from octonav.sources.velodyne_cdr import parse_scan

    real = shared_data / "velodyne_vlp16_rosbag2" / "1673400471837873222"
    path = real
    if fmt != "sqlite3":
        with RosbagSource(real) as src:
            scans = [src.reader.deserialize(raw, c.msgtype) for c, _, raw in src.raw_messages()]
        path = tmp_path / ("scans.bag" if fmt == "ros1" else "scans_mcap")
        with BagWriter(path, fmt=fmt) as bag:  # type: ignore[arg-type]
            for k, scan in enumerate(scans):
                packets = [
                    (p.stamp.sec + p.stamp.nanosec * 1e-9, bytes(p.data))
                    for p in scan.packets[: 150 - k]
                ]  # fmt: skip  (odd counts too)
                bag.velodyne_scan("/velodyne_packets", 10.0 + 0.1 * k, packets,
                                  frame_id="/velodyne")  # fmt: skip
    with RosbagSource(path) as src:
        for conn, _, raw in src.raw_messages():
            msg = src.reader.deserialize(raw, conn.msgtype)
            scan = parse_scan(raw, ros1=fmt == "ros1")
            assert scan is not None and scan.frame_id == msg.header.frame_id
            assert scan.stamp == msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
            assert len(scan.packets) == len(msg.packets)
            for k, packet in enumerate(msg.packets):
                assert bytes(scan.packets[k]) == bytes(packet.data)
                assert scan.stamps[k] == packet.stamp.sec + packet.stamp.nanosec * 1e-9
        fast = list(src)
    with RosbagSource(path) as src:
        src.fast = False
        slow = list(src)
    assert len(fast) == len(slow) == 4
    for a, b in zip(fast, slow, strict=True):
        assert (a.stamp, a.frame_id) == (b.stamp, b.frame_id)
        np.testing.assert_array_equal(a.points, b.points)
    assert parse_scan(b"\x00\x01\x00\x00" + bytes(8), ros1=False) is None  # cut short


def test_hdl64e_packets_name_the_options_they_need(tmp_path: Path) -> None:
    """HDL-64E packets carry no product id: without --sensor-model the message says what to give."""
    azimuth, ranges, intensity = synthetic("VLP32C", seed=8)
    packets = []
    for t, data in encode_blocks("VLP32C", azimuth, ranges, intensity):
        lower = bytearray(data)
        for offset in range(100, 1200, 200):  # every other block is a lower-block one
            lower[offset : offset + 2] = b"\xff\xdd"
        packets.append((t, bytes(lower)))
    with BagWriter(tmp_path / "hdl64.bag") as bag:
        bag.velodyne_scan("/velodyne_packets", 1.0, packets, frame_id="velodyne")
    with open_source(tmp_path / "hdl64.bag") as src:
        assert list(src) == []
    assert "give --sensor-model HDL64E_S2|HDL64E_S3 and --calibration FILE" in src.errors[0]
    with pytest.raises(SourceError, match="HDL64E_S3 needs its own calibration"):
        with open_source(tmp_path / "hdl64.bag", velodyne_model="HDL64E_S3") as src:
            list(src)
