"""Batched rollout and metrics."""

from neuroarm.evaluate.metrics import distance_metrics, episode_metrics, report_fitness
from neuroarm.evaluate.rollout import (
           Episodes,
           Trace,
           World,
           policy_trace,
           rollout,
           rollout_paths,
           rollout_policy,
           rollout_trace,
)

__all__ = ["Episodes", "Trace", "World", "distance_metrics", "episode_metrics", "policy_trace", "report_fitness", "rollout", "rollout_paths",
           "rollout_policy", "rollout_trace"]
