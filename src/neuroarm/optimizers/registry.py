"""One registry of optimizers, keyed by each class's ``name`` (STYLE principle 6)."""

from __future__ import annotations

from neuroarm.errors import UserError
from neuroarm.optimizers.base import Optimizer
from neuroarm.optimizers.cma_es import CMAES

OPTIMIZERS: dict[str, type[Optimizer]] = {cls.name: cls for cls in (CMAES,)}


def get_optimizer(name: str) -> type[Optimizer]:
    if name not in OPTIMIZERS:
        raise UserError(f"unknown algorithm {name!r}; available: {', '.join(sorted(OPTIMIZERS))}")
    return OPTIMIZERS[name]
