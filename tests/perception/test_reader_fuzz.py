"""Fuzzing every file reader: random, truncated and bit-flipped files give a clear
`SensorFileError` or valid finite points — never another exception, a hang or inf/NaN."""

from __future__ import annotations

import json
import tempfile
from collections.abc import Callable
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from perception import SensorFileError
from perception.io import read_depth_image, read_intrinsics, read_kitti_bin, read_point_cloud
from tests.perception import files

SEEDS: dict[str, bytes] = {
    "ascii.pcd": files.pcd(files.cloud(), "ascii"),
    "binary.pcd": files.pcd(files.cloud(), "binary"),
    "compressed.pcd": files.pcd(files.cloud(), "binary_compressed"),
    "ascii.ply": files.ply(files.cloud(), "ascii"),
    "le.ply": files.ply(files.cloud(), "binary_little_endian"),
    "be.ply": files.ply(files.cloud(), "binary_big_endian"),
    "scan.bin": files.kitti(files.cloud()),
    "depth.png": files.depth_png(),
    "depth.tiff": files.depth_png(suffix=".tiff"),
    "intrinsics.json": b'{"width": 640, "height": 480, "intrinsic_matrix": '
                       b"[525, 0, 0, 0, 525, 0, 319.5, 239.5, 1]}",
    "intrinsics.txt": b"525 525 319.5 239.5 640 480",
}  # fmt: skip
FUZZ = settings(max_examples=60, deadline=2000, suppress_health_check=[HealthCheck.too_slow],
                derandomize=True)  # fmt: skip


def _mutations(seed: bytes) -> st.SearchStrategy[bytes]:
    truncated = st.integers(0, len(seed)).map(lambda n: seed[:n])
    flipped = st.lists(st.tuples(st.integers(0, len(seed) - 1), st.integers(0, 7)),
                       min_size=1, max_size=8).map(lambda flips: _flip(seed, flips))  # fmt: skip
    spliced = st.tuples(st.integers(0, len(seed)), st.binary(max_size=64)).map(
        lambda cut: seed[: cut[0]] + cut[1] + seed[cut[0] :])  # fmt: skip
    return st.one_of(truncated, flipped, spliced, st.binary(max_size=2048))


def _flip(seed: bytes, flips: list[tuple[int, int]]) -> bytes:
    data = bytearray(seed)
    for index, bit in flips:
        data[index] ^= 1 << bit
    return bytes(data)


def _check(name: str, data: bytes, read: Callable[[Path], object]) -> None:
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / name
        path.write_bytes(data)
        try:
            result = read(path)
        except SensorFileError as exc:
            assert str(path) in str(exc) and "\n" not in str(exc)
            return
    if isinstance(result, np.ndarray):
        assert result.dtype == np.float32
        if result.ndim == 2 and name.endswith((".png", ".tiff")):  # depth: NaN marks invalid
            valid = result[~np.isnan(result)]
            assert np.isfinite(valid).all() and (valid > 0).all()
        else:
            assert np.isfinite(result).all()
    else:  # intrinsics
        assert all(np.isfinite([result.fx, result.fy, result.cx, result.cy]))  # type: ignore[attr-defined]


def _fuzz(name: str, read: Callable[[Path], object]) -> Callable[[], None]:
    @FUZZ
    @given(data=_mutations(SEEDS[name]))
    def test(data: bytes) -> None:
        _check(name, data, read)

    test.__doc__ = f"{name} mutated: a clear error or finite values"
    return test


test_fuzz_ascii_pcd = _fuzz("ascii.pcd", read_point_cloud)
test_fuzz_binary_pcd = _fuzz("binary.pcd", read_point_cloud)
test_fuzz_compressed_pcd = _fuzz("compressed.pcd", read_point_cloud)
test_fuzz_ascii_ply = _fuzz("ascii.ply", read_point_cloud)
test_fuzz_le_ply = _fuzz("le.ply", read_point_cloud)
test_fuzz_be_ply = _fuzz("be.ply", read_point_cloud)
test_fuzz_kitti = _fuzz("scan.bin", read_kitti_bin)
test_fuzz_depth_png = _fuzz("depth.png", read_depth_image)
test_fuzz_depth_tiff = _fuzz("depth.tiff", read_depth_image)
test_fuzz_intrinsics_json = _fuzz("intrinsics.json", read_intrinsics)
test_fuzz_intrinsics_txt = _fuzz("intrinsics.txt", read_intrinsics)


def test_seeds_are_valid() -> None:
    """Each unmutated seed reads (so the fuzzing starts from real files)."""
    readers = {".pcd": read_point_cloud, ".ply": read_point_cloud, ".bin": read_kitti_bin,
               ".png": read_depth_image, ".tiff": read_depth_image, ".json": read_intrinsics,
               ".txt": read_intrinsics}  # fmt: skip
    for name, data in SEEDS.items():
        with tempfile.TemporaryDirectory() as folder:
            path = Path(folder) / name
            path.write_bytes(data)
            result = readers[path.suffix](path)
            assert result is not None


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow],
          derandomize=True)  # fmt: skip
@given(data=_mutations(SEEDS["binary.pcd"]), suffix=st.sampled_from([".pcd", ".ply", ".bin"]))
def test_fuzz_detect_cli_exit_2_or_json(data: bytes, suffix: str) -> None:
    """Through `octonav detect`: exit 2 with one `error:` line, or exit 0 with JSON lines."""
    from typer.testing import CliRunner

    from octonav.cli import app

    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / f"fuzz{suffix}"
        path.write_bytes(data)
        result = CliRunner().invoke(app, ["detect", str(path), "--config", "vlp16"])
    assert result.exit_code in (0, 2), result.output
    assert "Traceback" not in result.output
    if result.exit_code == 2:
        errors = [line for line in result.stderr.splitlines() if line.strip()]
        assert len(errors) == 1 and errors[0].startswith("error:") and result.stdout == ""
    else:
        for line in result.stdout.splitlines():
            assert "NaN" not in line and "Infinity" not in line
            assert json.loads(line)["frame_id"] == "base_link"
