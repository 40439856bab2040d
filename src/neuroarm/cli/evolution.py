"""``neuroarm evolve``: one evolution run, or a pick-and-place pipeline stage by stage."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Optional

import typer

from neuroarm.errors import UserError

STARTED = time.perf_counter()  # the command's start (this module loads with the CLI): --minutes counts from here


def evolve(
    protocol: Optional[str] = typer.Option(None, help="protocol (neuroarm protocols); default thesis-multistep"),
    algo: Optional[str] = typer.Option(None, help="optimizer: cmaes, de, pso or any name from `neuroarm algos`"),
    evals: Optional[int] = typer.Option(None, min=1, help="evaluation budget (default: the protocol's, 25000 to 300000; "
                                                          "pick-and-place: its movement network's; with --minutes: none)"),
    minutes: Optional[float] = typer.Option(None, help="wall-clock budget: stop after this many minutes (setup and "
                                                       "compilation included), checkpoint and summary as usual"),
    seed: Optional[int] = typer.Option(None, min=0, help="PRNG seed"),
    popsize: Optional[int] = typer.Option(None, min=2, help="population size (default: thesis value)"),
    sigma0: Optional[float] = typer.Option(None, help="initial spread around the start mean (default 0.1): "
                                                "CMA-ES's step size, the evosax strategies' std_init or initial population "
                                                "scale (de, pso, ...); NEAT has none and ignores it"),
    hidden: Optional[str] = typer.Option(None, help="hidden layer sizes, comma separated, e.g. 20 or 32,32"),
    arm: Optional[str] = typer.Option(None, help="arm preset or DH file (.yaml/.toml) replacing the protocol's"),
    train_targets: Optional[Path] = typer.Option(None, help="training targets CSV (x,y,z); a scene protocol: a scenario file"),
    test_targets: Optional[Path] = typer.Option(None, help="test targets CSV (x,y,z); a scene protocol: a scenario file"),
    scene: Optional[Path] = typer.Option(None, help="scene file (docs/scenes.md) of a scene protocol (scene-reach); "
                                                   "default: its shipped scene, examples/scenes/table-boxes.yaml"),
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
    one: movement network, data set, supervisor, evaluation (continued with --resume at the stage it was in)."""
    from neuroarm.experiments.config import config_from_yaml, make_config
    from neuroarm.experiments.pickplace import PIPELINES, PickPlaceConfig, run_pick_place
    from neuroarm.seeds import check_seed

    check_seed(seed, "--seed")

    if protocol in PIPELINES:
        others = dict(algo=algo, popsize=popsize, sigma0=sigma0, hidden=hidden, arm=arm, scene=scene, train_targets=train_targets,
                      test_targets=test_targets, config=config, seed_from=seed_from, minutes=minutes,
                      checkpoint_every=checkpoint_every)
        given = [k for k, v in others.items() if v is not None] + (["set"] if set_ else []) + \
            (["disable-joint"] if disable_joint else []) + ([] if report else ["no-report"])
        if given:
            raise UserError(f"--{given[0].replace('_', '-')}: not an option of the pick-and-place protocol {protocol!r} "
                            f"(it takes --evals for the movement network, --seed, --out, --resume, --overwrite, --no-progress)")
        pp = PickPlaceConfig.for_pipeline(protocol, movement_evals=evals, seed=seed)
        return _echo_pick_place(run_pick_place(pp, out, overwrite=overwrite, progress=progress, resume=resume), out)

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
                  test_targets=str(test_targets) if test_targets else None,
                  scene=str(scene) if scene else None)
    cfg = config_from_yaml(config, **fields) if config else make_config({k: v for k, v in fields.items() if v is not None})
    if set_:
        cfg = make_config({**cfg.model_dump(), "algo_params": {**cfg.algo_params, **_parse_sets(set_, cfg.algo)}})
    from neuroarm.experiments.runner import run_evolution

    where = out.absolute()  # taken now: an --overwrite of "." replaces the directory "." names
    summary = run_evolution(cfg, out, resume=resume, overwrite=overwrite, progress=progress, config_file=config,
                            started=STARTED, report_after=report)
    if report:
        _report(where, cfg.protocol, progress)
    stop = f" (stopped by the {summary['minutes']:g}-minute budget)" if summary.get("stopped_by") == "minutes" else ""
    typer.echo(f"{summary['evals']} evals in {summary['wall_s']:.1f} s{stop}; train mean distance "
               f"{summary['train_mean_distance_m'] * 100:.2f} cm; test mean distance {summary['test_mean_distance_m'] * 100:.2f} cm "
               f"({summary['test']['n_targets']} targets) -> {out}")


def _report(where: Path, protocol: str, progress: bool) -> None:
    """Write the run's report, its phases shown as they run; its time is kept for the next run's
    ``--minutes`` reserve (:class:`neuroarm.experiments.pacing.Timings`)."""
    from neuroarm.experiments.pacing import Timings, record_report
    from neuroarm.experiments.progress import Phases
    from neuroarm.viz.animate import simulated_paths
    from neuroarm.viz.report import write_report

    t = time.perf_counter()
    with Phases("report", enabled=progress) as phase:
        write_report(where, phase=phase, simulate=simulated_paths)
    record_report(Timings.default(), protocol, time.perf_counter() - t)


def _echo_pick_place(s: dict, out: Path) -> None:
    """The line ``evolve`` prints for a finished pick-and-place pipeline (its summary ``s``)."""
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
