"""The smallest clearance over a traced rollout: how close the arm came to what it can hit.

For every pose a :class:`~neuroarm.evaluate.rollout.Trace` recorded (steps 0..T of every
episode), the signed distance between the links and each kind of thing to collide with
(:data:`neuroarm.tasks.scene.KIND_CODES`: ``obstacle``, ``floor``, ``self``), metres, negative
where they overlap: the spheres as the collision check sees them (:mod:`neuroarm.tasks.obstacles`)
in a spheres-only task, every kind of :func:`neuroarm.tasks.scene.clearances` in a task with a
scene. A task with nothing to hit has no clearance (an empty dict, ``min_clearance_m`` null).
"""

from __future__ import annotations

from functools import partial

import jax
import jax.numpy as jnp

from neuroarm.tasks import scene as scene_core
from neuroarm.tasks.obstacles import clearance_chain


@partial(jax.jit, static_argnums=0)
def _per_kind(task, qs: jax.Array, obstacles: jax.Array, scene: dict) -> dict[str, jax.Array]:
    q = jnp.moveaxis(qs, -1, 0)  # (J, T+1, P, E)
    spheres = jnp.moveaxis(obstacles, (-2, -1), (0, 1))  # (K, 4, T+1, P, E)
    p = task.params
    if scene_core.active(task):
        gaps = scene_core.clearances(task, p, q, spheres, scene)
    else:
        gaps = {"obstacle": clearance_chain(task.arm, q, spheres, p.link_radius)}
    return {k: jnp.min(v) for k, v in gaps.items()}


def trace_clearances(task, trace, world=None) -> dict[str, float]:
    """Kind -> the smallest clearance (m) over every pose of ``trace`` (a rollout of ``task`` with
    the episodes' ``world``, :class:`~neuroarm.evaluate.rollout.World`, whose ``scene`` the task's
    ``scene_slots`` need); {} for a task with nothing to hit."""
    if not (task.n_obstacles or scene_core.active(task)):
        return {}
    scene = {}
    if task.scene_slots:
        # slot-first (K, feature..., P, E) with the trace's step axis before the batch: (..., 1, P, E)
        scene = jax.tree.map(lambda a: jnp.expand_dims(a, -3), world.reset_args(trace.qs.shape[1])["scene"])
    out = _per_kind(task, trace.qs, trace.obstacles, scene)
    return {k: float(v) for k, v in out.items()}
