"""What the runner's one generation loop drives: a search, whatever the algorithm family.

A vector optimizer (CMA-ES, the evosax strategies) is pure and jitted: its search runs chunks of
ask -> rollout -> tell inside ``jax.lax.scan`` (:mod:`neuroarm.experiments.vector_search`). NEAT
breeds genomes with neat-python in host Python, one generation at a time
(:mod:`neuroarm.experiments.neat_search`). The loop (:mod:`neuroarm.experiments.runner`) sees
only this interface; it owns progress, ``metrics.jsonl``, checkpoints, the time budget and
interruption, so both families behave alike on disk.

The search holds its state; :meth:`Search.advance` replaces it in one store after the work is
done, and :meth:`Search.snapshot` returns it as the checkpoint's carry. A signal that lands
inside ``advance`` therefore never reaches a checkpoint half-done: the loop saves the snapshot
it took at the last generation boundary.
"""

from __future__ import annotations

import abc
import dataclasses
import math
from pathlib import Path
from typing import Any

from neuroarm.experiments.config import EvolveConfig
from neuroarm.experiments.setup import Setup


@dataclasses.dataclass(frozen=True)
class Best:
    """The best network found: what :func:`neuroarm.evaluate.rollout` runs and its training cost."""

    controller: Any  # MLP or compiled NEAT net (static shape)
    params: Any  # its parameters with a population axis of 1 (NumPy)
    cost: float  # the protocol's training cost (m, -fitness or rad²)
    fields: dict  # summary fields of its size: n_params (and n_hidden for NEAT)


class Search(abc.ABC):
    """One run's search from the optimizer in ``setup``, started from ``config.seed``.

    ``generations`` is the evaluation budget in generations (``ceil(evals / popsize)``); a run
    stops there at the latest.
    """

    def __init__(self, setup: Setup, config: EvolveConfig) -> None:
        self.setup = setup
        self.popsize: int = setup.optimizer.popsize
        self.generations = math.ceil(config.evals / self.popsize)

    @abc.abstractmethod
    def network(self) -> dict:
        """The network part of ``config.yaml``'s ``resolved`` (checked again on resume)."""

    @abc.abstractmethod
    def restore(self, carry: Any) -> None:
        """Continue from a checkpoint's carry (as :meth:`snapshot` returned it, loaded from disk)."""

    @abc.abstractmethod
    def advance(self, generation: int, n: int | None = None) -> list[dict[str, float]]:
        """Run the generations after ``generation`` (at least one, never past :attr:`generations`;
        at most ``n`` when given, the pacer's choice: :mod:`neuroarm.experiments.pacing`); one
        metrics dict per generation, each with ``best`` and ``best_so_far``."""

    @abc.abstractmethod
    def snapshot(self) -> Any:
        """The current state as a checkpoint carry (a pytree of arrays); immutable."""

    @abc.abstractmethod
    def best(self) -> Best:
        """The best network found so far."""

    @abc.abstractmethod
    def save_controller(self, out: Path) -> None:
        """Write the best network as ``controller.npz`` + ``controller.json``."""
