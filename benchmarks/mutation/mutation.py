"""Bounded mutation testing of one stage module with cosmic-ray (not part of CI).

Run: `pip install cosmic-ray`, then
`python benchmarks/mutation/mutation.py planning/geometry.py --cap 35 --timeout 1500`.
The committed tree (`git archive HEAD`) is copied to a work folder, so the mutants never touch
the checkout. cosmic-ray's operators give ~6 mutants per source site (every binary operator
swapped for every other); one per site and operator family is kept (random, seed 19), then at
most `--cap` of those, so that a module takes minutes on a busy 2-core machine. Only the fast
tests that cover the module run (`MODULE_TESTS`), `-x`, with a per-mutant timeout. Prints the
score and every survivor's diff. See docs/TESTING.md for the figures and the survivors' reasons.
"""

from __future__ import annotations

import argparse
import os
import random
import shutil
import sqlite3
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
MODULE_TESTS = {
    "planning/direction.py": [
        "tests/planning/test_direction.py",
        "tests/planning/test_experiment1.py",
        "tests/planning/test_direction_edges.py",
    ],
    "planning/geometry.py": [
        "tests/planning/test_direction.py",
        "tests/planning/test_baselines.py",
        "tests/planning/test_geometry.py",
    ],
    "locomotion/kinematics.py": ["tests/locomotion/test_kinematics.py"],
    "perception/ground.py": [
        "tests/perception/test_ground.py",
        "tests/perception/test_ground_reference.py",
    ],
}
TOML = """[cosmic-ray]
module-path = "{module}"
timeout = {timeout}
excluded-modules = []
test-command = "env PYTHONPATH={work} {python} -m pytest -x -q -p no:cacheprovider {tests}"

[cosmic-ray.distributor]
name = "local"
"""


def sample(db: Path, cap: int, seed: int = 19) -> int:
    """Keep one mutant per (operator family, source position), then at most `cap`; returns kept."""
    con = sqlite3.connect(db)
    rows = con.execute(
        "select job_id, operator_name, start_pos_row, start_pos_col from mutation_specs"
        " order by job_id"
    ).fetchall()
    rng = random.Random(seed)
    sites: dict[tuple[str, int, int], list[str]] = {}
    for job, op, row, col in rows:
        sites.setdefault((op.split("_")[0], row, col), []).append(job)
    keep = [rng.choice(sorted(jobs)) for _, jobs in sorted(sites.items())]
    if len(keep) > cap:
        keep = rng.sample(keep, cap)
    for job in {r[0] for r in rows} - set(keep):
        con.execute("delete from mutation_specs where job_id=?", (job,))
        con.execute("delete from work_items where job_id=?", (job,))
    con.commit()
    return len(keep)


def report(db: Path) -> tuple[int, int, list[str]]:
    """Killed, total and the survivors' diffs of a finished session."""
    con = sqlite3.connect(db)
    results = con.execute("select test_outcome, diff from work_results").fetchall()
    killed = sum(outcome == "KILLED" for outcome, _ in results)
    survivors = [diff for outcome, diff in results if outcome == "SURVIVED"]
    return killed, len(results), survivors


def main() -> None:
    """Copy, init, sample, exec, report."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("module", choices=sorted(MODULE_TESTS))
    parser.add_argument("--cap", type=int, default=35, help="mutants at most")
    parser.add_argument("--timeout", type=int, default=1500, help="seconds for the whole run")
    parser.add_argument("--work", type=Path, default=None, help="work folder (default: a temp)")
    args = parser.parse_args()
    work = args.work or Path(tempfile.mkdtemp(prefix="octonav-mutation-"))
    work.mkdir(parents=True, exist_ok=True)
    archive = subprocess.run(["git", "-C", str(REPO), "archive", "HEAD"], check=True,
                             capture_output=True).stdout  # fmt: skip
    subprocess.run(["tar", "-x", "-C", str(work)], input=archive, check=True)
    shared = REPO.parent / "shared"
    if shared.is_dir() and not (work.parent / "shared").exists():
        os.environ.setdefault("OCTONAV_SHARED_DATA", str(shared / "data"))
    cosmic = shutil.which("cosmic-ray", path=str(Path(sys.executable).parent)) or "cosmic-ray"
    config, db = work / "cr.toml", work / "cr.sqlite"
    config.write_text(TOML.format(module=args.module, timeout=60.0, work=work,
                                  python=sys.executable,
                                  tests=" ".join(MODULE_TESTS[args.module])))  # fmt: skip
    subprocess.run([cosmic, "init", str(config), str(db)], cwd=work, check=True)
    kept = sample(db, args.cap)
    print(f"{args.module}: {kept} mutants sampled; work folder {work}", flush=True)
    try:
        subprocess.run([cosmic, "exec", str(config), str(db)], cwd=work, timeout=args.timeout)
    except subprocess.TimeoutExpired:
        print(f"stopped after {args.timeout} s: the score covers the mutants run so far")
    killed, total, survivors = report(db)
    print(f"{args.module}: {killed}/{total} killed ({100.0 * killed / max(total, 1):.0f} %)")
    for diff in survivors:
        print("--- survivor\n" + "\n".join(
            line for line in diff.splitlines()
            if line.startswith(("+", "-")) and not line.startswith(("+++", "---"))
        ))  # fmt: skip


if __name__ == "__main__":
    main()
