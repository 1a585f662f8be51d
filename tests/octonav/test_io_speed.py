"""What the issue-17 speed work must not change: decoded points, figures' circles, config
classes; what it promises about start-up (a command imports only what it runs); rosbags left
unpatched by ouster-sdk."""

from __future__ import annotations

import json
import pickle
import subprocess
import sys
from pathlib import Path

import numpy as np
import velodyne_decoder as vd
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from octonav.sinks.plots import SEEN_GRID_M, distinct_circles
from octonav.sources import open_source
from octonav.sources.rosbag import RosbagSource
from octonav.sources.velodyne import ScanDecoding, VelodyneSettings
from octonav.sources.velodyne_cdr import parse_scan

REPO = Path(__file__).resolve().parents[2]
VLP16 = "velodyne_vlp16_rosbag2"


def test_scan_decoding_equals_the_decoders_own_packet_vector(shared_data: Path) -> None:
    # Packets read straight from the CDR bytes, checked, then decoded: on a good recording the
    # points must be exactly those of velodyne_decoder's own route, nothing dropped or moved.
    decoding = ScanDecoding(VelodyneSettings())
    with RosbagSource(shared_data / VLP16 / "1673400471837873222") as source:
        raws = [raw for _, _, raw in source.raw_messages()]
    assert len(raws) == 4
    for raw in raws:
        scan = parse_scan(raw, ros1=False)
        assert scan is not None
        ours = decoding.decode(scan.packets, scan.stamps, where="test")
        pairs = zip(scan.stamps.tolist(), scan.packets, strict=True)
        vector = vd.PacketVector([vd.VelodynePacket(t, bytes(p)) for t, p in pairs])
        _, theirs = vd.ScanDecoder(vd.Config(model=vd.Model.VLP16, min_range=0.3)).decode(vector)
        assert ours.shape == theirs.shape and len(ours) > 10_000
        assert np.array_equal(ours, np.asarray(theirs, dtype=np.float32))


@settings(max_examples=60, deadline=None)
@given(
    arrays(
        np.float64,
        st.tuples(st.integers(0, 40), st.just(3)),
        elements=st.floats(-0.05, 0.05, allow_nan=False),
    ),  # fmt: skip
    st.integers(1, 4),
)
def test_distinct_circles_drops_only_repeats(circles: np.ndarray, copies: int) -> None:
    stacked = np.vstack([circles] * copies)
    kept = distinct_circles(stacked)
    keys = np.round(stacked / SEEN_GRID_M).astype(np.int64)
    kept_keys = np.round(kept / SEEN_GRID_M).astype(np.int64)
    # every circle has one representative, no two kept ones share a cell, kept ones are inputs
    assert {tuple(k) for k in keys} == {tuple(k) for k in kept_keys}
    assert len({tuple(k) for k in kept_keys}) == len(kept)
    assert all((stacked == row).all(axis=1).any() for row in kept)
    if len(circles):
        assert np.array_equal(kept[0], stacked[0])  # order kept: the first seen first


def test_robot_config_lives_apart_but_is_the_same_class() -> None:
    import octonav.config as config
    from octonav.robot_config import RobotConfig

    assert config.RobotConfig is RobotConfig
    robot = config.load_robot()
    assert isinstance(robot, RobotConfig) and robot.name == "octopus3"
    assert pickle.loads(pickle.dumps(robot)) == robot  # Dask ships it to workers


def _modules_after(code: str) -> set[str]:
    # A fresh interpreter (this repository first on its path): the modules `code` left loaded.
    done = subprocess.run(
        [sys.executable, "-c", f"{code}\nimport sys, json; print(json.dumps(sorted(sys.modules)))"],
        capture_output=True, text=True, cwd=REPO, check=True,
        env={"PYTHONPATH": str(REPO), "PATH": "/usr/bin:/bin"},
    )  # fmt: skip
    return set(json.loads(done.stdout.strip().splitlines()[-1]))


HEAVY_FOR_DETECT = {"rosbags", "velodyne_decoder", "dpkt", "planning", "locomotion",
                    "matplotlib", "kiss_icp", "open3d", "dask", "ouster"}  # fmt: skip


def test_help_imports_no_stage_and_no_reader() -> None:
    loaded = _modules_after(
        "from typer.testing import CliRunner\nfrom octonav.cli import app\n"
        "assert CliRunner().invoke(app, ['--help']).exit_code == 0"
    )
    roots = {name.split(".")[0] for name in loaded}
    assert not roots & (HEAVY_FOR_DETECT | {"numpy", "perception", "pydantic", "scipy"})


def test_pcd_detect_imports_no_bag_reader_planner_or_plots(shared_data: Path) -> None:
    pcd = shared_data / VLP16 / "1673400472138016708.pcd"
    loaded = _modules_after(
        "from typer.testing import CliRunner\nfrom octonav.cli import app\n"
        f"r = CliRunner().invoke(app, ['detect', {str(pcd)!r}, '--config', 'vlp16'])\n"
        "assert r.exit_code == 0 and '\"obstacles\"' in r.output, r.output"
    )
    roots = {name.split(".")[0] for name in loaded}
    assert "perception" in roots and not roots & HEAVY_FOR_DETECT


def test_lazy_registry_opens_every_kind(shared_data: Path) -> None:
    from octonav.sources import SOURCES

    assert list(SOURCES) == ["rosbag", "kitti", "pointcloud", "depth", "velodyne-pcap", "ouster"]
    assert all(SOURCES[name].name == name for name in SOURCES)
    with open_source(shared_data / VLP16 / "1673400472138016708.pcd") as source:
        assert source.name == "pointcloud" and len(next(iter(source)).points) > 10_000
    with open_source(shared_data / VLP16 / "1673400471837873222", kind="rosbag") as source:
        assert isinstance(source, RosbagSource)


def test_mcap_still_opens_after_an_ouster_bag(shared_data: Path, tmp_path: Path) -> None:
    # ouster-sdk patches rosbags' readers process-wide when it opens a bag; a later .mcap in the
    # same process (a Dask worker's next recording) must still read.
    from rosbags.highlevel import AnyReader

    from octonav.sinks.bagio import BagWriter

    before = AnyReader.__init__
    with open_source(shared_data / "ouster" / "512x10_raw.bag") as source:
        assert source.name == "ouster" and len(next(iter(source)).points) > 1000
    assert AnyReader.__init__ is before
    cloud = np.c_[np.random.default_rng(0).normal(size=(100, 3)), np.ones(100)]
    with BagWriter(tmp_path / "rec", fmt="mcap") as bag:
        bag.pointcloud("/points", 1.0, cloud.astype(np.float32), frame_id="lidar")
    with open_source(tmp_path / "rec") as source:
        assert len(next(iter(source)).points) == 100
