"""Optimizers: ask/tell over weight vectors, and NEAT over genomes, in one registry.

The names load on first use, so :mod:`neuroarm.optimizers.catalog` (what ``neuroarm algos``
lists) imports without JAX.
"""

_LAZY = {"RANGES": "base", "Algorithm": "base", "Optimizer": "base", "CMAES": "cma_es", "CMAParams": "cma_es",
         "CMAState": "cma_es", "NEAT": "neat", "NeatParams": "neat", "NATIVE": "registry",
         "all_optimizers": "registry", "get_optimizer": "registry"}

__all__ = sorted(_LAZY)


def __getattr__(name: str):
    if name in _LAZY:
        from neuroarm.optimizers import base, cma_es, neat, registry

        return getattr({"base": base, "cma_es": cma_es, "neat": neat, "registry": registry}[_LAZY[name]], name)
    raise AttributeError(f"module 'neuroarm.optimizers' has no attribute {name!r}")
