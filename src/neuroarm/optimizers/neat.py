"""NEAT (Stanley & Miikkulainen 2002; the report's §2.1) with neat-python 2.x's genetic operators.

neat-python supplies innovation numbers, crossover aligned by innovation, speciation with
explicit fitness sharing, the minimal start (inputs wired straight to outputs, weights
N(0, weight_init_stdev^2); the report starts from zero weights), add-node / add-connection /
weight mutations and stagnation. Phenotypes are evaluated by our compiled, batched networks
(:mod:`neuroarm.controllers.neat_net`), never by neat-python's per-node loop.

neat-python draws from Python's global ``random`` module: a run seeds it, and its checkpoint
stores ``random.getstate()`` with the population, as plain data
(:mod:`neuroarm.optimizers.neat_state`), so a resumed run breeds exactly the same genomes. NEAT maximises fitness; we set ``fitness = -cost`` (a non-finite cost is the worst).
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Callable
from typing import ClassVar

import neat
import numpy as np

from neuroarm.controllers.neat_net import neat_config
from neuroarm.optimizers.neat_state import population_state, restore_population

DEFAULT_POPSIZE = 150  # neat-python's example and the report's


@dataclasses.dataclass(frozen=True)
class NeatParams:
    """Tunable numbers (neat-python's names): ``weight_init_stdev`` of the minimal start's weights
    (the report starts from zero), and the per-child probabilities of adding a connection or a node."""

    weight_init_stdev: float = 0.0
    conn_add_prob: float = 0.5
    node_add_prob: float = 0.2


class NEAT:
    """NEAT in the optimizer registry. Shapes go to the constructor as for the vector optimizers,
    here the network's ``n_in`` inputs and ``n_out`` outputs (its topology evolves, so there is no
    ``n_params``); :meth:`init` starts a population, which breeds in Python instead of ask/tell."""

    name: ClassVar[str] = "neat"
    family: ClassVar[str] = "genome"

    def __init__(self, n_in: int, n_out: int, popsize: int | None = None) -> None:
        self.n_in, self.n_out = n_in, n_out
        self.popsize = popsize or DEFAULT_POPSIZE
        if self.popsize < 2:
            raise ValueError(f"neat: popsize must be >= 2, got {self.popsize}")

    @classmethod
    def defaults(cls, n_params: int) -> tuple[int, NeatParams]:
        """Default population size and params (the same for every problem size)."""
        del n_params
        return DEFAULT_POPSIZE, NeatParams()

    def default_params(self) -> NeatParams:
        return NeatParams()

    def init(self, seed: int, params: NeatParams) -> "NeatPopulation":
        return NeatPopulation(self.n_in, self.n_out, self.popsize, seed, params.weight_init_stdev,
                              params.conn_add_prob, params.node_add_prob)


class NeatPopulation:
    """One NEAT population; ``generation(costs_fn)`` evaluates, breeds and speciates once."""

    def __init__(self, n_in: int, n_out: int, pop_size: int = DEFAULT_POPSIZE, seed: int = 0,
                 weight_init_stdev: float = 0.0, conn_add_prob: float = 0.5, node_add_prob: float = 0.2) -> None:
        if pop_size < 2:
            raise ValueError(f"neat: popsize must be >= 2, got {pop_size}")
        self.config = neat_config(n_in, n_out, pop_size, weight_init_stdev, conn_add_prob, node_add_prob)
        self.population = neat.Population(self.config, seed=seed)

    @property
    def pop_size(self) -> int:
        return self.config.pop_size

    @property
    def best_genome(self):
        return self.population.best_genome

    def generation(self, costs_fn: Callable[[list], np.ndarray]) -> dict[str, float]:
        """Evaluate the current genomes with ``costs_fn(genomes) -> (P,) costs``, then breed the next."""
        stats: dict[str, float] = {}

        def fitness_fn(items, config):
            genomes = [g for _, g in items]
            costs = np.asarray(costs_fn(genomes), np.float64)
            costs = np.where(np.isfinite(costs), costs, np.inf)
            for g, c in zip(genomes, costs):
                g.fitness = -float(c) if math.isfinite(c) else -1e30
            stats.update(best=float(costs.min()), mean=float(np.mean(costs[np.isfinite(costs)])) if np.isfinite(costs).any()
                         else math.inf, n_genomes=len(genomes))

        n_species = len(self.population.species.species)
        self.population.run(fitness_fn, 1)
        stats["n_species"] = float(n_species)
        return stats

    def dumps(self) -> bytes:
        """Population, species, counters, innovation tracker and the global RNG state, as JSON."""
        return json.dumps(population_state(self.population), separators=(",", ":")).encode()

    def loads(self, data: bytes) -> None:
        """Continue from :meth:`dumps` of a population with the same config (JSON; no code runs)."""
        restore_population(self.population, json.loads(data))


def genome_to_dict(genome, config) -> dict:
    """A genome as JSON-ready data: nodes (key, bias, response, activation, aggregation) and
    connections (in, out, weight, enabled, innovation)."""
    gc = config.genome_config
    return {
        "key": genome.key, "fitness": genome.fitness,
        "input_keys": list(gc.input_keys), "output_keys": list(gc.output_keys),
        "nodes": [{"key": k, "bias": n.bias, "response": n.response, "activation": n.activation,
                   "aggregation": n.aggregation} for k, n in sorted(genome.nodes.items())],
        "connections": [{"in": k[0], "out": k[1], "weight": c.weight, "enabled": c.enabled,
                         "innovation": getattr(c, "innovation", None)} for k, c in sorted(genome.connections.items())],
    }
