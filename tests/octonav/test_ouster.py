"""Ouster through ouster-sdk: the shared pcap and ROS1 bag give ouster-sdk's own point counts;
missing or foreign metadata is a one-line error (exit 2)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from ouster.sdk import core
from ouster.sdk import open_source as sdk_open
from typer.testing import CliRunner

from octonav.cli import app
from octonav.sources import SourceError, open_source
from octonav.sources.ouster import OusterSource, frame_points

PCAP = "OS-1-32-G_v2.1.1_1024x10.pcap"
META = "OS-1-32-G_v2.1.1_1024x10.json"
BAG = "512x10_raw.bag"


def sdk_counts(path: Path, meta: Path | None = None) -> list[tuple[int, int]]:
    """ouster-sdk's own valid returns (RANGE > 0, and RANGE2 > 0 where present) per frame."""
    src = sdk_open(str(path), **({} if meta is None else {"meta": [str(meta)]}))
    counts = []
    for frames in src:
        frame = frames[0]
        second = int((frame.field("RANGE2") > 0).sum()) if frame.has_field("RANGE2") else 0
        counts.append((int((frame.field("RANGE") > 0).sum()), second))
    src.close()
    return counts


def test_pcap_point_count_equals_ouster_sdk(shared_data: Path) -> None:
    folder = shared_data / "ouster"
    (expected, _), *_ = sdk_counts(folder / PCAP, folder / META)
    assert expected == 27310  # the README's figure, so that both cannot be wrong together
    with open_source(folder / PCAP) as src:
        assert isinstance(src, OusterSource) and src.info.prod_line == "OS-1-32-G"
        frames = list(src)
    assert len(frames) == 1 and len(frames[0].points) == expected
    points = frames[0].points
    # Metres in the sensor frame: the README's ground at z ≈ -1.75 … -2.2 m, median range 13 m.
    assert 8.0 < np.median(np.linalg.norm(points[:, :3], axis=1)) < 20.0
    assert -2.4 < np.percentile(points[:, 2], 2) < -1.5
    assert set(np.unique(points[:, 7])) == {0.0} and points[:, 6].max() == 31


def test_ros1_bag_point_count_equals_ouster_sdk(shared_data: Path) -> None:
    bag = shared_data / "ouster" / BAG
    counts = sdk_counts(bag)
    with open_source(bag) as src:
        frames = list(src)
        assert src.describe()["sensor"].startswith("OS-0-128")
    assert [len(f.points) for f in frames] == [c[0] for c in counts] == [28751]


def test_both_returns_of_a_dual_profile(shared_data: Path) -> None:
    """--returns both adds the second returns (RANGE2) of a dual-return frame."""
    folder = shared_data / "ouster"
    with sdk_open(str(folder / PCAP), meta=[str(folder / META)]) as src:
        single = next(iter(src))[0]
        info = src.sensor_info[0]
    dual_info = core.SensorInfo(info.to_json_string())
    dual_info.format.udp_profile_lidar = core.UDPProfileLidar.RNG19_RFL8_SIG16_NIR16_DUAL
    dual = core.LidarFrame(dual_info)
    rng = single.field("RANGE").astype(np.uint32)
    every_third = (np.arange(rng.shape[1])[None, :] % 3 == 0) & (rng > 0)
    second = np.where(every_third, rng + 500, 0).astype(np.uint32)
    dual.field("RANGE")[:] = rng
    dual.field("RANGE2")[:] = second
    dual.timestamp[:] = single.timestamp
    lut = core.XYZLut(info)
    first = frame_points(dual, lut)
    both = frame_points(dual, lut, returns="both")
    assert len(first) == int((rng > 0).sum())
    assert len(both) == len(first) + int((second > 0).sum())
    assert (both[:, 7] == 1).sum() == int((second > 0).sum())
    # A second return 0.5 m further lies 0.5 m further along the same beam.
    far = both[both[:, 7] == 1]
    index = {(c, r): k for k, (c, r) in enumerate(first[:, 5:7].astype(int).tolist())}
    near = first[[index[(c, r)] for c, r in far[:, 5:7].astype(int).tolist()]]
    assert np.allclose(np.linalg.norm(far[:, :3] - near[:, :3], axis=1), 0.5, atol=1e-3)


def test_pcap_without_metadata_is_a_one_line_error(shared_data: Path, tmp_path: Path) -> None:
    lone = tmp_path / "capture.pcap"
    shutil.copy(shared_data / "ouster" / PCAP, lone)
    with pytest.raises(SourceError, match="needs its metadata JSON: none beside it"):
        open_source(lone)
    result = CliRunner().invoke(app, ["detect", str(lone)])
    assert result.exit_code == 2
    assert "capture.json" in result.output and "--meta FILE" in result.output
    assert "Traceback" not in result.output
    # --meta FILE makes it readable.
    with open_source(lone, meta=shared_data / "ouster" / META) as src:
        assert len(next(iter(src)).points) == 27310


def test_metadata_of_another_sensor_is_a_one_line_error(shared_data: Path, tmp_path: Path) -> None:
    from rosbags.highlevel import AnyReader

    with AnyReader([shared_data / "ouster" / BAG]) as reader:
        conn = next(c for c in reader.connections if c.topic.endswith("metadata"))
        _, _, raw = next(iter(reader.messages(connections=[conn])))
        other = reader.deserialize(raw, conn.msgtype).data
    (tmp_path / "os0.json").write_text(other)
    pcap = shared_data / "ouster" / PCAP
    result = CliRunner().invoke(app, ["detect", str(pcap), "--meta", str(tmp_path / "os0.json")])
    assert result.exit_code == 2, result.output
    assert "is another sensor's (OS-0-128" in result.output and "Traceback" not in result.output
    (tmp_path / "bad.json").write_text(json.dumps({"not": "ouster"}))
    result = CliRunner().invoke(app, ["detect", str(pcap), "--meta", str(tmp_path / "bad.json")])
    assert result.exit_code == 2 and "not Ouster sensor metadata" in result.output


def test_os_presets_load_and_say_their_mount_is_an_estimate() -> None:
    from octonav.config import load_sensor, preset_path

    for name in ("os0", "os1", "os2"):
        assert "ESTIMATE" in preset_path(name, "sensors").read_text()
        assert load_sensor(name).mount.xyz[2] == pytest.approx(1.1)


def test_default_preset_follows_the_ouster_family(shared_data: Path) -> None:
    from octonav.runs.sensor_choice import default_preset

    with open_source(shared_data / "ouster" / BAG) as src:
        assert default_preset(src) == "os0"
    with open_source(shared_data / "ouster" / PCAP) as src:
        assert default_preset(src) == "os1"


def test_live_ouster_stream_from_a_replayed_pcap(shared_data: Path, tmp_path: Path) -> None:
    """`replay` of the Ouster pcap into `live --ouster`: frames assembled, processed, counted."""
    from octonav.runs.live.ouster_assembler import OusterAssembler
    from octonav.runs.replay import recording_packets
    from tests.octonav.test_live_support import check_accounting, read_outputs, streaming

    folder = shared_data / "ouster"
    packets = list(recording_packets(folder / PCAP))
    assert len(packets) == 64 and {len(p) for _, p in packets} == {6464}
    # The assembler alone: one frame per pass of the 64 packets, damaged datagrams counted.
    assembler = OusterAssembler(folder / META)
    scans = [assembler.feed(data, 1.0 + k * 1e-3, k * 1e-3) for k, (_, data) in
             enumerate(packets + [(0.0, b"\x00" * 6464), (0.0, b"short")] + packets)]  # fmt: skip
    done = [s for s in scans if s is not None]
    assert len(done) == 2 and [len(s.points) for s in done] == [27310, 27310]
    assert assembler.malformed == 2
    with streaming(tmp_path, lambda: packets, rate=1.0, duration_s=2.5,
                   ouster_meta=folder / META, perception="os1") as (live, _sender):  # fmt: skip
        summary = live.finish()
    outputs = read_outputs(tmp_path)
    check_accounting(summary, outputs)
    assert summary.scans_assembled >= 3 and summary.malformed_datagrams == 0


def test_live_ouster_needs_its_metadata(tmp_path: Path) -> None:
    args = ["live", "--ouster", "udp://127.0.0.1:0", "--target", "3", "0", "--duration", "0.1",
            "--out", str(tmp_path)]  # fmt: skip
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 2 and "--ouster needs --meta FILE" in result.output
    result = CliRunner().invoke(app, ["live", "--target", "3", "0", "--out", str(tmp_path)])
    assert result.exit_code == 2 and "give one of --velodyne" in result.output
