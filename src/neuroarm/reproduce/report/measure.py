"""Measurements of the report reproduction over its finished runs: each setting's metrics, the
best network against the baselines (analytical IK, potential field, path planner) on the same
training set (report §3.1, §3.2, Tables 3.1-3.3), the rank-sum tests and the improved protocols
on the faithful protocols' scenarios (our samples of the report's protocol) and on fresh ones."""

from __future__ import annotations

from pathlib import Path

import jax.numpy as jnp
import numpy as np

from neuroarm.baselines.controllers import IKController, PathPlanner, PotentialField
from neuroarm.evaluate import episode_metrics, rollout_policy
from neuroarm.evaluate.metrics import report_fitness
from neuroarm.experiments.evaluation import evaluate_run, paths_for
from neuroarm.experiments.protocols import TARGET_FAMILIES, get_protocol
from neuroarm.reproduce.report.plan import FAITHFUL, FRESH_SCENARIO_SEED, SETTINGS
from neuroarm.reproduce.spec import load_summary, run_dir
from neuroarm.reproduce.stats import mean_std, rank_sum
from neuroarm.tasks import write_scenarios_csv, write_targets_csv


def setting_metrics(out: Path, names: list[str], split: str = "train") -> dict:
    """Mean ± std over runs of the episode metrics of each run's best network."""
    rows = [load_summary(out, n)[split] for n in names]
    keys = ("mean_fitness", "mean_distance_m", "mean_path_length_m", "mean_path_length_no_collision_m",
            "path_to_straight_ratio", "collisions", "avoided", "reached_without_collision", "distance_covered")
    return {k: mean_std([r[k] for r in rows]) for k in keys if all(k in r for r in rows)} | {"runs": names}


def best_run(out: Path, names: list[str]) -> str:
    """The run whose best network has the highest training fitness (the report's "best network")."""
    return max(names, key=lambda n: load_summary(out, n)["train"]["mean_fitness"])


def episodes_of(out: Path, protocol_name: str, controller, scenarios: str | None = None) -> dict:
    """Training-set episodes of a run directory's network or a baseline policy: metrics, tool and
    joint paths (``scenarios``: the protocol whose training set to use, default ``protocol_name``)."""
    proto = get_protocol(protocol_name)
    targets = get_protocol(scenarios or protocol_name).train_targets()
    obstacles = proto.obstacles_for(targets)
    if isinstance(controller, (str, Path)):
        _, ep, tools, qs = paths_for(controller, targets, obstacles)
    else:
        ep, tools, qs = rollout_policy(proto.make_task(), controller, jnp.asarray(targets, jnp.float32),
                                       None if obstacles is None else jnp.asarray(obstacles, jnp.float32))
        tools, qs = np.asarray(tools[:, 0]), np.asarray(qs[:, 0])
    fit = np.asarray(report_fitness(np.asarray(ep.d_start[0], np.float64), np.asarray(ep.final_distance[0]),
                                    np.asarray(ep.path_length[0]), np.asarray(ep.collided[0])))
    return {"metrics": episode_metrics(ep), "tools": np.asarray(tools), "qs": np.asarray(qs), "fitness": fit,
            "targets": targets, "obstacles": obstacles}


def zero_residual(task, state) -> jnp.ndarray:
    """The improved obstacle controller with the network's share removed: a zero displacement
    residual and no stop, so the base step and the safety filter act alone."""
    return jnp.zeros((task.action_size,) + state.done.shape, state.tool.dtype)


def joint_distances(qs_nn: np.ndarray, qs_ik: np.ndarray) -> dict:
    """Report Table 3.1: per joint (1-3), the mean over targets of the mean / RMS / max absolute
    difference (degrees) between the two joint trajectories over the episode's time steps."""
    d = np.degrees(np.abs(qs_nn[..., :3] - qs_ik[..., :3]))  # (T+1, E, 3)
    return {"L1": d.mean(axis=0).mean(axis=0).tolist(), "L2": np.sqrt((d ** 2).mean(axis=0)).mean(axis=0).tolist(),
            "Linf": d.max(axis=0).mean(axis=0).tolist()}


def scenario_metrics(out: Path, names: list[str], protocol_name: str, seed: int | None = None) -> dict:
    """Improved runs on the scenarios of their faithful protocol (``FAITHFUL``): its training set
    (168 targets or 96 scenarios: the faithful-protocol scenarios), or as many drawn with ``seed`` (``neuroarm targets
    --seed``: fresh scenarios). The scenario file is written under ``out/evals``."""
    proto = get_protocol(FAITHFUL[protocol_name])
    csv = out / "evals" / f"{proto.name}-{'train' if seed is None else f'seed{seed}'}.csv"
    if not csv.is_file():
        csv.parent.mkdir(exist_ok=True)
        pts = proto.train_targets() if seed is None else \
            TARGET_FAMILIES[proto.targets](np.random.default_rng(seed), proto.n_train)
        if proto.n_obstacles:
            write_scenarios_csv(csv, pts, proto.obstacles_for(pts))
        else:
            write_targets_csv(csv, pts)
    rows = [evaluate_run(run_dir(out, n), csv) for n in names]
    keys = ("mean_distance_m", "path_to_straight_ratio", "collisions", "reached_without_collision", "mean_path_length_m",
            "mean_path_length_no_collision_m", "held_episodes")
    return {"targets_seed": seed, "n": proto.n_train} | {k: mean_std([r[k] for r in rows]) for k in keys}


def comparisons(out: Path, runs: int) -> dict:
    names = {s: [f"{s}-{k}" for k in range(runs)] for s in SETTINGS}
    res = {s: {"train": setting_metrics(out, n), "test": setting_metrics(out, n, "test")} for s, n in names.items()}
    best = {s: best_run(out, names[s]) for s in ("neat-reach", "neat-obst", "cma-reach", "cma-obst",
                                                 "neat-reach-short", "neat-obst-short")}
    ep = {}
    for sfx, reach, obst in (("", "report-reach", "report-obstacles"),
                             ("-short", "report-reach-short", "report-obstacles-short")):
        ep |= {f"nn-reach{sfx}": episodes_of(out, reach, run_dir(out, best[f"neat-reach{sfx}"])),
               f"nn-obst{sfx}": episodes_of(out, obst, run_dir(out, best[f"neat-obst{sfx}"])),
               f"ik{sfx}": episodes_of(out, reach, IKController()),
               f"pf{sfx}": episodes_of(out, reach, PotentialField()),
               f"planner{sfx}": episodes_of(out, obst, PathPlanner())}
    res["best"] = best
    res["baselines"] = {k: ep[k]["metrics"] for k in ("ik", "pf", "planner", "ik-short", "pf-short", "planner-short")}
    res["best_metrics"] = {k: ep[k]["metrics"] for k in ("nn-reach", "nn-obst", "nn-reach-short", "nn-obst-short")}
    res["ik_joint_distance_deg"] = joint_distances(ep["nn-reach"]["qs"], ep["ik"]["qs"])
    fit = lambda s: [load_summary(out, n)["train"]["mean_fitness"] for n in names[s]]  # noqa: E731
    res["tests"] = {"cma-es > neat fitness (no obstacles)": rank_sum([-v for v in fit("cma-reach")], [-v for v in fit("neat-reach")]),
                    "cma-es > neat fitness (obstacles)": rank_sum([-v for v in fit("cma-obst")], [-v for v in fit("neat-obst")])}
    res["fresh"] = {}
    for s, proto in (("imp-reach", "report-reach-improved"), ("imp-obst", "report-obstacles-improved")):
        res[s]["report"] = scenario_metrics(out, names[s], proto)  # the faithful-protocol scenarios
        res["fresh"][s] = scenario_metrics(out, names[s], proto, FRESH_SCENARIO_SEED)
    res["baselines"]["imp-obst-zero"] = episodes_of(out, "report-obstacles-improved", zero_residual,
                                                    "report-obstacles")["metrics"]
    return res, ep
