"""Batched episodes of the Gymnasium reach task for a NumPy policy, and their test metrics.

Both the batched training env for Stable-Baselines3 and the evaluation step the environments'
own jitted task functions (:mod:`neuroarm.envs.core`), and the evaluation ends in
:func:`neuroarm.evaluate.episode_metrics`, the function behind ``neuroarm evaluate`` and the
summaries of ``neuroarm evolve``: an RL policy and an evolved network get the same figures from
the same test targets.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from functools import partial

import jax
import jax.numpy as jnp
import numpy as np

from neuroarm.envs import core
from neuroarm.errors import UserError
from neuroarm.evaluate import Episodes, episode_metrics
from neuroarm.evaluate.rollout import episodes_from_state
from neuroarm.experiments.protocols import Protocol, get_protocol
from neuroarm.tasks import ReachState, ReachTask, distance

GOAL_INPUTS = ("joints",)  # neuroarm/ReachGoal-v0: the goals travel in their own entries


def rl_protocol(name: str) -> Protocol:
    """A protocol the environments can step: multi-step (joint deltas), without obstacles."""
    protocol = get_protocol(name)
    if protocol.mode != "delta" or protocol.n_obstacles:
        raise UserError(f"--protocol {name}: rl-baseline trains on neuroarm/Reach-v0, which needs a multi-step "
                        f"protocol without obstacles (e.g. thesis-multistep)")
    return protocol


def env_task(protocol: str, goal: bool) -> ReachTask:
    """The task of ``neuroarm/Reach-v0`` (``goal=False``) or ``neuroarm/ReachGoal-v0`` (``goal=True``)."""
    return core.env_task(protocol, GOAL_INPUTS if goal else None)


def observation(state: ReachState, obs: jax.Array, goal: bool):
    """The envs' observation of a batch, (N, F) float32, or for ``goal`` the dict of
    ``observation`` (N, F), ``achieved_goal`` (N, 3) = tool and ``desired_goal`` (N, 3) = target, metres."""
    if not goal:
        return np.asarray(obs.T, np.float32)
    return {"observation": np.asarray(obs.T, np.float32), "achieved_goal": np.asarray(state.tool.T, np.float32),
            "desired_goal": np.asarray(state.target.T, np.float32)}


@partial(jax.jit, static_argnums=0)
def restart_where(task: ReachTask, state: ReachState, mask: jax.Array, targets: jax.Array):
    """Episodes in ``mask`` (N,) start over at ``targets`` (3, N); returns (state, observation, distance)."""
    fresh = task.reset(None, targets)
    state = jax.tree.map(lambda f, s: jnp.where(mask, f, s), fresh, state)
    return state, task.observe(state), distance(state)


def policy_episodes(act: Callable, protocol: str, targets: np.ndarray, goal: bool = False) -> Episodes:
    """Run ``act(observation (N, F) or dict) -> actions (N, n_active) in [-1, 1]`` from the start
    pose on every target (N, 3) metres for the protocol's ``n_steps``; :class:`Episodes` (1, N).

    No stop: the episode's outcome is the distance after the last step, as in the evolution's
    rollout when the stop unit does not fire.
    """
    task = env_task(protocol, goal)
    state, obs, _ = core.reset(task, jnp.asarray(np.asarray(targets, np.float32).T))
    n = get_protocol(protocol).n_steps
    track = 0.0  # the envs have no step limit, so the task's own second-half sum stays empty: add it here
    for k in range(1, n + 1):
        actions = np.asarray(act(observation(state, obs, goal)), np.float32)
        state, obs, _ = core.step(task, state, jnp.asarray(actions.T))
        track = track + (distance(state) if k > n // 2 else 0.0)
    state = dataclasses.replace(state, track_sum=jnp.asarray(track, jnp.float32), track_n=jnp.full_like(state.t, n - n // 2))
    return jax.tree.map(lambda x: x[None], episodes_from_state(state))


def evaluate_policy(act: Callable, protocol: str, goal: bool = False) -> dict[str, dict]:
    """:func:`~neuroarm.evaluate.episode_metrics` of ``act`` on the protocol's training and test targets."""
    p = get_protocol(protocol)
    return {name: episode_metrics(policy_episodes(act, protocol, targets, goal))
            for name, targets in (("train", p.train_targets()), ("test", p.test_targets()))}
