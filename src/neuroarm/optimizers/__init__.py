"""Optimizers behind one ask/tell interface."""

from neuroarm.optimizers.base import Optimizer
from neuroarm.optimizers.cma_es import CMAES, CMAParams, CMAState
from neuroarm.optimizers.registry import NATIVE, all_optimizers, get_optimizer

__all__ = ["CMAES", "CMAParams", "CMAState", "NATIVE", "Optimizer", "all_optimizers", "get_optimizer"]
