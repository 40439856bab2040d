"""Optimizers behind one ask/tell interface."""

from neuroarm.optimizers.base import Optimizer
from neuroarm.optimizers.cma_es import CMAES, CMAParams, CMAState
from neuroarm.optimizers.registry import OPTIMIZERS, get_optimizer

__all__ = ["CMAES", "CMAParams", "CMAState", "OPTIMIZERS", "Optimizer", "get_optimizer"]
