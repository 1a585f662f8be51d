"""Batch results keyed by input path and settings; whole-file checks; stale parts; signals."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from dask.distributed import Client, LocalCluster

from octonav.runs.batch import run_batch
from octonav.sinks.results import DONE, is_complete
from tests.octonav.test_batch import pole_bag

OCTONAV = [sys.executable, "-c", "from octonav.cli import main; main()"]


@pytest.fixture(scope="module")
def client():  # noqa: ANN201
    cluster = LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                           host="127.0.0.1", dashboard_address=None)  # fmt: skip
    with Client(cluster) as c:
        yield c
    cluster.close()


def _settings(target: tuple[float, float] = (4.0, 0.0)) -> dict:
    return {"force": False, "plan": {"target": target, "frame": "odom", "robot": "octopus3",
                                     "config": None, "bag": False, "options": {}}}  # fmt: skip


def _batch(inputs: list[Path], out: Path, client: Client, **kw: object) -> list[dict]:
    report = run_batch(inputs, out, settings=_settings(**kw), client=client, show=False)  # type: ignore[arg-type]
    return report["recordings"]


def test_same_basename_swapped_never_takes_the_others_results(tmp_path: Path, client) -> None:  # noqa: ANN001
    """The defect: x/run.bag and y/run.bag swapped were each 'skipped' with the other's results."""
    (tmp_path / "x").mkdir()
    (tmp_path / "y").mkdir()
    x = pole_bag(tmp_path / "x" / "run.bag", "ros1", frames=4)
    y = pole_bag(tmp_path / "y" / "run.bag", "ros1", frames=3)
    out = tmp_path / "out"
    first = _batch([x, y], out, client)
    assert [r["status"] for r in first] == ["ok", "ok"] and [r["frames"] for r in first] == [4, 3]
    swapped = _batch([y, x], out, client)
    assert [r["status"] for r in swapped] == ["skipped", "skipped"]
    assert [r["frames"] for r in swapped] == [3, 4]
    for row in swapped:
        assert json.loads((Path(row["results"]) / DONE).read_text())["input"] == row["input"]
    other = _batch([x], out, client, target=(2.0, 1.0))  # another target: never skipped
    assert other[0]["status"] == "ok" and other[0]["results"] not in {
        r["results"] for r in swapped}  # fmt: skip


def test_truncated_file_makes_results_incomplete(tmp_path: Path, client) -> None:  # noqa: ANN001
    """The defect: a truncated joints.csv still counted as complete. Now it is redone."""
    bag = pole_bag(tmp_path / "a.bag", "ros1")
    out = tmp_path / "out"
    row = _batch([bag], out, client)[0]
    run = Path(row["results"])
    files = json.loads((run / DONE).read_text())["files"]
    assert {"obstacles.jsonl", "plan.jsonl", "joints.csv", "timing.json"} <= set(files)
    assert is_complete(run)
    joints = run / "joints.csv"
    joints.write_bytes(joints.read_bytes()[: joints.stat().st_size // 2])
    assert not is_complete(run)
    again = _batch([bag], out, client)[0]
    assert again["status"] == "ok" and is_complete(Path(again["results"]))


def test_stale_part_folders_removed(tmp_path: Path, client) -> None:  # noqa: ANN001
    """`.part` folders a killed batch left behind are removed by the next run."""
    bag = pole_bag(tmp_path / "a.bag", "ros1")
    out = tmp_path / "out"
    stale = out / "a.bag-0123456789" / ".20250101-000000-000000.part"
    stale.mkdir(parents=True)
    (stale / "obstacles.jsonl").write_text('{"stamp": 1}\n')
    _batch([bag], out, client)
    assert not stale.exists() and not list(out.glob("*/.*.part"))


def test_sigterm_writes_batch_json_with_unfinished(tmp_path: Path) -> None:
    """The defect: after SIGTERM no batch.json. Now it is written, the unfinished marked."""
    bags = [pole_bag(tmp_path / f"b{i}.bag", "ros1", frames=30) for i in range(4)]
    out = tmp_path / "out"
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[2])}
    proc = subprocess.Popen(
        [*OCTONAV, "batch", *map(str, bags), "--out", str(out), "--target", "4", "0",
         "--workers", "1"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
    )  # fmt: skip
    try:
        deadline = time.monotonic() + 120
        while not list(out.glob("*/.*.part")) and not list(out.glob("*/latest")):
            assert time.monotonic() < deadline and proc.poll() is None, proc.stderr
            time.sleep(0.05)
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 128 + signal.SIGTERM, err
    assert err.count("error:") == 1 and "interrupted by SIGTERM" in err
    report = json.loads((out / "batch.json").read_text())
    statuses = [r["status"] for r in report["recordings"]]
    assert report["interrupted_by"] == "SIGTERM" and "unfinished" in statuses
    assert len(statuses) == 4 and set(statuses) <= {"ok", "unfinished"}
