"""Changing worlds inside the task step (beyond both studies; docs/protocols.md "Beyond the studies").

A moving target is a path with one position per step (``ReachState.target_path``, (3, M, ...)):
the target moves during each step, so a controller reading it lags by one step. Moving spheres
carry a displacement per step (``ReachState.obstacle_vel``, (K, 3, ...)). The generators that
draw such worlds are in :mod:`neuroarm.tasks.worlds`; this module only advances them.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp


def moved(obstacles: jax.Array, vel: jax.Array) -> jax.Array:
    """Spheres (K, 4, ...) one step on: centres + ``vel`` (K, 3, ...), radii kept (a concatenation:
    XLA on CPU runs it far faster than a scatter-add)."""
    return jnp.concatenate([obstacles[:, :3] + vel, obstacles[:, 3:]], axis=1)


def path_at(path: jax.Array, t: jax.Array, default: jax.Array) -> jax.Array:
    """The target (3, ...) at step ``t`` (...) of ``path`` (3, M, ...), held at its last point past
    M-1 and at its first before 0; ``default`` when the path is empty (a fixed target)."""
    if path.shape[1] == 0:
        return default
    idx = jnp.clip(t, 0, path.shape[1] - 1)
    return jnp.take_along_axis(path, jnp.broadcast_to(idx, (3,) + idx.shape)[:, None], axis=1)[:, 0]


def spheres_after(task, obstacles: jax.Array, vel: jax.Array) -> jax.Array:
    """Where the spheres are after this step: moved along ``vel`` among moving spheres, else as they are."""
    return moved(obstacles, vel) if task.moving_obstacles else obstacles
