"""Sensor and actuation noise of the reach task (beyond both studies, ``beyond-noise``).

The sensors read the state with Gaussian noise on the target, the obstacle centres and the joint
angles (:func:`sense`); the controller acts on that reading and the world steps on the true state,
with Gaussian noise added to every executed joint step (:func:`actuation`). Noise is drawn per
episode and shared along the population axis (common random numbers, STYLE principle 3).
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp

from neuroarm.arms.kinematics import tool_position_jf
from neuroarm.tasks.changing import moved
from neuroarm.tasks.params import TaskParams


def episode_noise(key: jax.Array, like: jax.Array, n_batch: int) -> jax.Array:
    """Standard normal noise shaped like ``like`` (features..., batch...) with ``n_batch`` trailing
    batch axes: drawn per episode (the last batch axis) and shared along the other batch axes,
    so every network of a population sees the same noise (common random numbers)."""
    feat = like.shape[:like.ndim - n_batch]
    shape = feat + (1,) * max(n_batch - 1, 0) + like.shape[like.ndim - 1:] if n_batch else feat
    return jnp.broadcast_to(jax.random.normal(key, shape, like.dtype), like.shape)


def sense(task, params: TaskParams, state, key: jax.Array):
    """What the sensors read: ``state`` with noise of std ``sensor_noise`` (m) on the target and
    obstacle centres and ``sensor_noise / arm.reach()`` (rad: the same tool error at full reach) on
    the joints, the tool recomputed from the read joints. Unchanged without sensor noise."""
    if not task.sensor_noise:
        return state
    kt, ko, kq = jax.random.split(key, 3)
    noise = lambda k, x: params.sensor_noise * episode_noise(k, x, state.done.ndim)  # noqa: E731
    q = state.q + noise(kq, state.q) / task.arm.reach() * state.free
    obstacles = moved(state.obstacles, noise(ko, state.obstacles[:, :3]))
    return dataclasses.replace(state, q=q, tool=tool_position_jf(task.arm, q),
                               target=state.target + noise(kt, state.target), obstacles=obstacles)


def actuation(task, params: TaskParams, delta: jax.Array, key: jax.Array | None, n_batch: int) -> jax.Array:
    """Active-joint deltas (n_active, ...) as executed: plus Gaussian noise of std ``actuation_noise``
    rad when the task has it (then ``key`` is required)."""
    if not task.actuation_noise:
        return delta
    if key is None:
        raise ValueError("this task has actuation noise; pass a key to step")
    return delta + params.actuation_noise * episode_noise(key, delta, n_batch)
