"""``neuroarm bench | reproduce | sweep | rl-baseline``: many runs, measured against baselines or the published numbers."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Optional

import typer

from neuroarm.errors import UserError


def bench(
    workload: list[str] = typer.Option(["report-reach"], help="report-reach | thesis-multistep-100k | neat-report | vector-env | generation-breakdown | scenes | seeds-batched (repeatable)"),
    as_json: bool = typer.Option(False, "--json", help="print {'results': [...]} as JSON"),
    repeats: int = typer.Option(5, min=1, help="timed repetitions (the best is reported); "
                                  "thesis-multistep-100k ignores it: one whole run each"),
) -> None:
    """Measure speed beside a baseline run in the same process; prints ratios."""
    from neuroarm.bench import run_workloads
    from neuroarm.bench_generation import format_rows

    results = run_workloads(workload, repeats=repeats)
    if as_json:
        typer.echo(json.dumps({"results": results}, indent=2))
        return
    for r in results:
        typer.echo(f"{r['workload']:22s} {r['metric']:20s} {r['value']:.4g}  vs {r['baseline']}: {r['baseline_value']:.4g}"
                   f"  ratio {r['ratio']:.2f}  ({r['machine']})")
        if "rows" in r:  # generation-breakdown: its table
            typer.echo(format_rows(r["rows"]))
        for name, sc in r.get("scenes", {}).items():  # scenes: each scene's two sides
            typer.echo(f"  {name:12s} ours ({sc['controller_world']}) {sc['per_episode_single_s'] * 1e3:.3g} ms/episode, "
                       f"{sc['per_episode_batched_s'] * 1e3:.3g} ms batched; OMPL {sc['ompl_planning_s_mean'] * 1e3:.4g} ms/query "
                       f"(median {sc['ompl_planning_s_median'] * 1e3:.4g}, success {sc['ompl_success_rate']:.0%})")


STUDIES = ("thesis", "report", "pick-place", "beyond", "scenes")


def reproduce(
    study: str = typer.Argument(..., help=f"study to reproduce: {', '.join(STUDIES)}"),
    budget: str = typer.Option("quick", help="quick (reduced budgets; the wall times measured on 2 cores are in "
                                   "docs/results.md, 'Quick budgets') or paper (the study's budgets)"),
    out: Path = typer.Option(..., help="directory for runs, results.md, results.json and figures/"),
    runs: Optional[int] = typer.Option(None, min=1, help="runs per setting (default 5, at least 2; scenes: default 1; "
                                                         "pick-place: one system per setting, as the thesis)"),
    scale: float = typer.Option(1.0, min=1e-4, max=100.0, help="extra factor on every evaluation budget (smoke tests)"),
    progress: bool = typer.Option(True, help="show progress and the ETA of the whole reproduction"),
) -> None:
    """Run every experiment of a study (resumable: finished runs are kept) and write results beside the published numbers."""
    if study not in STUDIES:
        raise UserError(f"unknown study {study!r}; available: {', '.join(STUDIES)}")
    if runs is None:
        runs = 1 if study == "scenes" else 5
    if runs < 2 and study != "scenes":
        raise UserError(f"--runs {runs}: {study} needs at least 2 runs per setting (its tables are mean ± std over runs)")
    if study == "thesis":
        from neuroarm.reproduce.thesis import reproduce_thesis as run
    elif study == "report":
        from neuroarm.reproduce.report import reproduce_report as run
    elif study == "beyond":
        from neuroarm.reproduce.beyond import reproduce_beyond as run
    elif study == "scenes":
        from neuroarm.reproduce.scenes import reproduce_scenes as run
    else:
        from neuroarm.reproduce.pick_place import reproduce_pick_place as run

    results = run(out, budget=budget, runs=runs, scale=scale, progress=progress)
    checked = [g for g in results["goals"] if g["met"] is not None]
    met = sum(g["met"] for g in checked)
    typer.echo(f"{study} reproduction ({budget}): {met}/{len(checked)} goals met; "
               f"{results['wall_s']:.0f} s -> {out / 'results.md'}")


def sweep(
    sweep_file: Path = typer.Argument(..., metavar="SWEEP.yaml", help="sweep file: base, grid, random, seeds|runs, compare"),
    out: Path = typer.Option(..., help="directory for runs/<cell>/<seed>, results.csv, results.md and results.json"),
    ray: Optional[str] = typer.Option(None, metavar="auto|ADDRESS", help="run each run as a Ray task on the cluster at ADDRESS "
                                                 "(host:port of `ray start --head`) or auto; default: here, in sequence"),
    progress: bool = typer.Option(True, help="show done/total runs and the ETA"),
) -> None:
    """Run a grid / random sweep of evolution runs (resumable: finished runs are kept) and tabulate it per cell."""
    from neuroarm.sweep import run_sweep

    results = run_sweep(sweep_file, out, ray=ray, progress=progress)
    typer.echo(f"sweep: {len(results['cells'])} cells, {results['n_runs']} runs ({results['ran']} run now) in "
               f"{results['wall_s']:.0f} s -> {out / 'results.md'}")


def rl_baseline(
    algo: str = typer.Option(..., help="Stable-Baselines3 algorithm: sac | td3 | ppo"),
    her: bool = typer.Option(False, "--her", help="hindsight experience replay on neuroarm/ReachGoal-v0 (sac, td3)"),
    protocol: str = typer.Option("thesis-multistep", help="multi-step protocol: environment and test targets"),
    minutes: float = typer.Option(..., help="wall-clock training budget in minutes (setup included)"),
    seed: int = typer.Option(0, min=0, help="seed of the agent and its training targets"),
    n_envs: Optional[int] = typer.Option(None, min=1, help="parallel episodes (default 1 for sac/td3, 64 for ppo)"),
    device: str = typer.Option("cpu", help="torch device: cpu, cuda or auto"),
    out: Path = typer.Option(..., help="directory for summary.json, model.zip, vecnormalize.npz, metrics.jsonl"),
    overwrite: bool = typer.Option(False, help="replace an existing rl-baseline run directory (once the new one is trained)"),
    progress: bool = typer.Option(True, help="show progress"),
) -> None:
    """Train a deep-RL baseline for --minutes, then test it (deterministic) like `neuroarm evaluate`."""
    from neuroarm.seeds import check_seed

    check_seed(seed, "--seed")  # before the deep-RL imports
    from neuroarm.rl import make_rl_config, run_rl_baseline
    cfg = make_rl_config(algo=algo, her=her, protocol=protocol, minutes=minutes, seed=seed, n_envs=n_envs, device=device)
    s = run_rl_baseline(cfg, out, overwrite=overwrite, progress=progress)
    t = s["test"]
    typer.echo(f"{s['label']} on {s['protocol']}: {s['timesteps']:,} env steps ({s['episodes']:,} episodes) in "
               f"{s['train_wall_s']:.1f} s of training")
    typer.echo(f"test ({t['n_targets']} targets): mean {t['mean_distance_m'] * 100:.2f} cm, median "
               f"{t['median_distance_m'] * 100:.2f} cm, p95 {t['p95_distance_m'] * 100:.2f} cm, within 1 cm "
               f"{t['success_1cm'] * 100:.1f} %, within 5 cm {t['success_5cm'] * 100:.1f} % -> {out}")
