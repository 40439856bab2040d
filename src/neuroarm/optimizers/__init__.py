"""Optimizers: ask/tell over weight vectors, and NEAT over genomes, in one registry."""

from neuroarm.optimizers.base import RANGES, Algorithm, Optimizer
from neuroarm.optimizers.cma_es import CMAES, CMAParams, CMAState
from neuroarm.optimizers.neat import NEAT, NeatParams
from neuroarm.optimizers.registry import NATIVE, all_optimizers, get_optimizer

__all__ = ["CMAES", "NATIVE", "NEAT", "RANGES", "Algorithm", "CMAParams", "CMAState", "NeatParams", "Optimizer",
           "all_optimizers", "get_optimizer"]
