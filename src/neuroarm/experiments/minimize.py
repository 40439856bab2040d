"""Minimise a batched cost with any registered ask/tell optimizer: jitted chunks of generations.

For problems that are not a reach run (the pick-and-place supervisor): ``cost(x (P, n)) -> (P,)``.
The reach runner (experiments.runner) shares :func:`generation_step` with it.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from functools import partial

import jax
import jax.numpy as jnp
import numpy as np

from neuroarm.experiments.progress import RunProgress
from neuroarm.optimizers import get_optimizer


def generation_step(opt, params, objective: Callable, extras: Callable = lambda best: {}):
    """``carry -> (carry, stats)`` for one generation; carry = (key, state, best_x, best_cost)."""

    def generation(carry):
        key, state, best_x, best_cost = carry
        key, k_ask = jax.random.split(key)
        x, state = opt.ask(k_ask, state, params)
        cost = objective(x)
        cost = jnp.where(jnp.isfinite(cost), cost, jnp.inf)
        state, opt_metrics = opt.tell(state, x, cost, params)
        i = jnp.argmin(cost)
        better = cost[i] < best_cost
        best_x = jnp.where(better, x[i], best_x)
        best_cost = jnp.where(better, cost[i], best_cost)
        stats = {"best": cost.min(), "mean": cost.mean(), **opt_metrics, **extras(x[i])}
        return (key, state, best_x, best_cost), {k: jnp.asarray(v, jnp.float32) for k, v in stats.items()}

    return generation


@dataclasses.dataclass(frozen=True)
class Minimum:
    best_x: np.ndarray  # (n,)
    best_cost: float
    evals: int
    history: list[dict]  # one line per generation: generation, evals, best, mean, best_so_far
    wall_s: float


def minimize(cost: Callable[[jax.Array], jax.Array], n_params: int, evals: int, seed: int, algo: str = "cmaes",
             popsize: int | None = None, sigma0: float = 0.1, chunk_gens: int = 100, progress: bool = True,
             label: str = "minimize", unit: str = "cost") -> Minimum:
    """Run ``ceil(evals / popsize)`` generations from the optimizer's default start (zeros)."""
    t0 = time.perf_counter()
    opt = get_optimizer(algo)(n_params, popsize)
    params = dataclasses.replace(opt.default_params(), sigma0=sigma0)
    key, k_init = jax.random.split(jax.random.PRNGKey(seed))
    state = opt.init(k_init, params)
    carry = (key, state, opt.mean(state), jnp.asarray(jnp.inf, jnp.float32))
    generation = generation_step(opt, params, cost)
    total = math.ceil(evals / opt.popsize)

    @partial(jax.jit, static_argnums=1)
    def chunk(carry, length: int):
        def body(c, _):
            c, stats = generation(c)
            return c, {**stats, "best_so_far": c[3]}
        return jax.lax.scan(body, carry, None, length=length)

    history: list[dict] = []
    with RunProgress(total * opt.popsize, 0, enabled=progress, label=label, unit=unit) as bar:
        done = 0
        while done < total:
            length = min(chunk_gens, total - done)
            carry, stats = chunk(carry, length)
            stats = {k: np.asarray(v) for k, v in stats.items()}
            for k in range(length):
                g = done + k + 1
                history.append({"generation": g, "evals": g * opt.popsize,
                                **{name: float(v[k]) for name, v in stats.items() if v.ndim == 1}})
            done += length
            bar.update(done * opt.popsize, float(stats["best_so_far"][-1]))
    return Minimum(np.asarray(carry[2]), float(carry[3]), total * opt.popsize, history, time.perf_counter() - t0)
