"""Ask/tell interface shared by every optimizer (STYLE principle 1, after evosax).

An optimizer object holds what fixes shapes (``n_params``, ``popsize``); tunable numbers are a
frozen ``Params``; everything that changes during a run is a ``State`` pytree. All methods are
pure and jittable; randomness comes in as a JAX key. Costs are minimised.

The registry holds two families, told apart by ``family``: ``vector`` optimizers (this class)
search the flat weights of a fixed network by ask/tell; ``genome`` ones (NEAT) grow networks
and breed in Python. Both have ``name``, ``family`` and ``defaults(n_params)``.
"""

from __future__ import annotations

import abc
import math
from typing import Any, ClassVar, Protocol

import jax

# (low, high) of optimizer parameters with a documented range, by name; others must only be finite
RANGES = {
    "crossover_rate": (0.0, 1.0), "differential_weight": (0.0, 2.0), "differential_weight_min": (0.0, 2.0),
    "differential_weight_max": (0.0, 2.0), "inertia_coeff": (0.0, 2.0), "cognitive_coeff": (0.0, 4.0),
    "social_coeff": (0.0, 4.0), "std_init": (0.0, math.inf), "restart_sigma": (0.0, math.inf),
    "weight_init_stdev": (0.0, math.inf), "conn_add_prob": (0.0, 1.0), "node_add_prob": (0.0, 1.0),
}


class Algorithm(Protocol):
    """What the registry and ``neuroarm algos`` know of every entry, whatever its family."""

    name: ClassVar[str]
    family: ClassVar[str]

    @classmethod
    def defaults(cls, n_params: int) -> tuple[int, Any]:
        """Default population size and params for a problem of ``n_params`` weights."""


class Optimizer(abc.ABC):
    """Base of all optimizers; subclasses set ``name`` and implement the four methods."""

    name: ClassVar[str]
    family: ClassVar[str] = "vector"

    def __init__(self, n_params: int, popsize: int | None = None) -> None:
        if n_params < 1:
            raise ValueError(f"n_params must be >= 1, got {n_params}")
        self.n_params = n_params
        self.popsize = popsize or self.default_popsize(n_params)
        if self.popsize < 2:
            raise ValueError(f"popsize must be >= 2, got {self.popsize}")

    @staticmethod
    def default_popsize(n_params: int) -> int:
        return 4 + int(3 * math.log(n_params))

    @classmethod
    def defaults(cls, n_params: int) -> tuple[int, Any]:
        """Default population size and params at ``n_params`` (builds the optimizer)."""
        opt = cls(n_params)
        return opt.popsize, opt.default_params()

    @abc.abstractmethod
    def default_params(self) -> Any:
        """Frozen dataclass of tunable numbers."""

    @abc.abstractmethod
    def init(self, key: jax.Array, params: Any, x0: jax.Array | None = None) -> Any:
        """Initial state; ``x0`` (n_params,) is the starting point (default: the params' mean)."""

    @abc.abstractmethod
    def ask(self, key: jax.Array, state: Any, params: Any) -> tuple[jax.Array, Any]:
        """Candidates (popsize, n_params) and the state to pass to :meth:`tell`."""

    @abc.abstractmethod
    def tell(self, state: Any, x: jax.Array, cost: jax.Array, params: Any) -> tuple[Any, dict[str, jax.Array]]:
        """Update from candidates ``x`` and their costs (popsize,); returns (state, metrics)."""

    def mean(self, state: Any) -> jax.Array:
        """The optimizer's current favourite solution (n_params,)."""
        return state.mean
