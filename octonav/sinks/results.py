"""Results folders (timestamped, `latest` link, config beside), timing tables, annotated bags."""

from __future__ import annotations

import datetime as dt
import hashlib
import os
import shutil
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from rich.console import Console
from rich.table import Table

from octonav.sinks.bagio import BagWriter, pointcloud2_msg
from octonav.sinks.strict_json import dumps
from octonav.sources import Source
from octonav.sources.rosbag import RosbagSource

DONE = "done.json"
OBSTACLES_TOPIC = "/octonav/obstacles"
PLAN_TOPIC = "/octonav/plan"


class RunFolder:
    """`OUT/<stamp>/` built as `OUT/.<stamp>.part` and renamed when whole; `OUT/latest` links it."""

    def __init__(self, out: Path | str, *, name: str | None = None) -> None:
        self.out = Path(out)
        self.name = name or dt.datetime.now().strftime("%Y%m%d-%H%M%S-%f")
        self.final = self.out / self.name
        self.path = self.out / f".{self.name}.part"

    def __enter__(self) -> RunFolder:
        if self.out.exists() and not self.out.is_dir():
            raise NotADirectoryError(f"{self.out}: --out must be a folder (runs go inside it)")
        self.path.mkdir(parents=True, exist_ok=False)
        return self

    def __exit__(self, kind: type[BaseException] | None, *_: Any) -> None:
        if kind is not None:
            shutil.rmtree(self.path, ignore_errors=True)
            return
        os.replace(self.path, self.final)
        link = self.out / f".latest.{os.getpid()}"
        link.unlink(missing_ok=True)
        link.symlink_to(self.name)
        os.replace(link, self.out / "latest")

    def file(self, name: str) -> Path:
        """A path inside the (temporary) run folder."""
        return self.path / name


def latest_complete(out: Path | str) -> Path | None:
    """The `latest` run under `out` if it finished and every file it lists is whole, else None."""
    latest = Path(out) / "latest"
    if not (latest / DONE).is_file():
        return None
    run = latest.resolve()
    return run if is_complete(run) else None


def file_manifest(folder: Path, *, skip: tuple[str, ...] = (DONE,)) -> dict[str, dict[str, Any]]:
    """Every file under `folder` (relative name → bytes and sha256), for `done.json`."""
    out: dict[str, dict[str, Any]] = {}
    for path in sorted(folder.rglob("*")):
        name = path.relative_to(folder).as_posix()
        if path.is_file() and name not in skip:
            out[name] = {"bytes": path.stat().st_size, "sha256": _sha256(path)}
    return out


def is_complete(run: Path) -> bool:
    """True when `done.json` parses and every file it lists has its size and hash."""
    import json

    try:
        files = json.loads((run / DONE).read_text())["files"]
        return isinstance(files, dict) and all(
            (run / name).is_file() and (run / name).stat().st_size == entry["bytes"]
            and _sha256(run / name) == entry["sha256"]
            for name, entry in files.items()
        )  # fmt: skip
    except (OSError, ValueError, KeyError, TypeError):
        return False


def _sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with path.open("rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def save_config(path: Path, **sections: Any) -> None:
    """The configuration used, as YAML (pydantic models dumped)."""
    data = {k: v.model_dump(mode="json") if hasattr(v, "model_dump") else v
            for k, v in sections.items()}  # fmt: skip
    path.write_text(yaml.safe_dump(data, sort_keys=False))


def timing_summary(samples: dict[str, list[float]]) -> dict[str, dict[str, float]]:
    """Per stage: median, mean, p95 and count of millisecond samples."""
    out = {}
    for stage, values in samples.items():
        arr = np.asarray(values, dtype=float)
        if arr.size:
            out[stage] = {
                "median_ms": float(np.median(arr)),
                "mean_ms": float(arr.mean()),
                "p95_ms": float(np.percentile(arr, 95)),
                "count": int(arr.size),
            }
    return out


def timing_table(summary: dict[str, dict[str, float]], *, title: str = "Per-stage timing") -> Table:
    """A rich table of `timing_summary`."""
    table = Table(title=title)
    for column in ("stage", "median ms", "mean ms", "p95 ms", "n"):
        table.add_column(column, justify="left" if column == "stage" else "right")
    for stage, row in summary.items():
        table.add_row(stage, f"{row['median_ms']:.3f}", f"{row['mean_ms']:.3f}",
                      f"{row['p95_ms']:.3f}", str(row["count"]))  # fmt: skip
    return table


def print_table(table: Table) -> None:
    """Print to stderr (stdout may carry JSON lines)."""
    Console(stderr=True).print(table)


def write_jsonl(path: Path, records: Iterable[dict[str, Any]]) -> None:
    """One JSON object per line (strict JSON: non-finite numbers are null with a reason)."""
    with path.open("w") as handle:
        for record in records:
            handle.write(dumps(record) + "\n")


class JsonLinesWriter:
    """A JSON-lines file appended and flushed line by line, so a killed run leaves whole lines."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.handle = path.open("w")
        self.count = 0

    def write(self, record: dict[str, Any]) -> None:
        """Append one record, flushed."""
        self.handle.write(dumps(record) + "\n")
        self.handle.flush()
        self.count += 1

    def close(self) -> None:
        """Flush to disk and close."""
        if not self.handle.closed:
            self.handle.flush()
            os.fsync(self.handle.fileno())
            self.handle.close()


def annotated_bag_name(source: Source) -> tuple[str, str]:
    """File name and format of the annotated bag: the input's format, mcap for non-bag files."""
    if isinstance(source, RosbagSource):
        if source.ros1:
            return "annotated.bag", "ros1"
        storage = "mcap" if source.path.suffix == ".mcap" else _ros2_storage(source.path)
        return "annotated", storage
    return "annotated", "mcap"


def _ros2_storage(path: Path) -> str:
    folder = path.parent if path.is_file() else path
    meta = yaml.safe_load((folder / "metadata.yaml").read_text())
    storage = meta["rosbag2_bagfile_information"]["storage_identifier"]
    return "mcap" if storage == "mcap" else "sqlite3"


def missing_transforms(
    source: Source, results: list[Any], *, frame: str, extrinsic: np.ndarray
) -> list[tuple[str, str, np.ndarray]]:
    """Static transforms the viewer needs but the input lacks: `frame ← base_link` (a robot
    that never moved) and `base_link ← sensor` (the perception config's mount)."""
    from octonav.sinks.bagio import pose_matrix

    first = results[0]
    out = []
    if getattr(first, "moved", None) is False:
        out.append((frame, "base_link", pose_matrix(*first.pose)))
    if getattr(first, "extrinsic", None) is None and first.frame.frame_id != "base_link":
        out.append(("base_link", first.frame.frame_id, extrinsic))
    return out


def write_annotated_bag(
    path: Path, fmt: str, source: Source, results: list[Any], *, frame: str,
    static: list[tuple[str, str, np.ndarray]] = (),  # type: ignore[assignment]
) -> None:  # fmt: skip
    """The input's messages (bags) or frames (files), plus obstacle markers and the plan path;
    `static` transforms are added on /tf_static at the first frame's time."""
    with BagWriter(path, fmt=fmt) as bag:  # type: ignore[arg-type]
        if static:
            bag.tf(results[0].frame.stamp, static, static=True)
        if isinstance(source, RosbagSource):
            for conn, time_ns, raw in source.raw_messages():
                msgdef = (conn.msgdef.data, conn.digest) if bag.fmt == "ros1" else None
                if bag.fmt != "ros1" and conn.msgtype not in bag.store.types:
                    msgdef = (conn.msgdef.data, conn.digest)
                bag.write_raw(conn.topic, conn.msgtype, time_ns * 1e-9, raw, msgdef=msgdef)
        for result in results:
            item = result.frame
            if not isinstance(source, RosbagSource) and item.points is not None:
                msg = pointcloud2_msg(bag.store, item.stamp, item.points[:, :4],
                                      frame_id=item.frame_id)  # fmt: skip
                bag.write("/points", item.stamp, msg)
            if getattr(result, "estimated", False):  # a pose the input lacks (LiDAR odometry)
                from octonav.sinks.bagio import pose_matrix

                bag.tf(item.stamp, [(frame, "base_link", pose_matrix(*result.pose))])
            bag.markers(OBSTACLES_TOPIC, item.stamp, result.obstacles_map[:, :3], frame_id=frame)
            if result.plan is not None and len(result.plan.steps):
                path_xy = np.vstack([result.pose[:2], result.plan.steps])
                bag.path_plan(PLAN_TOPIC, item.stamp, path_xy, frame_id=frame)
