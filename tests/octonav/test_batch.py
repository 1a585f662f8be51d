"""`octonav batch` on a local two-worker Dask cluster: failures reported, complete runs skipped."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from dask.distributed import LocalCluster
from typer.testing import CliRunner

from octonav.cli import app
from octonav.runs.batch import folder_name
from octonav.sinks.bagio import pose_matrix, write_frames
from octonav.sources import Frame

runner = CliRunner()


def pole_bag(path: Path, fmt: str, frames: int = 4) -> Path:
    """Flat ground 0.6 m below the sensor and one pole at (2.5, 0.4)."""
    rng = np.random.default_rng(0)
    g = rng.uniform(-6, 6, (6000, 2))
    ground = np.c_[g, -0.6 + rng.normal(0, 0.01, len(g))]
    a, h = rng.uniform(0, 2 * np.pi, 800), rng.uniform(-0.6, 0.6, 800)
    scan = np.vstack([ground, np.c_[2.5 + 0.3 * np.cos(a), 0.4 + 0.3 * np.sin(a), h]])
    items = [Frame(stamp=1 + 0.1 * i, source="sim", topic="/points", frame_id="lidar",
                   points=scan.astype(np.float32), extrinsic=pose_matrix(0, 0, 0, z=0.6),
                   pose=pose_matrix(0, 0, 0)) for i in range(frames)]  # fmt: skip
    return write_frames(path, items, fmt=fmt)  # type: ignore[arg-type]


def test_batch_on_two_local_workers(tmp_path: Path) -> None:
    good1 = pole_bag(tmp_path / "a.bag", "ros1")
    good2 = pole_bag(tmp_path / "b_sqlite", "sqlite3")
    bad = tmp_path / "cut.bag"
    bad.write_bytes(good1.read_bytes()[:5000])  # truncated
    out = tmp_path / "batch"
    args = ["batch", str(good1), str(bad), str(good2), "--out", str(out), "--target", "4", "0"]
    cluster = LocalCluster(processes=True, host="127.0.0.1", dashboard_address=None,
                           n_workers=2, threads_per_worker=1)  # fmt: skip
    try:  # an existing cluster, by address
        result = runner.invoke(app, [*args, "--scheduler", cluster.scheduler_address])
        addresses = set(cluster.scheduler_info["workers"])
    finally:
        cluster.close()
    assert result.exit_code == 1, result.output  # one failed
    assert len(addresses) == 2 and all(a.startswith("tcp://127.0.0.1:") for a in addresses)
    rows = json.loads((out / "batch.json").read_text())["recordings"]
    assert [r["status"] for r in rows] == ["ok", "failed", "ok"]
    assert {r["worker"] for r in rows} <= addresses  # run on the cluster's workers
    assert rows[0]["frames"] == 4 and rows[2]["frames"] == 4 and rows[0]["seconds"] > 0
    assert str(bad) in rows[1]["error"] and "cannot open bag" in rows[1]["error"]
    assert (Path(rows[0]["results"]) / "plan.jsonl").is_file()
    assert (Path(rows[2]["results"]) / "annotated").is_dir()
    assert not list(out.glob("cut.bag-*/latest"))

    rerun = runner.invoke(app, [*args, "--workers", "2"])  # a local cluster of its own
    assert rerun.exit_code == 1
    rows = json.loads((out / "batch.json").read_text())["recordings"]
    assert [r["status"] for r in rows] == ["skipped", "failed", "skipped"]
    assert rows[0]["frames"] == 4


def test_folder_names_are_unique() -> None:
    taken: set[str] = set()
    names = [folder_name(Path(p), taken) for p in ("x/run.bag", "y/run.bag", "z/bag/metadata.yaml")]
    assert names == ["run.bag", "run.bag-2", "bag"]
    assert folder_name(Path("x/run.bag"), set(), "abc") == "run.bag-abc"
