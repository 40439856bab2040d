"""Controllers: fixed-topology MLP (analytical baselines and NEAT phenotypes come later)."""

from neuroarm.controllers.mlp import MLP

__all__ = ["MLP"]
