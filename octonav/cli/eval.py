"""`octonav eval`: detections, ground segmentation and planners against ground truth."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import typer
from rich.console import Console
from rich.markup import escape
from rich.table import Table

eval_app = typer.Typer(
    help="Evaluate against ground truth: detections, ground segmentation, planners.",
    no_args_is_help=True,
)
console = Console()
err = Console(stderr=True)


def _fail(message: str) -> typer.Exit:
    err.print(f"[red]error:[/red] {escape(message)}", highlight=False, soft_wrap=True)
    return typer.Exit(2)


def _fmt(value: object, digits: int = 3) -> str:
    return (
        "–" if value is None else f"{value:.{digits}f}" if isinstance(value, float) else str(value)
    )


def _write_json(path: Path | None, data: object) -> None:
    from octonav.sinks.atomic import atomic_write_text
    from octonav.sinks.strict_json import dumps as strict_dumps

    if path is not None:
        atomic_write_text(path, strict_dumps(data, indent=2) + "\n")
        err.print(f"figures → {path}")


JSON = typer.Option(None, "--json", help="Write the figures to this JSON file.")
PLOTS = typer.Option(None, "--plots", help="Folder for the figures (PNG).")


@eval_app.command("detections")
def detections(
    pred: Path = typer.Argument(..., help="obstacles.jsonl from `octonav detect`."),
    truth: Path = typer.Option(
        ..., "--truth", help="truth.json, a KITTI object folder, or SemanticKITTI labels."
    ),
    gate: float = typer.Option(0.5, "--gate", min=0.0, help="Largest centre distance (m)."),
    max_range: float | None = typer.Option(
        None, "--max-range", help="Score only truth and detections within this range (m)."
    ),
    classes: str | None = typer.Option(None, "--classes", help="KITTI types, e.g. Pedestrian,Car."),
    bulge: float = typer.Option(
        0.1, "--bulge", min=0.0, help="Ground this near an obstacle point may be covered (m)."
    ),
    json_out: Path | None = JSON,
    plots: Path | None = PLOTS,
) -> None:
    """Match detected circles to true obstacles per frame (Hungarian, gated centre distance).

    Precision, recall, F1, centre and radius errors (mean, median, p95), by range; with
    labelled points (SemanticKITTI), the shares of ground and object points inside circles.
    """
    import numpy as np

    from octonav.evaluation.detections import evaluate_detections, read_predictions
    from octonav.evaluation.truth import TruthError, load_truth

    try:
        kinds = tuple(c.strip() for c in classes.split(",")) if classes else None
        frames = load_truth(truth, max_range_m=max_range, classes=kinds)
        figures, rows = evaluate_detections(
            read_predictions(pred), frames, gate_m=gate, bulge_m=bulge
        )
    except (TruthError, OSError) as exc:
        raise _fail(str(exc)) from None
    report: dict[str, Any] = {"truth": str(truth), "predictions": str(pred), **figures}
    table = Table(title=f"octonav eval detections (gate {gate} m)")
    for col in ("range (m)", "TP", "FP", "FN", "precision", "recall", "F1", "centre err (m)",
                "radius err (m)"):  # fmt: skip
        table.add_column(col, justify="right")

    def row(label: str, r: dict[str, Any]) -> None:
        c, e = r["centre_error_m"], r["radius_error_m"]
        table.add_row(label, str(r["tp"]), str(r["fp"]), str(r["fn"]), _fmt(r["precision"]),
                      _fmt(r["recall"]), _fmt(r["f1"]),
                      f"{_fmt(c['mean'])} / {_fmt(c['median'])} / {_fmt(c['p95'])}",
                      f"{_fmt(e['mean'])} / {_fmt(e['median'])} / {_fmt(e['p95'])}")  # fmt: skip

    for r in report["by_range"]:
        if r["tp"] + r["fp"] + r["fn"]:
            row(f"{r['range_m'][0]:g}–{r['range_m'][1]:g}", r)
    row("[bold]all[/bold]", report)
    console.print(table)
    console.print("errors: mean / median / p95")
    cover = report["point_cover"]
    if cover["object_covered"] is not None or cover["ground_covered"] is not None:

        def pct(v: float | None) -> str:
            return "–" if v is None else f"{100 * v:.2f} %"

        console.print(
            f"points inside circles (mean of {report['frames']} frames): ground "
            f"{pct(cover['ground_covered'])} ({pct(cover['ground_covered_beyond_bulge'])} beyond "
            f"{bulge:g} m of an obstacle point), objects {pct(cover['object_covered'])}"
        )
    missed = [f"{f['name']}: {', '.join(f['missed'])}" for f in report["per_frame"] if f["missed"]]
    if missed:
        console.print("missed: " + "; ".join(missed))
    if plots is not None:
        from octonav.evaluation.plots import plot_error_vs_range, plot_frame

        ranges = np.concatenate([m.truth_range_m[m.pairs[:, 1]] for _, _, m in rows])
        plot_error_vs_range(plots / "error_vs_range.png", ranges,
                            np.concatenate([m.centre_error_m for _, _, m in rows]),
                            np.concatenate([m.radius_error_m for _, _, m in rows]))  # fmt: skip
        p, t, m = rows[0]
        extent = max_range or float(max(20.0, np.abs(t.circles[:, :2]).max(initial=0.0) + 5.0))
        plot_frame(plots / f"frame_{t.name}.png", p.circles, t.circles, m.pairs,
                   title=f"{t.name}: detections over the truth", extent_m=extent)  # fmt: skip
        err.print(f"plots → {plots}")
    _write_json(json_out, report)


@eval_app.command("ground")
def ground(
    scans: Path = typer.Argument(..., help="A KITTI .bin scan or a folder of them."),
    labels: Path = typer.Option(..., "--labels", help="Folder of SemanticKITTI .label files."),
    protocol: str = typer.Option(
        "patchwork++", "--protocol", help="patchwork++, patchwork or both."
    ),
    peer: list[str] = typer.Option(
        [], "--peer", help="Also run a peer on the same scans: patchworkpp, open3d (repeatable)."
    ),
    config: str = typer.Option("kitti-hdl64", "--config", help="octonav sensor preset or YAML."),
    json_out: Path | None = JSON,
    plots: Path | None = PLOTS,
) -> None:
    """Point-wise precision, recall and F1 of the ground labels, per frame and mean."""
    import numpy as np

    from octonav.evaluation.ground import (
        PROTOCOLS,
        ground_scores,
        protocol_block,
        read_scan_and_labels,
        scan_files,
    )
    from octonav.evaluation.ground_peers import PEERS, PeerMissing, make_segmenter, timed

    names = list(PROTOCOLS) if protocol == "both" else [protocol]
    if any(n not in PROTOCOLS for n in names):
        raise _fail(f"--protocol {protocol!r}: choose patchwork++, patchwork or both")
    bad = [p for p in peer if p not in PEERS]
    if bad:
        raise _fail(f"--peer {bad[0]!r}: choose from {', '.join(PEERS)}")
    try:
        methods = {"octonav": make_segmenter("octonav", config=config)}
        methods.update({p: make_segmenter(p) for p in dict.fromkeys(peer)})
        files = scan_files(scans)
        data = [(f.stem, *read_scan_and_labels(f, labels)) for f in files]
    except (PeerMissing, OSError, ValueError) as exc:
        raise _fail(str(exc)) from None
    masks: dict[str, list[np.ndarray]] = {m: [] for m in methods}
    times: dict[str, list[float]] = {m: [] for m in methods}
    for method, seg in methods.items():
        seg(data[0][1])  # warm-up (imports, allocations), not timed
        for _, points, _ in data:
            mask, ms = timed(seg, points)
            masks[method].append(mask)
            times[method].append(ms)
    blocks: list[dict[str, Any]] = []
    for name in names:
        proto = PROTOCOLS[name]
        per_method: dict[str, dict[str, Any]] = {}
        for method in methods:
            frames: list[dict[str, float | str]] = [
                {"name": stem, **ground_scores(mask, lab & np.uint32(0xFFFF), pts[:, 2], proto),
                 "time_ms": ms}
                for (stem, pts, lab), mask, ms in zip(data, masks[method], times[method],
                                                      strict=True)
            ]  # fmt: skip
            block = protocol_block(proto, frames, method)
            block["time_ms"] = {"median": float(np.median(times[method]))}
            per_method[method] = block
        main = per_method.pop("octonav")
        main["peers"] = per_method
        blocks.append(main)
        table = Table(title=f"octonav eval ground — protocol {name}")
        table.caption = proto.describe()
        for col in ("method", "precision", "recall", "F1", "time (ms, median)"):
            table.add_column(col, justify="right")
        for b in (main, *per_method.values()):
            m = b["mean"]
            table.add_row(b["method"], _fmt(m["precision"], 4), _fmt(m["recall"], 4),
                          _fmt(m["f1"], 4), _fmt(b["time_ms"]["median"], 1))  # fmt: skip
        console.print(table)
    if plots is not None:
        from octonav.evaluation.plots import plot_ground_f1

        flat = [b for main in blocks for b in (main, *main["peers"].values())]
        plot_ground_f1(plots / "ground_f1.png", flat)
        err.print(f"plots → {plots}")
    _write_json(json_out, blocks[0] if len(blocks) == 1 else blocks)


@eval_app.command("planner")
def planner(
    scenarios: Path | None = typer.Option(None, "--scenarios", help="Folder of scenario YAMLs."),
    random: int | None = typer.Option(None, "--random", min=1, help="This many random worlds."),
    seed: int = typer.Option(0, "--seed", help="Seed of the random worlds."),
    planners: str = typer.Option("paper,vfh+,apf,ftg", "--planners", help="Comma-separated."),
    kinds: str = typer.Option(
        "random",
        "--kinds",
        help="World kinds, cycled: sparse, medium, dense, corridor, dead_end, door, trap, slalom,"
        " clutter, movers, door_movers, or the groups random (the first five), hard (the last"
        " six), all.",
    ),
    robot: str = typer.Option("octopus3", "--robot", help="Robot config name or YAML path."),
    json_out: Path | None = JSON,
    plots: Path | None = PLOTS,
) -> None:
    """Closed-loop runs of the paper's planner and the baselines over obstacle worlds."""
    from octonav.config import ConfigError, load_robot
    from octonav.evaluation.planner_runs import PLANNERS, evaluate_planners
    from octonav.runs.progress import progress
    from octonav.sim.random_worlds import make_worlds
    from octonav.sim.scenario import load_scenario

    names = [p.strip() for p in planners.split(",") if p.strip()]
    if any(n not in PLANNERS for n in names):
        raise _fail(f"--planners {planners!r}: choose from {', '.join(PLANNERS)}")
    if (scenarios is None) == (random is None):
        raise _fail("give exactly one of --scenarios DIR or --random N")
    try:
        robot_cfg = load_robot(robot)
        if scenarios is not None:
            files = sorted(scenarios.glob("*.yaml")) + sorted(scenarios.glob("*.yml"))
            if not files:
                raise ConfigError(f"{scenarios}: no scenario YAML files")
            worlds = [("scenario", load_scenario(f)) for f in files]
        else:
            worlds = make_worlds(random or 0, seed=seed, robot=robot_cfg,
                                 kinds=tuple(k.strip() for k in kinds.split(",")))  # fmt: skip
    except (ConfigError, ValueError, OSError) as exc:
        raise _fail(str(exc)) from None
    with progress(len(worlds), "worlds") as advance:
        report, runs = evaluate_planners(worlds, robot_cfg, planners=names, progress=advance)
    table = Table(title=f"octonav eval planner — {len(worlds)} worlds")
    for col in ("planner", "success", "collision", "d_min viol.", "time-out", "blocked",
                "path (m)", "÷ shortest", "min clearance (m)", "decision (ms)", "max (ms)",
                "BARN"):  # fmt: skip
        table.add_column(col, justify="right")
    for name, f in report["planners"].items():
        table.add_row(name, _fmt(f["success_rate"]), _fmt(f["collision_rate"]),
                      _fmt(f["dmin_violation_rate"]), _fmt(f["timeout_rate"]),
                      _fmt(f["blocked_rate"]), _fmt(f["path_length_m"], 2),
                      _fmt(f["shortest_ratio_median"]), _fmt(f["min_clearance_m"]),
                      _fmt(f["decision_ms"]), _fmt(f["decision_max_ms"]),
                      _fmt(f["barn_score"]))  # fmt: skip
    console.print(table)
    if len(report["by_kind"]) > 1:
        kt = Table(title="success rate by world kind")
        kt.add_column("kind")
        for name in names:
            kt.add_column(name, justify="right")
        for kind, per in report["by_kind"].items():
            kt.add_row(kind, *(_fmt(per[n]["success_rate"], 2) for n in names))
        console.print(kt)
    if plots is not None:
        from octonav.evaluation.plots import plot_planner_paths

        for kind in dict.fromkeys(k for k, _ in worlds):
            world = next(s for k, s in worlds if k == kind)
            paths = {r.planner: r.path for r in runs if r.world == world.name}
            plot_planner_paths(plots / f"paths_{world.name}.png", world.circles_at(0.0),
                               world.start, world.target, paths, title=world.name)  # fmt: skip
        err.print(f"plots → {plots}")
    _write_json(json_out, report)


def register(app: typer.Typer) -> None:
    """Add the `eval` command group to the CLI."""
    app.add_typer(eval_app, name="eval")
