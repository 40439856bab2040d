"""Every evosax strategy behind our ask/tell interface, by name, through one generic adapter.

evosax (Lange 2022) ships DE, PSO, Sep-CMA-ES, LM-MA-ES, OpenAI-ES, SNES, PGPE, GAs and more
with a common ``init/ask/tell``; this module wraps any of them: flat parameter vectors, our
``(state, metrics)`` tell, a PRNG key for evosax's tell carried in the state, and thesis
defaults where the thesis gives them:

- ``de``: DifferentialEvolution with elitism off (rand/1/bin, Storn & Price 1997), population
  200, F 0.2, CR 0.9 (thesis §3.4).
- ``pso``: inertia-weight PSO, population 100, inertia 0.4, cognitive 1.5, social 2.0.

Population-based strategies start from ``x0 + sigma0 * N(0, I)`` marked unevaluated (cost
inf), so their first generation is their first evaluation; distribution-based ones start their
mean at ``x0`` with ``std_init = sigma0`` where they have one.
"""

from __future__ import annotations

import dataclasses
import functools
import re
from typing import Any, ClassVar

import jax
import jax.numpy as jnp

from neuroarm.optimizers.base import Optimizer

# strategies whose constructor or semantics do not fit "one population, one cost per member"
_EXCLUDED = {"RandomSearch", "SV_CMA_ES", "SV_Open_ES", "NoiseReuseES", "PersistentES"}
_ALIASES = {"DifferentialEvolution": "de", "PSO": "pso", "CMA_ES": "evosax_cma_es", "xNES": "xnes",
            "iAMaLGaM_Full": "iamalgam_full", "iAMaLGaM_Univariate": "iamalgam_univariate", "EvoTF_ES": "evotf_es",
            "CMAAnchoredLES": "cma_anchored_les"}

THESIS = {
    "de": {"popsize": 200, "params": {"elitism": False, "differential_weight": 0.2, "differential_weight_min": 0.2,
                                      "differential_weight_max": 0.2, "crossover_rate": 0.9}},
    "pso": {"popsize": 100, "params": {"inertia_coeff": 0.4, "cognitive_coeff": 1.5, "social_coeff": 2.0}},
}

MIN_POPSIZE = {"de": 4}


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class EvosaxParams:
    """``es``: the evosax strategy's own Params; ``sigma0``: initial spread (std_init or population scale)."""

    es: Any
    sigma0: float = 0.1


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class EvosaxState:
    es: Any  # the strategy's own state
    tell_key: jax.Array  # evosax's tell takes a key; drawn in ask from the caller's key


def registry_name(evosax_name: str) -> str:
    """``Sep_CMA_ES`` -> ``sep_cma_es``, ``DifferentialEvolution`` -> ``de`` (aliases for the thesis trio)."""
    if evosax_name in _ALIASES:
        return _ALIASES[evosax_name]
    snake = re.sub(r"(?<=[a-z0-9])(?=[A-Z])", "_", evosax_name).lower()
    return re.sub(r"_+", "_", snake)


class EvosaxOptimizer(Optimizer):
    """Base of the generated adapter classes; ``evosax_cls`` is set per subclass."""

    evosax_cls: ClassVar[type]

    def __init__(self, n_params: int, popsize: int | None = None) -> None:
        chosen = popsize or THESIS.get(self.name, {}).get("popsize")
        super().__init__(n_params, chosen)
        low = MIN_POPSIZE.get(self.name, 2)
        if self.popsize < low:
            raise ValueError(f"{self.name}: popsize must be >= {low}, got {self.popsize}")
        try:
            self.es = self.evosax_cls(population_size=self.popsize, solution=jnp.zeros(n_params, jnp.float32))
        except AssertionError as exc:  # evosax states its constraints as asserts (e.g. mirrored sampling)
            if chosen is None and "even" in str(exc):
                self.popsize += 1  # default size: round up to the even number antithetic sampling needs
                self.es = self.evosax_cls(population_size=self.popsize, solution=jnp.zeros(n_params, jnp.float32))
            else:
                raise ValueError(f"{self.name}: {exc or 'invalid popsize'} (popsize {self.popsize})") from None
        self.population_based = hasattr(self.es, "get_population")

    def default_params(self) -> EvosaxParams:
        es_params = self.es.default_params
        overrides = THESIS.get(self.name, {}).get("params", {})
        return EvosaxParams(es=es_params.replace(**overrides) if overrides else es_params)

    def param_names(self) -> list[str]:
        """Tunable names: ``sigma0`` (which sets evosax's ``std_init``) and the strategy's own fields."""
        return ["sigma0", *[f.name for f in dataclasses.fields(self.es.default_params) if f.name != "std_init"]]

    def init(self, key: jax.Array, params: EvosaxParams, x0: jax.Array | None = None) -> EvosaxState:
        x0 = jnp.zeros(self.n_params, jnp.float32) if x0 is None else jnp.asarray(x0, jnp.float32)
        es_params = self._es_params(params)
        k_pop, k_init, k_tell = jax.random.split(key, 3)
        if self.population_based:
            pop = x0 + params.sigma0 * jax.random.normal(k_pop, (self.popsize, self.n_params), jnp.float32)
            state = self.es.init(k_init, pop, jnp.full((self.popsize,), jnp.inf, jnp.float32), es_params)
        else:
            state = self.es.init(k_init, x0, es_params)
        return EvosaxState(es=state, tell_key=k_tell)

    def _es_params(self, params: EvosaxParams):
        """The strategy's params with ``std_init`` set from ``sigma0`` where it has one."""
        return params.es.replace(std_init=params.sigma0) if hasattr(params.es, "std_init") else params.es

    def ask(self, key: jax.Array, state: EvosaxState, params: EvosaxParams) -> tuple[jax.Array, EvosaxState]:
        k_ask, k_tell = jax.random.split(key)
        x, es_state = self.es.ask(k_ask, state.es, self._es_params(params))
        return x.astype(jnp.float32), EvosaxState(es=es_state, tell_key=k_tell)

    def tell(self, state: EvosaxState, x: jax.Array, cost: jax.Array, params: EvosaxParams) -> tuple[EvosaxState, dict]:
        cost = jnp.where(jnp.isfinite(cost), cost, jnp.inf)  # NaN/inf: the worst, never "failed"
        es_state, _ = self.es.tell(state.tell_key, x, cost, state.es, self._es_params(params))
        return EvosaxState(es=es_state, tell_key=state.tell_key), {}

    def mean(self, state: EvosaxState) -> jax.Array:
        s = state.es
        if self.population_based:
            return s.population[jnp.argmin(s.fitness)]
        return s.mean


@functools.cache
def evosax_optimizers() -> dict[str, type[EvosaxOptimizer]]:
    """Adapter classes for every usable evosax strategy, keyed by registry name (imports evosax)."""
    # the one import kept local: evosax.algorithms takes ~1.8 s to import (it builds every
    # strategy's module), which a CMA-ES run, NEAT or `neuroarm --help` should not pay
    from evosax.algorithms import algorithms

    out = {}
    for evosax_name, cls in sorted(algorithms.items()):
        if evosax_name in _EXCLUDED:
            continue
        name = registry_name(evosax_name)
        out[name] = type(f"Evosax_{evosax_name}", (EvosaxOptimizer,),
                         {"name": name, "evosax_cls": cls, "__doc__": f"evosax {evosax_name} through the generic adapter."})
    return out
