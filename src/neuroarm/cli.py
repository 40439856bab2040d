"""``neuroarm`` command line: arms | protocols | targets | evolve | evaluate | report | view | bench | reproduce | sweep | rl-baseline.

User errors (bad file, option or value) print one line naming the file, row or field and exit
with status 2; internal errors exit 1 (set NEUROARM_DEBUG=1 for the traceback).
"""

from __future__ import annotations

import functools
import json
import math
import os
from pathlib import Path
from typing import Optional

import typer

from neuroarm.errors import UserError

app = typer.Typer(add_completion=False, no_args_is_help=True, pretty_exceptions_enable=False,
                  help="Evolve neural-network controllers for robot arms on a batched kinematic simulator.")


def _fail(msg: str, code: int) -> None:
    typer.echo(f"error: {msg}", err=True)
    raise typer.Exit(code)


def handles_errors(fn):
    """Map UserError to exit 2 and unexpected exceptions to exit 1, one line each."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        try:
            return fn(*args, **kwargs)
        except (typer.Exit, typer.Abort):
            raise
        except KeyboardInterrupt as exc:
            _fail(str(exc) or "interrupted", 130)
        except UserError as exc:
            _fail(str(exc), 2)
        except Exception as exc:  # noqa: BLE001 - the CLI's last line of defence
            if os.environ.get("NEUROARM_DEBUG"):
                raise
            _fail(f"internal error: {type(exc).__name__}: {exc} (NEUROARM_DEBUG=1 shows the traceback)", 1)

    return wrapper


@app.command()
@handles_errors
def arms(
    import_: Optional[Path] = typer.Option(None, "--import", help="URDF file: import its serial chain of revolute joints"),
    tip: Optional[str] = typer.Option(None, help="with --import: the chain's last link (default: the end of an unbranched tree)"),
    out: Optional[Path] = typer.Option(None, help="with --import: write the DH arm file (.yaml) for `evolve --arm`"),
) -> None:
    """List arm presets with joints, limits and reach, or import a URDF chain as a DH arm (--import)."""
    from rich.console import Console
    from rich.table import Table

    if import_ is not None:
        return _import_arm(import_, tip, out)
    if tip is not None or out is not None:
        raise UserError("--tip and --out go with --import ROBOT.urdf")
    from neuroarm.arms import list_arms

    table = Table(title="arm presets (angles in degrees, lengths in metres)")
    for col in ("name", "joints", "active", "limits (deg)", "reach (m)", "tool", "source"):
        table.add_column(col)
    for arm in list_arms():
        limits = " ".join(f"[{math.degrees(lo):.0f},{math.degrees(hi):.0f}]" for lo, hi in zip(arm.lower, arm.upper))
        active = "".join("1" if a else "0" for a in arm.active)
        grip = " + gripper" if arm.gripper else ""
        table.add_row(arm.name, f"{arm.n_joints}{grip}", active, limits, f"{arm.reach():.2f}",
                      f"frame {arm.tool_frame}", arm.source)
    Console(width=200).print(table)


def _import_arm(urdf: Path, tip: Optional[str], out: Optional[Path]) -> None:
    """``arms --import``: print the DH table fitted to the URDF chain and write it to ``out``."""
    from rich.console import Console
    from rich.table import Table

    from neuroarm.arms.spec import write_arm_file
    from neuroarm.arms.urdf import import_urdf

    imp = import_urdf(urdf, tip)
    arm, deg = imp.arm, math.degrees
    table = Table(title=f"{arm.name}: DH table from {urdf} ({imp.chain.root} -> {imp.chain.tip}; metres, degrees)")
    for col in ("joint", "URDF joint", "d", "a", "alpha", "theta offset", "limits"):
        table.add_column(col, justify="right")
    for i, name in enumerate(imp.joint_names):
        table.add_row(str(i + 1), name, f"{arm.d[i]:.4f}", f"{arm.a[i]:.4f}", f"{deg(arm.alpha[i]):.2f}",
                      f"{deg(arm.theta_offset[i]):.2f}", f"[{deg(arm.lower[i]):.1f}, {deg(arm.upper[i]):.1f}]")
    console = Console(width=200)
    console.print(table)
    fmt = lambda v, f=1.0: "(" + ", ".join(f"{x * f:.4f}" for x in v) + ")"  # noqa: E731
    console.print(f"base (DH frame 0): xyz {fmt(arm.base_xyz)} m, rpy {fmt(arm.base_rpy, 180 / math.pi)} deg; "
                  f"tool point {fmt(arm.tool_offset)} m in frame {arm.tool_frame}; reach {arm.reach():.3f} m")
    console.print(f"tool point vs the URDF's kinematics, 257 poses: max {imp.max_error_m:.1e} m (float64), "
                  f"{imp.max_error_f32_m:.1e} m (float32 simulator)", highlight=False)
    if out is not None:
        write_arm_file(arm, out, imp.joint_names, comment=f"DH arm imported by `neuroarm arms --import {urdf}` "
                       f"(chain {imp.chain.root} -> {imp.chain.tip}); radians and metres")
        console.print(f"wrote {out} (use: neuroarm evolve --arm {out} ...)", highlight=False)


@app.command()
@handles_errors
def protocols() -> None:
    """List protocols (arm, task, network, target sets)."""
    from neuroarm.experiments.protocols import PROTOCOLS

    for p in PROTOCOLS.values():
        task = p.make_task()
        mlp = p.make_mlp(task)
        sizes = "-".join(map(str, mlp.sizes))
        typer.echo(f"{p.name:24s} arm={p.arm:13s} net={sizes:9s} ({mlp.n_params} params) steps={p.n_steps:2d} "
                   f"train={p.n_train} test={p.n_test}  {p.description}")
    from neuroarm.experiments.pickplace import PIPELINES

    for name, p in PIPELINES.items():
        typer.echo(f"{name:24s} pipeline: movement={p['movement_protocol']} -> supervisor 12-20-4 (softmax)  "
                   f"{p['description']}")


@app.command()
@handles_errors
def targets(
    protocol: str = typer.Option("thesis", help="target family (thesis | report | report-obstacles | toy) or protocol name"),
    n: int = typer.Option(1000, min=1, help="number of targets"),
    seed: int = typer.Option(0, min=0, help="seed of the sampler"),
    stratified: bool = typer.Option(False, help="thesis only: one uniform point in each of 50 equal-area cells"),
    out: Path = typer.Option(..., help="CSV file to write (header x,y,z or x,y,z,ox,oy,oz,radius; metres)"),
) -> None:
    """Sample a target set and write it as CSV (with one obstacle per target for report-obstacles)."""
    import numpy as np

    from neuroarm.experiments.protocols import PROTOCOLS, TARGET_FAMILIES, THESIS_SECTOR
    from neuroarm.tasks import write_scenarios_csv, write_targets_csv

    proto = PROTOCOLS.get(protocol)
    family = protocol if protocol in TARGET_FAMILIES else (proto.targets if proto else protocol.split("-")[0])
    if family not in TARGET_FAMILIES:
        raise UserError(f"--protocol: unknown target family {protocol!r}; choose from {', '.join(TARGET_FAMILIES)} "
                        f"or a protocol name")
    rng = np.random.default_rng(seed)
    if stratified:
        if family != "thesis" or n != 50:
            raise UserError("--stratified: only for --protocol thesis with --n 50 (5 rings x 10 sectors)")
        points = THESIS_SECTOR.stratified(rng)
    else:
        points = TARGET_FAMILIES[family](rng, n)
    obstacle_proto = proto if proto is not None else PROTOCOLS.get(family)
    if obstacle_proto is not None and obstacle_proto.n_obstacles:
        write_scenarios_csv(out, points, obstacle_proto.obstacles_for(points))
    else:
        write_targets_csv(out, points)
    typer.echo(f"wrote {len(points)} targets to {out}")


@app.command()
@handles_errors
def evolve(
    protocol: Optional[str] = typer.Option(None, help="protocol (neuroarm protocols); default thesis-multistep"),
    algo: Optional[str] = typer.Option(None, help="optimizer: cmaes, de, pso or any name from `neuroarm algos`"),
    evals: Optional[int] = typer.Option(None, min=1, help="evaluation budget (default 100000; with --minutes: none)"),
    minutes: Optional[float] = typer.Option(None, help="wall-clock budget: stop after this many minutes (setup and "
                                                       "compilation included), checkpoint and summary as usual"),
    seed: Optional[int] = typer.Option(None, min=0, help="PRNG seed"),
    popsize: Optional[int] = typer.Option(None, min=2, help="population size (default: thesis value)"),
    sigma0: Optional[float] = typer.Option(None, help="CMA-ES initial step size (default 0.1)"),
    hidden: Optional[str] = typer.Option(None, help="hidden layer sizes, comma separated, e.g. 20 or 32,32"),
    arm: Optional[str] = typer.Option(None, help="arm preset or DH file (.yaml/.toml) replacing the protocol's"),
    train_targets: Optional[Path] = typer.Option(None, help="training targets CSV (x,y,z)"),
    test_targets: Optional[Path] = typer.Option(None, help="test targets CSV (x,y,z)"),
    config: Optional[Path] = typer.Option(None, help="YAML experiment file; options given here override it"),
    set_: list[str] = typer.Option([], "--set", help="optimizer parameter, e.g. --set de.crossover_rate=0.5 (repeatable)"),
    seed_from: Optional[Path] = typer.Option(None, help="run directory whose controller seeds this run (same network)"),
    disable_joint: list[int] = typer.Option([], "--disable-joint", help="1-based joint the controller does not control (repeatable)"),
    checkpoint_every: Optional[float] = typer.Option(None, min=0, help="seconds between checkpoints (default 5)"),
    out: Path = typer.Option(..., help="run directory"),
    resume: bool = typer.Option(False, help="continue the run in --out from its last checkpoint"),
    overwrite: bool = typer.Option(False, help="replace an existing run directory"),
    report: bool = typer.Option(True, help="write report.md and figures when done"),
    progress: bool = typer.Option(True, help="show a progress bar"),
) -> None:
    """Evolve a controller; writes metrics, checkpoints, the best controller and a summary to --out.

    A pick-and-place protocol (thesis-pickplace, thesis-pickplace-anystart) runs its stages one by
    one: movement network, data set, supervisor, evaluation (resumable stage by stage)."""
    from neuroarm.experiments.config import config_from_yaml, make_config
    from neuroarm.experiments.pickplace import PIPELINES

    if protocol in PIPELINES:
        others = dict(algo=algo, popsize=popsize, sigma0=sigma0, hidden=hidden, arm=arm, train_targets=train_targets,
                      test_targets=test_targets, config=config, seed_from=seed_from)
        given = [k for k, v in others.items() if v is not None] + (["set"] if set_ else []) + \
            (["disable-joint"] if disable_joint else [])
        if given:
            raise UserError(f"--{given[0].replace('_', '-')}: not an option of the pick-and-place protocol {protocol!r} "
                            f"(it takes --evals for the movement network, --seed, --out, --overwrite)")
        return _pick_place(protocol, evals, seed, out, overwrite, progress)

    layers = None
    if hidden is not None:
        try:
            layers = tuple(int(h) for h in hidden.split(",") if h.strip())
        except ValueError:
            raise UserError(f"--hidden: expected comma-separated integers, got {hidden!r}") from None
    fields = dict(protocol=protocol, algo=algo, evals=evals, minutes=minutes, seed=seed, popsize=popsize,
                  sigma0=sigma0, hidden=layers, arm=arm, checkpoint_every_s=checkpoint_every,
                  disabled_joints=tuple(disable_joint) or None,
                  seed_from=str(seed_from) if seed_from else None,
                  train_targets=str(train_targets) if train_targets else None,
                  test_targets=str(test_targets) if test_targets else None)
    cfg = config_from_yaml(config, **fields) if config else make_config({k: v for k, v in fields.items() if v is not None})
    if set_:
        cfg = make_config({**cfg.model_dump(), "algo_params": {**cfg.algo_params, **_parse_sets(set_, cfg.algo)}})
    from neuroarm.experiments.runner import run_evolution

    summary = run_evolution(cfg, out, resume=resume, overwrite=overwrite, progress=progress)
    if report:
        from neuroarm.viz.report import write_report

        write_report(out)
    stop = f" (stopped by the {summary['minutes']:g}-minute budget)" if summary.get("stopped_by") == "minutes" else ""
    typer.echo(f"{summary['evals']} evals in {summary['wall_s']:.1f} s{stop}; train mean distance "
               f"{summary['train_mean_distance_m'] * 100:.2f} cm; test mean distance {summary['test_mean_distance_m'] * 100:.2f} cm "
               f"({summary['test']['n_targets']} targets) -> {out}")


def _pick_place(protocol: str, evals: Optional[int], seed: Optional[int], out: Path, overwrite: bool,
                progress: bool) -> None:
    from neuroarm.experiments.pickplace import PickPlaceConfig, run_pick_place

    cfg = PickPlaceConfig.for_pipeline(protocol, movement_evals=evals, seed=seed)
    s = run_pick_place(cfg, out, overwrite=overwrite, progress=progress)
    ev, sup = s["evaluation"], s["supervisor"]
    typer.echo(f"supervisor test accuracy {sup['test_accuracy'] * 100:.2f}% on {sup['n_test_pairs']} unseen pairs; "
               f"{ev['success']}/{ev['n_episodes']} episodes succeeded ({ev['wrong_subtask']} wrong sub-task, "
               f"{ev['failed_grasp']} failed grasp, {ev['inaccurate_release']} inaccurate release) -> {out}")


def _parse_sets(items: list[str], algo: str) -> dict:
    """``algo.name=value`` items -> {name: value}; the prefix must name the run's algorithm."""
    import yaml

    out = {}
    for item in items:
        key, sep, raw = item.partition("=")
        prefix, dot, name = key.strip().partition(".")
        if not sep or not dot or not name:
            raise UserError(f"--set {item!r}: expected ALGO.PARAM=VALUE, e.g. de.crossover_rate=0.5")
        if prefix != algo:
            raise UserError(f"--set {item!r}: parameter of {prefix!r}, but the run uses --algo {algo}")
        value = yaml.safe_load(raw)
        if isinstance(value, str):  # YAML 1.1 reads 1e-8 (no dot) as a string
            try:
                value = float(raw)
            except ValueError:
                raise UserError(f"--set {item!r}: value must be a number or true/false") from None
        out[name] = value
    return out


@app.command()
@handles_errors
def algos(n_params: int = typer.Option(387, min=1, help="problem size used to show default population sizes")) -> None:
    """List the optimizers with their default population size and parameters."""
    import dataclasses as dc

    from neuroarm.optimizers import all_optimizers

    for name, cls in sorted(all_optimizers().items()):
        try:
            popsize, params = cls.defaults(n_params)
        except Exception as exc:  # noqa: BLE001 - a strategy that cannot be built at this size
            typer.echo(f"{name:22s} (unavailable at n={n_params}: {exc})")
            continue
        flat = {f.name: getattr(params, f.name) for f in dc.fields(params) if f.name != "es"}
        if hasattr(params, "es"):
            flat.update({f.name: getattr(params.es, f.name) for f in dc.fields(params.es) if f.name != "std_init"})
        shown = {k: v for k, v in flat.items() if isinstance(v, (bool, int, float))}
        text = ", ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in shown.items())
        typer.echo(f"{name:22s} popsize={popsize:<4d} {text}")


@app.command()
@handles_errors
def evaluate(
    run_dir: Path = typer.Argument(..., help="run directory with controller.json/.npz"),
    targets: Optional[Path] = typer.Option(None, help="targets CSV (x,y,z); default: the protocol's test set"),
    as_json: bool = typer.Option(False, "--json", help="print metrics as JSON"),
    disable_joint: list[int] = typer.Option([], "--disable-joint", help="1-based joint that cannot move (repeatable)"),
) -> None:
    """Evaluate a run's controller: final distance (mean, median, p95), success at 1/2/5 cm, path length."""
    from neuroarm.experiments.evaluation import evaluate_run

    metrics = evaluate_run(run_dir, targets, tuple(disable_joint))
    if as_json:
        typer.echo(json.dumps(metrics, indent=2))
        return
    for k, v in metrics.items():
        typer.echo(f"{k:22s} {v:.6g}" if isinstance(v, float) else f"{k:22s} {v}")


@app.command()
@handles_errors
def report(run_dir: Path = typer.Argument(..., help="run directory")) -> None:
    """Write report.md and a self-contained report.html: convergence, final-distance histogram,
    3D tool paths (interactive in the HTML) and an animation of a few test episodes."""
    from neuroarm.viz.report import write_report

    md = write_report(run_dir)
    typer.echo(f"wrote {md} and {md.with_suffix('.html')}")


@app.command()
@handles_errors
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


@app.command()
@handles_errors
def bench(
    workload: list[str] = typer.Option(["report-reach"], help="report-reach | thesis-multistep-100k | neat-report | vector-env (repeatable)"),
    as_json: bool = typer.Option(False, "--json", help="print {'results': [...]} as JSON"),
    repeats: int = typer.Option(5, min=1, help="timed repetitions (the best is reported)"),
) -> None:
    """Measure speed beside a baseline run in the same process; prints ratios."""
    from neuroarm.bench import run_workloads

    results = run_workloads(workload, repeats=repeats)
    if as_json:
        typer.echo(json.dumps({"results": results}, indent=2))
        return
    for r in results:
        typer.echo(f"{r['workload']:22s} {r['metric']:20s} {r['value']:.4g}  vs {r['baseline']}: {r['baseline_value']:.4g}"
                   f"  ratio {r['ratio']:.2f}  ({r['machine']})")


STUDIES = ("thesis", "report", "pick-place", "beyond")


@app.command()
@handles_errors
def reproduce(
    study: str = typer.Argument(..., help=f"study to reproduce: {', '.join(STUDIES)}"),
    budget: str = typer.Option("quick", help="quick (reduced budgets, <= 5 min) or paper (the study's budgets)"),
    out: Path = typer.Option(..., help="directory for runs, results.md, results.json and figures/"),
    runs: int = typer.Option(5, min=2, help="runs per setting (pick-place: one system per setting, as the thesis)"),
    scale: float = typer.Option(1.0, min=1e-4, max=100.0, help="extra factor on every evaluation budget (smoke tests)"),
    progress: bool = typer.Option(True, help="show progress and the ETA of the whole reproduction"),
) -> None:
    """Run every experiment of a study (resumable: finished runs are kept) and write results beside the published numbers."""
    if study not in STUDIES:
        raise UserError(f"unknown study {study!r}; available: {', '.join(STUDIES)}")
    if study == "thesis":
        from neuroarm.reproduce.thesis import reproduce_thesis as run
    elif study == "report":
        from neuroarm.reproduce.report import reproduce_report as run
    elif study == "beyond":
        from neuroarm.reproduce.beyond import reproduce_beyond as run
    else:
        from neuroarm.reproduce.pick_place import reproduce_pick_place as run

    results = run(out, budget=budget, runs=runs, scale=scale, progress=progress)
    checked = [g for g in results["goals"] if g["met"] is not None]
    met = sum(g["met"] for g in checked)
    typer.echo(f"{study} reproduction ({budget}): {met}/{len(checked)} goals met; "
               f"{results['wall_s']:.0f} s -> {out / 'results.md'}")


@app.command()
@handles_errors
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


@app.command()
@handles_errors
def export(
    run_dir: Path = typer.Argument(..., help="run directory with controller.json/.npz"),
    format_: str = typer.Option(..., "--format", help="numpy (directory: controller.py + weights) | onnx (.onnx file)"),
    out: Path = typer.Option(..., help="directory (numpy) or .onnx file (onnx; a directory gets controller.onnx)"),
) -> None:
    """Export a run's MLP controller for use without neuroarm; prints bytes and microseconds per control step."""
    from neuroarm.export import export_run

    r = export_run(run_dir, format_, out)
    typer.echo(f"wrote {r.format} export to {r.path}: {len(r.files)} file(s), {r.n_bytes} bytes")
    typer.echo(f"matches neuroarm's actions on {r.n_checked} random observations: max difference {r.max_abs_error:.2g}")
    typer.echo(f"{r.us_per_step:.2f} microseconds per control step (one observation, CPU)")


@app.command("rl-baseline")
@handles_errors
def rl_baseline(
    algo: str = typer.Option(..., help="Stable-Baselines3 algorithm: sac | td3 | ppo"),
    her: bool = typer.Option(False, "--her", help="hindsight experience replay on neuroarm/ReachGoal-v0 (sac, td3)"),
    protocol: str = typer.Option("thesis-multistep", help="multi-step protocol: environment and test targets"),
    minutes: float = typer.Option(..., help="wall-clock training budget in minutes (setup included)"),
    seed: int = typer.Option(0, min=0, help="seed of the agent and its training targets"),
    n_envs: Optional[int] = typer.Option(None, min=1, help="parallel episodes (default 1 for sac/td3, 64 for ppo)"),
    device: str = typer.Option("cpu", help="torch device: cpu, cuda or auto"),
    out: Path = typer.Option(..., help="directory for summary.json, model.zip, vecnormalize.pkl, metrics.jsonl"),
    overwrite: bool = typer.Option(False, help="replace an existing directory"),
    progress: bool = typer.Option(True, help="show progress"),
) -> None:
    """Train a deep-RL baseline for --minutes, then test it (deterministic) like `neuroarm evaluate`."""
    from neuroarm.rl import make_rl_config, run_rl_baseline

    cfg = make_rl_config(algo=algo, her=her, protocol=protocol, minutes=minutes, seed=seed, n_envs=n_envs, device=device)
    s = run_rl_baseline(cfg, out, overwrite=overwrite, progress=progress)
    t = s["test"]
    typer.echo(f"{s['label']} on {s['protocol']}: {s['timesteps']:,} env steps ({s['episodes']:,} episodes) in "
               f"{s['train_wall_s']:.1f} s of training")
    typer.echo(f"test ({t['n_targets']} targets): mean {t['mean_distance_m'] * 100:.2f} cm, median "
               f"{t['median_distance_m'] * 100:.2f} cm, p95 {t['p95_distance_m'] * 100:.2f} cm, within 1 cm "
               f"{t['success_1cm'] * 100:.1f} %, within 5 cm {t['success_5cm'] * 100:.1f} % -> {out}")


def _sigterm_to_interrupt(signum, frame):
    raise KeyboardInterrupt


def main() -> None:
    import signal

    from neuroarm._platform import configure_host_devices, enable_compilation_cache

    configure_host_devices()
    enable_compilation_cache()
    signal.signal(signal.SIGTERM, _sigterm_to_interrupt)  # a killed run checkpoints like Ctrl-C
    if hasattr(signal, "SIGPIPE"):
        signal.signal(signal.SIGPIPE, signal.SIG_DFL)  # `neuroarm algos | head` ends quietly
    app()


if __name__ == "__main__":
    main()
