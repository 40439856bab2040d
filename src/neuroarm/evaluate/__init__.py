"""Batched rollout and metrics."""

from neuroarm.evaluate.metrics import distance_metrics
from neuroarm.evaluate.rollout import Episodes, rollout, rollout_paths

__all__ = ["Episodes", "distance_metrics", "rollout", "rollout_paths"]
