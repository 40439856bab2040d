"""One registry of optimizers, keyed by each class's ``name`` (STYLE principle 6).

Native optimizers are listed here, NEAT among them (family ``genome``: see
:mod:`neuroarm.optimizers.base`); evosax strategies are added on first use through the generic
adapter (importing evosax costs ~1.7 s, so a CMA-ES run does not pay it).
"""

from __future__ import annotations

from neuroarm.errors import UserError
from neuroarm.optimizers.base import Algorithm
from neuroarm.optimizers.cma_es import CMAES
from neuroarm.optimizers.evosax_adapter import evosax_optimizers
from neuroarm.optimizers.neat import NEAT

NATIVE: dict[str, type[Algorithm]] = {cls.name: cls for cls in (CMAES, NEAT)}


def all_optimizers() -> dict[str, type[Algorithm]]:
    return {**evosax_optimizers(), **NATIVE}


def get_optimizer(name: str) -> type[Algorithm]:
    if name in NATIVE:
        return NATIVE[name]
    found = all_optimizers()
    if name not in found:
        raise UserError(f"unknown algorithm {name!r}; available: {', '.join(sorted(found))} (neuroarm algos)")
    return found[name]
