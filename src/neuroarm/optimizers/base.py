"""Ask/tell interface shared by every optimizer (STYLE principle 1, after evosax).

An optimizer object holds what fixes shapes (``n_params``, ``popsize``); tunable numbers are a
frozen ``Params``; everything that changes during a run is a ``State`` pytree. All methods are
pure and jittable; randomness comes in as a JAX key. Costs are minimised.
"""

from __future__ import annotations

import abc
from typing import Any, ClassVar

import jax


class Optimizer(abc.ABC):
    """Base of all optimizers; subclasses set ``name`` and implement the four methods."""

    name: ClassVar[str]

    def __init__(self, n_params: int, popsize: int | None = None) -> None:
        if n_params < 1:
            raise ValueError(f"n_params must be >= 1, got {n_params}")
        self.n_params = n_params
        self.popsize = popsize or self.default_popsize(n_params)
        if self.popsize < 2:
            raise ValueError(f"popsize must be >= 2, got {self.popsize}")

    @staticmethod
    def default_popsize(n_params: int) -> int:
        return 4 + int(3 * __import__("math").log(n_params))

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
