"""``neuroarm evaluate | report | view | export``: what a finished run's controller does."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Optional

import typer


def evaluate(
    run_dir: Path = typer.Argument(..., help="run directory with controller.json/.npz"),
    targets: Optional[Path] = typer.Option(None, help="targets CSV (x,y,z); default: the protocol's test set"),
    as_json: bool = typer.Option(False, "--json", help="print metrics as JSON"),
    disable_joint: list[int] = typer.Option([], "--disable-joint", help="1-based joint that cannot move (repeatable)"),
    out: Optional[Path] = typer.Option(None, help="CSV of per-target results: target,x,y,z,final_distance_m,steps,"
                                       "stopped,path_length_m,collided,collision_kind (start_pose | obstacle | floor | self),"
                                       "held_steps,outside_training_region (outside the cylindrical box of the "
                                       "run's training targets)"),
    overwrite: bool = typer.Option(False, help="replace --out if it exists"),
) -> None:
    """Evaluate a run's controller: final distance (mean, median, p95), success at 1/2/5 cm, path length;
    with --out, one CSV row per target."""
    from neuroarm.experiments.evaluation import evaluate_run

    if out is not None:
        metrics = _per_target(run_dir, targets, tuple(disable_joint), out, overwrite)
    else:
        metrics = evaluate_run(run_dir, targets, tuple(disable_joint))
    if as_json:
        typer.echo(json.dumps(metrics, indent=2))
        return
    for k, v in metrics.items():
        typer.echo(f"{k:22s} {v:.6g}" if isinstance(v, float) else f"{k:22s} {v}")


def _per_target(run_dir: Path, targets: Optional[Path], locked: tuple[int, ...], out: Path, overwrite: bool) -> dict:
    """``evaluate --out``: write the per-target CSV; the aggregate figures of the same episodes."""
    from neuroarm.experiments.per_target import per_target_results, write_rows_csv

    if out.exists() and not overwrite:  # before the rollout: a refused --out costs nothing
        write_rows_csv([], out, overwrite)
    rows, metrics = per_target_results(run_dir, targets, locked)
    write_rows_csv(rows, out, overwrite)
    metrics["outside_training_region"] = sum(r["outside_training_region"] for r in rows)
    typer.echo(f"wrote {len(rows)} rows to {out}", err=True)
    return metrics


def report(run_dir: Path = typer.Argument(..., help="run directory")) -> None:
    """Write report.md and a self-contained report.html: convergence, final-distance histogram,
    3D tool paths (interactive in the HTML) and an animation of a few test episodes."""
    from neuroarm.viz.report import write_report

    def simulate(*args):  # a run without recorded paths (an older neuroarm's): JAX, only then
        from neuroarm._platform import enable_compilation_cache
        from neuroarm.viz.animate import simulated_paths

        enable_compilation_cache()
        return simulated_paths(*args)

    md = write_report(run_dir, simulate=simulate)
    typer.echo(f"wrote {md} and {md.with_suffix('.html')}")


def compare(
    runs: list[Path] = typer.Argument(..., help="finished run directories (metrics.jsonl, summary.json)"),
    out: Path = typer.Option(..., help="directory for convergence.png, compare.csv and compare.md (created if missing)"),
    overwrite: bool = typer.Option(False, help="replace those files if --out already has them"),
) -> None:
    """Compare runs: their convergence (best training cost so far against evaluations) on one figure
    and their summaries (protocol, algorithm, budget, train and test distances) as one table."""
    from neuroarm.viz.compare import compare_runs

    for path in compare_runs(runs, out, overwrite):
        typer.echo(f"wrote {path}")


def view(
    run_dir: Path = typer.Argument(..., help="run directory with controller.json/.npz"),
    target: str = typer.Option(..., help="target x,y,z in metres, e.g. 0.5,0.2,0"),
    obstacle: Optional[str] = typer.Option(None, help="sphere x,y,z,r in metres (default: the protocol's own, if any)"),
    out: Optional[Path] = typer.Option(None, help="animation file, .gif or .mp4 (needs ffmpeg); default RUN/view.gif"),
    fps: int = typer.Option(8, min=1, max=60, help="frames per second"),
) -> None:
    """Animate one episode of the run's best controller: arm links, tool path, target, obstacle."""
    from neuroarm.viz.animate import view_episode

    path, frames, outcome = view_episode(run_dir, target, obstacle, out, fps)
    hit = ", collided" if outcome["collided"] else ""
    typer.echo(f"wrote {path} ({frames} frames): final distance {outcome['final_distance_m'] * 100:.2f} cm "
               f"after {outcome['steps']} steps{hit}")


def export(
    run_dir: Path = typer.Argument(..., help="run directory with controller.json/.npz"),
    format_: str = typer.Option(..., "--format", help="numpy (network in weights.npz) | onnx (network in "
                                "controller.onnx, run by onnxruntime); either way a directory with controller.py, "
                                "io.json, neuroarm_kit/ (FK, Jacobian, action adapter, safety filter) and README.md"),
    out: Path = typer.Option(..., help="the export directory (created; an earlier export there is replaced)"),
    check: bool = typer.Option(False, "--check", help="also replay the run's first 1000 test episodes through the "
                               "exported files and the simulator: final distances within 1e-5 m, the same collision "
                               "verdicts (exit 2 if not); prints the latency of a control step"),
) -> None:
    """Export a run's controller (MLP or NEAT; joint-delta, single-step, Cartesian or residual actions; sphere
    obstacles, sensors, safety filter) as a self-contained directory; prints bytes and microseconds per step."""
    from neuroarm.export import export_run
    from neuroarm.export.replay import ROUNDING_FACTOR

    r = export_run(run_dir, format_, out, check)
    typer.echo(f"wrote {r.format} export to {r.path}: {len(r.files)} file(s), {r.n_bytes} bytes")
    typer.echo(f"matches neuroarm's actions on {r.n_checked} random observations: max difference {r.max_abs_error:.2g}")
    typer.echo(f"{r.us_per_step:.2f} microseconds per network call (one observation, CPU)")
    if r.replay is not None:
        p = r.replay
        noise = "; noise off (the export adds none)" if p.noise_off else ""
        rounding = (f"; {p.rounding_limited} rounding-limited episode(s) within {ROUNDING_FACTOR:g}x the simulator's own response to "
                    f"one float32 ulp of the start pose (up to {p.rounding_max_error:.3g} m; the simulator itself moves "
                    f"by more than 1e-05 m in {p.sensitive} of {p.n} episodes)") if p.rounding_limited else ""
        typer.echo(f"--check: {p.n} test episodes replayed: final distances within {p.max_distance_error:.2g} m of the "
                   f"simulator's, {p.collision_mismatches} collision verdict(s) differ{rounding}{noise}")
        typer.echo(f"{p.us_per_step:.0f} microseconds per control step (observe, act, step; one episode, CPU)")
