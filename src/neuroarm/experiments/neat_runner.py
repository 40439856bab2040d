"""NEAT through the same run directory as the other optimizers: progress, metrics.jsonl,
atomic checkpoints (population + RNG state), exact ``--resume``, controller export (genome
JSON + compiled network) and summary.json.

Breeding is neat-python's (Python); each generation's genomes are compiled to padded arrays and
evaluated in the batched rollout. ``max_nodes`` grows in steps of 8 so the rollout recompiles
only when the largest genome outgrows it.
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from neuroarm.controllers.neat_net import compile_genomes
from neuroarm.errors import UserError
from neuroarm.evaluate.rollout import population_evaluator
from neuroarm.experiments.checkpoint import save_checkpoint
from neuroarm.experiments.config import EvolveConfig
from neuroarm.experiments.controller_io import arm_dict, task_meta, write_controller_files
from neuroarm.experiments.objectives import episode_cost
from neuroarm.experiments.progress import RunProgress, unit_for
from neuroarm.experiments.runner import (CHECKPOINT, RunInterrupted, _prepare_dir, _truncate_metrics, budget_fields,
                                         progress_total, time_budget_s, write_summary)
from neuroarm.experiments.setup import Setup, build
from neuroarm.optimizers.neat import NeatSearch, genome_to_dict

DEFAULT_POPSIZE = 150


class GenomeEvaluator:
    """``genomes -> (P,) cost`` (the protocol's objective, e.g. mean final distance) on the
    training targets, one jitted evaluator per compiled shape."""

    def __init__(self, setup: Setup, config) -> None:
        self.setup, self.config, self.max_nodes, self.cache = setup, config, 8, {}

    def __call__(self, genomes: list) -> np.ndarray:
        net, params = compile_genomes(genomes, self.config, max_nodes=self.max_nodes)
        self.max_nodes = net.max_nodes
        if net not in self.cache:
            ev = population_evaluator(self.setup.task, net, jnp.asarray(self.setup.train_targets, jnp.float32), len(genomes),
                                      **self.setup.split("train"))
            objective = self.setup.protocol.objective
            self.cache[net] = jax.jit(lambda p: episode_cost(objective, ev(p)))
        return np.asarray(self.cache[net]({k: jnp.asarray(v) for k, v in params.items()}))


def run_neat(config: EvolveConfig, out: str | Path, resume: bool = False, overwrite: bool = False,
             progress: bool = True) -> dict:
    t0 = time.perf_counter()
    out = Path(out)
    setup = build(config)
    ckpt = _prepare_dir(out, config, setup, resume, overwrite)
    pop_size = config.popsize or DEFAULT_POPSIZE
    try:
        search = NeatSearch(setup.task.obs_size, setup.task.action_size, pop_size, seed=config.seed)
    except ValueError as exc:
        raise UserError(f"field 'popsize': {exc}") from None
    total_gens = math.ceil(config.evals / pop_size)
    gen, wall_before = 0, 0.0
    if ckpt:
        search.loads(bytes(ckpt["carry"]["neat"]))
        gen, wall_before = ckpt["generation"], ckpt["wall_s"]
        _truncate_metrics(out / "metrics.jsonl", gen)

    def wall():
        return wall_before + time.perf_counter() - t0

    evaluate = GenomeEvaluator(setup, search.config)
    cfg = config.model_dump(mode="json")
    last_ckpt = time.perf_counter()

    def checkpoint(committed):
        save_checkpoint(out / CHECKPOINT, generation=committed[0], carry={"neat": np.frombuffer(committed[1], np.uint8)},
                        wall_s=wall(), config=cfg)

    # the state at the last generation boundary: a signal can land inside neat-python's breeding,
    # whose half-bred population must never reach a checkpoint
    committed = (gen, search.dumps())
    budget = time_budget_s(config)
    with RunProgress(progress_total(config, total_gens * pop_size), gen * pop_size, enabled=progress,
                     label=f"{config.protocol} neat", unit=unit_for(setup.protocol.objective)) as bar, \
            (out / "metrics.jsonl").open("a") as fh:
        try:
            # checked after each generation (so one always runs), and at once for a resumed run
            out_of_time = budget is not None and gen > 0 and wall() >= budget
            while gen < total_gens and not out_of_time:
                stats = search.generation(evaluate)
                best_so_far = -search.best_genome.fitness
                fh.write(json.dumps({"generation": gen + 1, "evals": (gen + 1) * pop_size, **stats,
                                     "best_so_far": best_so_far, "max_nodes": evaluate.max_nodes,
                                     "wall_s": round(wall(), 4)}) + "\n")
                fh.flush()
                gen += 1
                committed = (gen, search.dumps())  # one store: generation and population stay consistent
                bar.update(gen * pop_size, best_so_far)
                out_of_time = budget is not None and wall() >= budget
                if time.perf_counter() - last_ckpt >= config.checkpoint_every_s or gen == total_gens or out_of_time:
                    checkpoint(committed)
                    last_ckpt = time.perf_counter()
        except KeyboardInterrupt:
            checkpoint(committed)
            raise RunInterrupted(out, committed[0]) from None
    return _finish_neat(setup, config, out, search, gen * pop_size, pop_size, wall)


def _finish_neat(setup: Setup, config: EvolveConfig, out: Path, search: NeatSearch, evals: int, pop_size: int, wall):
    best = search.best_genome
    net, params = compile_genomes([best], search.config)
    task = setup.task
    meta = {
        "format_version": 1, "kind": "neat", "protocol": setup.protocol.name,
        "arm": arm_dict(setup.arm),
        "network": {"n_in": net.n_in, "n_out": net.n_out, "max_nodes": net.max_nodes,
                    "activations": list(net.activations),
                    "layout": "controller.npz: W (1, nodes, slots) incoming weights per node in topological order, "
                              "bias, response, act, out_onehot (1, outputs, slots)"},
        "genome": genome_to_dict(best, search.config),
        "inputs": [{"block": k} for k in task.inputs],
        "mode": task.mode, **task_meta(task), "n_obstacles": task.n_obstacles,
        "max_delta_rad": task.max_delta, "n_steps": task.n_steps, "start_pose_rad": list(task.start_pose),
        "units": {"length": "m", "angle": "rad"},
    }
    write_controller_files(out, params, meta)
    n_conn = sum(1 for c in best.connections.values() if c.enabled)
    return write_summary(setup, config, out, net, {k: jnp.asarray(v) for k, v in params.items()}, -best.fitness, wall,
                         {"evals": int(evals), "generations": int(evals // pop_size), "popsize": pop_size,
                          "n_params": n_conn + len(best.nodes), "n_hidden": len(best.nodes) - net.n_out,
                          **budget_fields(config, evals)})
