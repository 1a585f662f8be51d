"""16-bit PGM depth (P5) read like the PNG/TIFF, header checked; --depth-scale in files and bags."""

from __future__ import annotations

import shutil
from pathlib import Path

import cv2
import numpy as np
import pytest
from typer.testing import CliRunner

from octonav.cli import app
from octonav.sinks.bagio import BagWriter
from octonav.sources import open_source
from perception.errors import SensorFileError
from perception.io import read_depth_image, read_pgm16

TUM = "tum_rgbd_open3d"


def write_pgm(path: Path, image: np.ndarray, *, maxval: int = 65535, comment: bool = True) -> None:
    """A Netpbm P5 file: big-endian 16-bit samples."""
    head = b"P5\n" + (b"# depth in units of 1/5000 m\n" if comment else b"")
    head += f"{image.shape[1]} {image.shape[0]}\n{maxval}\n".encode()
    path.write_bytes(head + image.astype(">u2").tobytes())


def test_pgm_reads_like_the_png(shared_data: Path, tmp_path: Path) -> None:
    png = cv2.imread(str(shared_data / TUM / "TUM_depth.png"), cv2.IMREAD_UNCHANGED)
    write_pgm(tmp_path / "TUM_depth.pgm", png)
    np.testing.assert_array_equal(read_pgm16(tmp_path / "TUM_depth.pgm"), png)
    a = read_depth_image(tmp_path / "TUM_depth.pgm", depth_scale=5000.0)
    b = read_depth_image(shared_data / TUM / "TUM_depth.png", depth_scale=5000.0)
    np.testing.assert_array_equal(np.isnan(a), np.isnan(b))
    np.testing.assert_array_equal(a[~np.isnan(a)], b[~np.isnan(b)])


def test_pgm_frames_through_detect(shared_data: Path, tmp_path: Path) -> None:
    """As a file through the depth source and `detect`, with --depth-scale and the intrinsics."""
    png = cv2.imread(str(shared_data / TUM / "TUM_depth.png"), cv2.IMREAD_UNCHANGED)
    write_pgm(tmp_path / "TUM_depth.pgm", png, comment=False)
    shutil.copy(shared_data / TUM / "camera_primesense.json", tmp_path / "camera.json")
    with open_source(tmp_path / "TUM_depth.pgm", depth_scale=5000.0) as src:
        (frame,) = list(src)
    assert np.nanmax(frame.depth) == pytest.approx(png.max() / 5000.0)
    result = CliRunner().invoke(app, ["detect", str(tmp_path / "TUM_depth.pgm"),
                                      "--depth-scale", "5000"])  # fmt: skip
    assert result.exit_code == 0, result.output
    assert '"obstacles"' in result.output


@pytest.mark.parametrize(
    "body, message",
    [
        (b"P2\n2 2\n65535\n1 2 3 4\n", "not a binary PGM"),
        (b"P5\n2 2\n255\n" + bytes(4), "8-bit PGM"),
        (b"P5\n2 2\n65535\n" + bytes(6), r"holds 6 \(truncated\?\)"),
        (b"P5\n2 2\n1000\n" + np.array([1, 2, 3, 4000], ">u2").tobytes(), "exceeds maxval 1000"),
        (b"P5\n2 2\n70000\n" + bytes(8), "maxval 70000 outside"),
    ],
)
def test_bad_pgm_headers_are_errors(tmp_path: Path, body: bytes, message: str) -> None:
    path = tmp_path / "d.pgm"
    path.write_bytes(body)
    with pytest.raises(SensorFileError, match=message):
        read_depth_image(path)


def test_depth_scale_applies_to_16bit_images_in_bags(shared_data: Path, tmp_path: Path) -> None:
    from perception.io import read_intrinsics

    png = cv2.imread(str(shared_data / TUM / "TUM_depth.png"), cv2.IMREAD_UNCHANGED)
    intrinsics = read_intrinsics(shared_data / TUM / "camera_primesense.json")
    with BagWriter(tmp_path / "depth.bag") as bag:
        # image_msg takes metres and writes 16UC1 millimetres: the raw values stay those of the PNG
        bag.depth("/camera/depth/image_raw", 1.0, png / 1000.0, intrinsics, frame_id="camera")
    with open_source(tmp_path / "depth.bag") as src:
        (mm,) = list(src)
    with open_source(tmp_path / "depth.bag", depth_scale=5000.0) as src:
        (tum,) = list(src)
    assert np.nanmax(mm.depth) == pytest.approx(png.max() / 1000.0)
    assert np.nanmax(tum.depth) == pytest.approx(png.max() / 5000.0)
    result = CliRunner().invoke(app, ["detect", str(tmp_path / "depth.bag"), "--depth-scale",
                                      "-5"])  # fmt: skip
    assert result.exit_code == 2 and "--depth-scale -5.0: must be > 0" in (result.output)
