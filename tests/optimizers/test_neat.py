"""NEAT with batched phenotypes: the classic XOR check and exact resume from a dump."""

import jax.numpy as jnp
import numpy as np
import pytest

from neuroarm.controllers.neat_net import compile_genomes
from neuroarm.errors import UserError
from neuroarm.experiments.config import make_config
from neuroarm.experiments.setup import build
from neuroarm.optimizers import get_optimizer
from neuroarm.optimizers.neat import NEAT, NeatParams, NeatPopulation, genome_to_dict

XOR_IN = np.array([[0, 0], [0, 1], [1, 0], [1, 1]], np.float32).T  # (2, 4)
XOR_OUT = np.array([0, 1, 1, 0], np.float32)


def xor_costs(search):
    def costs(genomes):
        net, params = compile_genomes(genomes, search.config, max_nodes=16)
        x = jnp.broadcast_to(jnp.asarray(XOR_IN)[:, None, :], (2, len(genomes), 4))
        y = np.asarray(net.apply({k: jnp.asarray(v) for k, v in params.items()}, x))[0]  # (P, 4)
        return ((y - XOR_OUT) ** 2).sum(axis=1)
    return costs


def evolve_xor(seed, generations=100):
    """(generations NEAT took to solve XOR, or None, the population)."""
    search = NeatPopulation(2, 1, pop_size=150, seed=seed, weight_init_stdev=1.0)
    costs = xor_costs(search)
    for g in range(generations):
        stats = search.generation(costs)
        if stats["best"] < 0.1:  # all four outputs within ~0.16 of their targets
            return g + 1, search
    return None, search


def solve_xor(seed, generations=100):
    return evolve_xor(seed, generations)[0]


@pytest.mark.slow  # up to five runs of 100 generations (~25 s alone, 66 s in make test); make test's check
def test_neat_solves_xor_for_most_seeds():  # that NEAT solves XOR is test_neat_solves_xor_on_one_seed below
    solved = []  # at least 3 of seeds 0-4 solve; the seeds after the count is settled are not run
    for seed in range(5):
        solved.append(solve_xor(seed))
        if sum(s is not None for s in solved) >= 3 or sum(s is None for s in solved) > 2:
            break
    assert sum(s is not None for s in solved) >= 3, solved


def test_neat_solves_xor_on_one_seed():
    """Seed 0 solves XOR within 100 generations (measured: 35), and its best genome has a hidden node,
    which XOR needs from sigmoid nodes: NEAT's search grows the structure that solves it. Not the rate
    over seeds (seeds 2 and 3 fail at 100 generations): that is the slow test above."""
    generations, search = evolve_xor(0)
    assert generations is not None
    best = search.best_genome
    assert xor_costs(search)([best])[0] < 0.1
    assert set(best.nodes) - set(search.config.genome_config.output_keys), "no hidden node"


def test_dump_and_load_resume_exactly():
    a = NeatPopulation(2, 1, pop_size=50, seed=3, weight_init_stdev=1.0)
    costs = xor_costs(a)
    for _ in range(5):
        a.generation(costs)
    blob = a.dumps()
    straight = [a.generation(costs)["best"] for _ in range(5)]
    b = NeatPopulation(2, 1, pop_size=50, seed=99, weight_init_stdev=1.0)  # same config, other seed
    b.loads(blob)
    resumed = [b.generation(xor_costs(b))["best"] for _ in range(5)]
    assert straight == resumed
    d = genome_to_dict(b.best_genome, b.config)
    assert d["input_keys"] == [-1, -2] and d["connections"]


def test_neat_is_in_the_registry_with_the_reports_defaults():
    assert get_optimizer("neat") is NEAT and NEAT.family == "genome"
    assert NEAT.defaults(387) == (150, NeatParams(weight_init_stdev=0.0, conn_add_prob=0.5, node_add_prob=0.2))
    with pytest.raises(ValueError, match="popsize"):
        NEAT(3, 2, 1)


def test_a_neat_setup_builds_its_optimizer_and_checks_its_parameters():
    setup = build(make_config({"protocol": "toy-reach", "algo": "neat", "popsize": 30,
                               "algo_params": {"conn_add_prob": 0.3}}))
    assert isinstance(setup.optimizer, NEAT) and setup.optimizer.popsize == 30
    assert (setup.optimizer.n_in, setup.optimizer.n_out) == (setup.task.obs_size, setup.task.action_size)
    assert setup.opt_params == NeatParams(conn_add_prob=0.3)
    with pytest.raises(UserError, match=r"outside the allowed range \[0.0, 1.0\]"):
        build(make_config({"protocol": "toy-reach", "algo": "neat", "algo_params": {"node_add_prob": 1.5}}))
    with pytest.raises(UserError, match="unknown parameter"):
        build(make_config({"protocol": "toy-reach", "algo": "neat", "algo_params": {"sigma0": 0.1}}))
