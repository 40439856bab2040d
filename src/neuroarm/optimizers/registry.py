"""One registry of optimizers, keyed by each class's ``name`` (STYLE principle 6).

Native optimizers are listed here; evosax strategies are added on first use through the generic
adapter (importing evosax costs ~1.7 s, so a CMA-ES run does not pay it).
"""

from __future__ import annotations

from neuroarm.errors import UserError
from neuroarm.optimizers.base import Optimizer
from neuroarm.optimizers.cma_es import CMAES

NATIVE: dict[str, type[Optimizer]] = {cls.name: cls for cls in (CMAES,)}


def all_optimizers() -> dict[str, type[Optimizer]]:
    from neuroarm.optimizers.evosax_adapter import evosax_optimizers

    return {**evosax_optimizers(), **NATIVE}


def get_optimizer(name: str) -> type[Optimizer]:
    if name in NATIVE:
        return NATIVE[name]
    found = all_optimizers()
    if name not in found:
        raise UserError(f"unknown algorithm {name!r}; available: neat, {', '.join(sorted(found))} (neuroarm algos)")
    return found[name]
