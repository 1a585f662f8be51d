"""Perception A/B: this tree's `detect` against an earlier commit's, interleaved frame by frame.

Run: `python benchmarks/perception_ab.py [--rev 99a8bfa] [--rounds 12]`. The earlier commit's
`perception/` is extracted with `git archive` into a temporary package `perception_old`, and
both run on the same inputs in alternation, so a busy machine slows both alike: the ratio
new/old is the figure (absolute times are noisy). Checks that labels and circles agree and
writes `benchmarks/results/perception_ab.json` with the machine's load.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import io  # noqa: E402
import json  # noqa: E402
import re  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tarfile  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

REPO = Path(__file__).resolve().parent.parent
sys.path[0] = str(REPO)

import numpy as np  # noqa: E402

from octonav.config import load_sensor  # noqa: E402
from perception import PerceptionConfig, detect  # noqa: E402
from perception.io import read_depth_image, read_intrinsics, read_kitti_bin  # noqa: E402

SHARED = REPO.parent / "shared" / "data"
RESULTS = REPO / "benchmarks" / "results" / "perception_ab.json"


def old_detect(rev: str, into: Path):  # type: ignore[no-untyped-def]
    """`detect` of `rev`'s perception package, imported as `perception_old` from `into`."""
    blob = subprocess.run(
        ["git", "-C", str(REPO), "archive", rev, "perception"], check=True, capture_output=True
    ).stdout
    with tarfile.open(fileobj=io.BytesIO(blob)) as tar:
        tar.extractall(into, filter="data")
    package = into / "perception_old"
    (into / "perception").rename(package)
    for source in package.glob("*.py"):
        text = re.sub(r"\b(from|import) perception\b", r"\1 perception_old", source.read_text())
        source.write_text(text)
    sys.path.insert(0, str(into))
    from perception_old.detection import detect as previous

    return previous


def inputs() -> dict[str, tuple[list[np.ndarray], PerceptionConfig, dict]]:
    """The benchmark's real inputs plus its raycast VLP-16 yard."""
    import importlib.util

    spec = importlib.util.spec_from_file_location(
        "bench_perception", REPO / "benchmarks/perception.py"
    )
    assert spec is not None and spec.loader is not None
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)  # its vlp16_scene: the same yard as the main benchmark
    kitti = [read_kitti_bin(SHARED / f"semantickitti_seq00/velodyne/00000{i}.bin") for i in (0, 1)]
    tum = read_depth_image(SHARED / "tum_rgbd_open3d/TUM_depth.png", depth_scale=5000)
    tum_cfg = load_sensor("kinect-v1").with_updates(
        mount={"xyz": [0, 0, 1.75], "rpy_deg": [0, 27, 0]}
    )
    tum_intr = read_intrinsics(SHARED / "tum_rgbd_open3d/camera_primesense.json")
    return {
        "SemanticKITTI HDL-64E (2 scans)": (kitti, load_sensor("kitti-hdl64"), {}),
        "TUM Kinect 640x480 (real)": ([tum], tum_cfg, {"intrinsics": tum_intr}),
        "VLP-16 raycast yard": ([bench.vlp16_scene()[0]], load_sensor("vlp16"), {}),
    }


def main() -> None:
    """Interleave, print, write the JSON."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--rev", default="99a8bfa", help="the earlier commit (default: before 17.1)"
    )
    parser.add_argument("--rounds", type=int, default=12)
    args = parser.parse_args()
    load_before = os.getloadavg()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        previous = old_detect(args.rev, Path(tmp))
        for name, (frames, cfg, kw) in inputs().items():
            times: dict[str, list[float]] = {"old": [], "new": []}
            stages: dict[str, dict[str, list[float]]] = {"old": {}, "new": {}}
            same = True
            for frame in frames:  # warm-up, and the outputs must agree
                a, b = previous(frame, cfg, **kw), detect(frame, cfg, **kw)
                same &= (
                    bool(np.array_equal(a.labels, b.labels)) and a.circles.shape == b.circles.shape
                )
                same &= bool(np.allclose(np.sort(a.circles, 0), np.sort(b.circles, 0), atol=1e-6))
            for _ in range(args.rounds):
                for frame in frames:
                    for key, run in (("old", previous), ("new", detect)):
                        start = time.perf_counter()
                        result = run(frame, cfg, **kw)
                        times[key].append((time.perf_counter() - start) * 1e3)
                        for stage, ms in result.timing_ms.items():
                            stages[key].setdefault(stage, []).append(ms)
            old, new = float(np.median(times["old"])), float(np.median(times["new"]))
            rows.append({
                "input": name, "old_ms": round(old, 3), "new_ms": round(new, 3),
                "new_over_old": round(new / old, 3), "min_old_ms": round(min(times["old"]), 3),
                "min_new_ms": round(min(times["new"]), 3), "outputs_identical": same,
                "stages_ms": {k: {s: round(float(np.median(v)), 3) for s, v in d.items()}
                              for k, d in stages.items()},
            })  # fmt: skip
            print(f"{name}: old {old:.2f} ms, new {new:.2f} ms, new/old {new / old:.2f}, "
                  f"outputs identical: {same}")  # fmt: skip
    report = {
        "benchmark": "perception_ab",
        "rev": args.rev,
        "rounds": args.rounds,
        "machine": {
            "cpu_count": os.cpu_count(),
            "load_average_before": load_before,
            "load_average_after": os.getloadavg(),
        },  # fmt: skip
        "rows": rows,
    }
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(report, indent=2) + "\n")
    print(f"wrote {RESULTS.relative_to(REPO)}; load {load_before} → {os.getloadavg()}")


if __name__ == "__main__":
    main()
