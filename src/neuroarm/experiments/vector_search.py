"""The search of a vector optimizer (CMA-ES, the evosax strategies): jitted chunks of
ask -> rollout -> tell over the MLP's flat weights.

The carry is ``(key, optimizer state, best_x, best_cost)``. Every chunk has the same length and
compiles once; generations at or past a traced stop (the budget, or the end of a shorter step the
runner's pacer chose) are skipped inside it, so steps of any length compute the same generations
and a resumed run replays exactly the computation of an uninterrupted one.
"""

from __future__ import annotations

import inspect
from functools import partial
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from neuroarm.experiments.config import EvolveConfig
from neuroarm.experiments.controller_io import save_controller
from neuroarm.experiments.minimize import generation_step
from neuroarm.experiments.objectives import make_objective
from neuroarm.experiments.search import Best, Search
from neuroarm.experiments.setup import Setup


def make_chunk(setup: Setup, total_gens: int):
    """Jitted ``(carry, first_gen, length) -> (carry, per-generation metrics)``.

    Generations at or past ``total_gens`` are skipped, so every chunk has the same length and
    compiles once (the last, partial chunk included).
    """
    opt, params = setup.optimizer, setup.opt_params
    objective, extras = make_objective(setup, opt.popsize)
    generation = generation_step(opt, params, objective, extras)  # cost: mean final distance (m), or the imitation MSE

    def skip(carry):
        _, shapes = jax.eval_shape(generation, carry)
        return carry, jax.tree.map(lambda s: jnp.full(s.shape, jnp.nan, s.dtype), shapes)

    def maybe_generation(carry, g, stop):
        carry, stats = jax.lax.cond(g < stop, generation, skip, carry)
        return carry, {**stats, "best_so_far": carry[3]}

    @partial(jax.jit, static_argnums=2)
    def chunk(carry, first_gen, length: int, stop_gen=total_gens):
        # generations from stop_gen on are skipped (a traced bound: a shorter step reuses this program)
        stop = jnp.minimum(stop_gen, total_gens)
        return jax.lax.scan(lambda c, g: maybe_generation(c, g, stop), carry, first_gen + jnp.arange(length))

    return chunk


def initial_carry(setup: Setup, seed: int):
    """``(key, state, x0, inf)``: the optimizer started at the seed network (``--seed-from``) or its default."""
    key = jax.random.PRNGKey(seed)
    key, k_init = jax.random.split(key)
    opt = setup.optimizer
    if setup.x0 is None:
        state = opt.init(k_init, setup.opt_params)
    elif "inject" in inspect.signature(opt.init).parameters:  # seeded CMA-ES: mean + injection
        state = opt.init(k_init, setup.opt_params, x0=jnp.asarray(setup.x0), inject=True)
    else:
        state = opt.init(k_init, setup.opt_params, x0=jnp.asarray(setup.x0))
    x0 = opt.mean(state)
    return (key, state, x0, jnp.asarray(jnp.inf, jnp.float32))


class VectorSearch(Search):
    """``chunk_evals // popsize`` generations per :meth:`advance`, in one jitted scan."""

    def __init__(self, setup: Setup, config: EvolveConfig) -> None:
        super().__init__(setup, config)
        self.chunk_gens = max(1, config.chunk_evals // self.popsize)
        self.carry = initial_carry(setup, config.seed)
        self._chunk = make_chunk(setup, self.generations)

    def network(self) -> dict:
        mlp = self.setup.mlp
        return {"network_sizes": list(mlp.sizes), "n_params": mlp.n_params, "popsize": self.popsize}

    def restore(self, carry) -> None:
        treedef = jax.tree.structure(self.carry)
        self.carry = jax.tree.unflatten(treedef, [jnp.asarray(x) for x in jax.tree.leaves(carry)])

    def advance(self, generation: int, n: int | None = None) -> list[dict[str, float]]:
        length = min(self.chunk_gens if n is None else max(1, min(n, self.chunk_gens)), self.generations - generation)
        carry, stats = self._chunk(self.carry, jnp.int32(generation), self.chunk_gens, jnp.int32(generation + length))
        stats = jax.device_get(stats)  # one transfer of the chunk's metrics, then plain floats
        self.carry = carry
        columns = {name: np.asarray(v[:length], np.float64).tolist() for name, v in stats.items()}
        return [dict(zip(columns, row)) for row in zip(*columns.values())]

    def snapshot(self):
        return self.carry

    def best(self) -> Best:
        best_x = np.asarray(self.carry[2])
        return Best(self.setup.mlp, best_x[None], float(self.carry[3]), {"n_params": self.setup.mlp.n_params})

    def save_controller(self, out: Path) -> None:
        save_controller(out, self.setup, np.asarray(self.carry[2]))
