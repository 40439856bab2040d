"""Batched rollout and metrics."""

from neuroarm.evaluate.metrics import distance_metrics, episode_metrics, report_fitness
from neuroarm.evaluate.rollout import Episodes, rollout, rollout_paths, rollout_policy

__all__ = ["Episodes", "distance_metrics", "episode_metrics", "report_fitness", "rollout", "rollout_paths",
           "rollout_policy"]
