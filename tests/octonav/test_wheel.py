"""The built wheel works on its own: installed into a fresh venv, run from outside the checkout."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import sysconfig
import venv
import zipfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def installed(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A fresh venv holding only the wheel; the dependencies come from the test venv by path.

    The dependencies are made visible with a `.pth` line naming the test venv's site-packages:
    a plain path line does not run that folder's own `.pth` files, so the editable install of
    the checkout stays invisible and `import octonav` can only find the wheel.
    """
    root = tmp_path_factory.mktemp("wheel")
    dist = root / "dist"
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "-q", "--no-deps",
         "-w", str(dist), str(REPO)],
        check=True, cwd=root, capture_output=True, env=_clean_env(),
    )  # fmt: skip
    (wheel,) = dist.glob("octonav-*.whl")
    with zipfile.ZipFile(wheel) as archive:
        shipped = set(archive.namelist())
    assert "octonav/presets/robots/octopus3.yaml" in shipped
    assert not any(name.startswith(("tests/", "datasets/", "pipeline/")) for name in shipped)
    env_dir = root / "venv"
    venv.EnvBuilder(with_pip=False).create(env_dir)
    python = env_dir / "bin" / "python"
    subprocess.run(
        [sys.executable, "-m", "pip", "--python", str(python), "install", "-q", "--no-deps",
         "--no-index", str(wheel)],
        check=True, cwd=root, capture_output=True, env=_clean_env(),
    )  # fmt: skip
    site = Path(
        subprocess.check_output(
            [python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
            text=True,
            env=_clean_env(),
        ).strip()
    )
    (site / "test-deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    return env_dir


def _clean_env() -> dict[str, str]:
    """The environment without what would put the checkout on the path."""
    return {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}


def _run(env_dir: Path, *args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    env = _clean_env()
    return subprocess.run(
        [str(env_dir / "bin" / "octonav"), *args], cwd=cwd, env=env, text=True,
        capture_output=True, timeout=600,
    )  # fmt: skip


def test_wheel_holds_the_presets_and_no_checkout_paths(installed: Path) -> None:
    python = installed / "bin" / "python"
    out = subprocess.check_output(
        [python, "-c", "import octonav, octonav.config as c; print(octonav.__file__); "
         "print(c.preset_names('robots'), c.preset_names('sensors'), c.preset_names('scenarios'))"],
        text=True, cwd=installed, env=_clean_env(),
    )  # fmt: skip
    where, names = out.splitlines()
    assert str(REPO) not in where, where  # the wheel's copy, not the checkout's
    assert "octopus3" in names and "vlp16" in names and "experiment4" in names


def test_commands_run_from_outside_the_checkout(
    installed: Path, shared_data: Path, tmp_path: Path
) -> None:
    work = tmp_path / "elsewhere"
    work.mkdir()
    dumped = _run(installed, "dump-config", cwd=work)
    assert dumped.returncode == 0, dumped.stderr
    assert "planner:" in dumped.stdout
    # a preset that extends another (os1 extends vlp16), resolved inside the installed package
    ouster = _run(installed, "dump-config", "--sensor", "os1", cwd=work)
    assert ouster.returncode == 0, ouster.stderr
    assert "max_tilt_deg" in ouster.stdout and "extends" not in ouster.stdout

    demo = _run(installed, "demo", "--out", "demo", cwd=work)
    assert demo.returncode == 0, demo.stderr
    summary = json.loads((work / "demo" / "summary.json").read_text())
    assert summary["reached"] is True

    tum = shared_data / "tum_rgbd_open3d"
    frames = {
        "kinect-v1": [str(tum / "TUM_depth.png"), "--intrinsics",
                      str(tum / "camera_primesense.json")],
        "vlp16": [str(shared_data / "velodyne_vlp16_rosbag2" / "1673400472138016708.pcd")],
        "kitti-hdl64": [str(shared_data / "semantickitti_seq00" / "velodyne" / "000000.bin")],
    }  # fmt: skip
    for preset, source in frames.items():
        done = _run(installed, "detect", source[0], *source[1:], "--config", preset,
                    "--out", f"{preset}.jsonl", cwd=work)  # fmt: skip
        assert done.returncode == 0, f"{preset}: {done.stderr}"
        (line,) = (work / f"{preset}.jsonl").read_text().splitlines()
        assert json.loads(line)["frame_id"] == "base_link"

    unknown = _run(installed, "detect", frames["vlp16"][0], "--config", "nope", cwd=work)
    assert unknown.returncode == 2
    assert "kinect-v1" in unknown.stderr and "vlp16" in unknown.stderr  # the real choices

    sim = _run(installed, "simulate", "experiment4", "--max-cycles", "1", "--duration", "0.1",
               "--out", "exp4",
               cwd=work)  # fmt: skip
    assert sim.returncode == 0, sim.stderr
    assert (work / "exp4" / "metadata.yaml").is_file()
    assert (work / "exp4.truth.json").is_file()
