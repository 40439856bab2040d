"""The search of NEAT: neat-python breeds in Python, one generation per step of the loop.

Each generation's genomes are compiled to padded arrays and evaluated in the batched rollout.
``max_nodes`` grows in steps of 8 so the rollout recompiles only when the largest genome
outgrows it. The checkpoint carry is the population with the global RNG state as JSON
(:meth:`NeatPopulation.dumps`, plain data), so a resumed run breeds exactly the same genomes; the controller
is the best genome (JSON) and its compiled network.
"""

from __future__ import annotations

from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from neuroarm.controllers.neat_net import compile_genomes
from neuroarm.evaluate.rollout import population_evaluator
from neuroarm.experiments.config import EvolveConfig
from neuroarm.experiments.controller_io import arm_dict, task_meta, write_controller_files
from neuroarm.experiments.objectives import episode_cost
from neuroarm.experiments.search import Best, Search
from neuroarm.experiments.setup import Setup
from neuroarm.optimizers.neat import genome_to_dict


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


class GenomeSearch(Search):
    """One generation per :meth:`advance`; its metrics add the species count and ``max_nodes``."""

    def __init__(self, setup: Setup, config: EvolveConfig) -> None:
        super().__init__(setup, config)
        self.population = setup.optimizer.init(config.seed, setup.opt_params)
        self.evaluate = GenomeEvaluator(setup, self.population.config)

    def network(self) -> dict:
        return {"network": "neat", "n_inputs": self.setup.task.obs_size, "n_outputs": self.setup.task.action_size}

    def restore(self, carry) -> None:
        (blob,) = jax.tree.leaves(carry)  # the one leaf snapshot() returned: the population's JSON bytes
        self.population.loads(np.asarray(blob, np.uint8).tobytes())
        self.evaluate = GenomeEvaluator(self.setup, self.population.config)

    def advance(self, generation: int, n: int | None = None) -> list[dict[str, float]]:  # one generation, whatever n
        stats = self.population.generation(self.evaluate)
        return [{**stats, "best_so_far": -self.population.best_genome.fitness, "max_nodes": self.evaluate.max_nodes}]

    def snapshot(self):
        # a signal can land inside neat-python's breeding, whose half-bred population must never
        # reach a checkpoint: the loop keeps this copy of the last generation boundary
        return {"neat": np.frombuffer(self.population.dumps(), np.uint8)}

    def best(self) -> Best:
        genome = self.population.best_genome
        net, params = compile_genomes([genome], self.population.config)
        n_conn = sum(1 for c in genome.connections.values() if c.enabled)
        return Best(net, params, -genome.fitness,
                    {"n_params": n_conn + len(genome.nodes), "n_hidden": len(genome.nodes) - net.n_out})

    def save_controller(self, out: Path) -> None:
        genome, config, task = self.population.best_genome, self.population.config, self.setup.task
        net, params = compile_genomes([genome], config)
        meta = {
            "format_version": 1, "kind": "neat", "protocol": self.setup.protocol.name,
            "arm": arm_dict(self.setup.arm),
            "network": {"n_in": net.n_in, "n_out": net.n_out, "max_nodes": net.max_nodes,
                        "activations": list(net.activations),
                        "layout": "controller.npz: W (1, nodes, slots) incoming weights per node in topological order, "
                                  "bias, response, act, out_onehot (1, outputs, slots)"},
            "genome": genome_to_dict(genome, config),
            "inputs": [{"block": k} for k in task.inputs],
            "mode": task.mode, **task_meta(task), "n_obstacles": task.n_obstacles,
            "max_delta_rad": task.max_delta, "n_steps": task.n_steps, "start_pose_rad": list(task.start_pose),
            "units": {"length": "m", "angle": "rad"},
        }
        write_controller_files(out, params, meta)
