"""Batched rollout of population x targets x steps: one jitted ``lax.scan`` over time.

Batch axes, in order: population P, episode (target) E, time T. Stopped episodes are frozen by
the task's own step. The whole population sees the same targets (common random numbers).
"""

from __future__ import annotations

import dataclasses
from functools import partial

import jax
import jax.numpy as jnp

from neuroarm.controllers.mlp import MLP
from neuroarm.tasks.reach import ReachState, ReachTask, distance


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class Episodes:
    """Per-episode outcome, each (P, E)."""

    final_distance: jax.Array  # metres
    path_length: jax.Array  # metres of tool travel
    steps: jax.Array  # steps taken
    stopped: jax.Array  # ended by the stop signal
    d_start: jax.Array  # metres at reset
    collided: jax.Array  # ended by hitting an obstacle
    held: jax.Array  # steps the safety filter held (ReachTask.safety_margin; 0 without it)


def outputs_to_action(task: ReachTask, y: jax.Array) -> jax.Array:
    """Map sigmoid outputs (action_size, ...) to the task's action (:meth:`ReachTask.action_from_unit`)."""
    return task.action_from_unit(y)


def initial_states(task: ReachTask, targets: jax.Array, pop: int, obstacles: jax.Array | None = None,
                   starts: jax.Array | None = None) -> ReachState:
    """Reset every (population, target) pair: state leaves (F, P, E) or (P, E); ``targets`` (E, 3),
    ``obstacles`` (E, K, 4) spheres x, y, z, radius per episode (m) or ``None``, ``starts`` (E, J)
    start pose of each episode (rad) or ``None`` (the task's start pose)."""
    e = targets.shape[0]
    tgt = jnp.broadcast_to(targets.T[:, None, :], (3, pop, e))
    obs = None
    if obstacles is not None:
        obs = jnp.broadcast_to(jnp.transpose(obstacles.astype(jnp.float32), (1, 2, 0))[:, :, None, :],
                               (obstacles.shape[1], 4, pop, e))
    q0 = None if starts is None else jnp.asarray(starts, jnp.float32).T[:, None, :]
    return task.reset(None, tgt, obs, q0)


def _policy_step(task: ReachTask, mlp: MLP, theta: jax.Array, state: ReachState) -> ReachState:
    action = outputs_to_action(task, mlp.apply(theta, task.observe(state)))
    return task.step(state, action)


def _episodes(state: ReachState) -> Episodes:
    return Episodes(
        final_distance=distance(state), path_length=state.path_length, steps=state.t,
        stopped=state.stopped, d_start=state.d_start, collided=state.collided, held=state.held,
    )


def _pop_size(theta) -> int:
    return jax.tree.leaves(theta)[0].shape[0]


def final_states(task: ReachTask, mlp: MLP, theta: jax.Array, targets: jax.Array, obstacles: jax.Array | None = None,
                 starts: jax.Array | None = None) -> ReachState:
    """The state after ``task.n_steps`` of every network in ``theta`` on every target (leaves (F, P, E)).

    Arguments as :func:`rollout`; traceable (call it inside ``jit``)."""
    state = initial_states(task, targets.astype(jnp.float32), _pop_size(theta), obstacles, starts)
    state, _ = jax.lax.scan(lambda s, _: (_policy_step(task, mlp, theta, s), None), state, None, length=task.n_steps)
    return state


@partial(jax.jit, static_argnums=(0, 1))
def rollout(task: ReachTask, mlp: MLP, theta: jax.Array, targets: jax.Array, obstacles: jax.Array | None = None,
            starts: jax.Array | None = None) -> Episodes:
    """Run every network in ``theta`` on every target (E, 3) for ``task.n_steps``.

    ``mlp`` is any controller with ``apply(theta, x (n_in, P, E)) -> (n_out, P, E)``: an
    :class:`MLP` with ``theta`` (P, n_params), or a compiled NEAT population (a pytree of
    padded arrays with leading axis P). ``obstacles`` (E, K, 4): the spheres of each episode;
    ``starts`` (E, J): each episode's start pose, rad (``None``: the task's start pose).

    Returns:
        :class:`Episodes` with arrays of shape (P, E).
    """
    return _episodes(final_states(task, mlp, theta, targets, obstacles, starts))


@partial(jax.jit, static_argnums=(0, 1))
def rollout_paths(task: ReachTask, mlp: MLP, theta: jax.Array, targets: jax.Array,
                  obstacles: jax.Array | None = None, starts: jax.Array | None = None) -> tuple[Episodes, jax.Array, jax.Array]:
    """Like :func:`rollout`, also returning tool paths (T+1, P, E, 3) and joint paths (T+1, P, E, J), joint last."""
    state = initial_states(task, targets.astype(jnp.float32), _pop_size(theta), obstacles, starts)

    def body(s, _):
        s = _policy_step(task, mlp, theta, s)
        return s, (s.tool, s.q)

    final, (tools, qs) = jax.lax.scan(body, state, None, length=task.n_steps)
    tools = jnp.moveaxis(jnp.concatenate([state.tool[None], tools]), 1, -1)
    qs = jnp.moveaxis(jnp.concatenate([state.q[None], qs]), 1, -1)
    return _episodes(final), tools, qs


def population_evaluator(task: ReachTask, mlp: MLP, targets: jax.Array, popsize: int,
                         min_episodes_per_device: int = 8192, obstacles: jax.Array | None = None,
                         starts: jax.Array | None = None):
    """``theta (P, n) -> Episodes (P, E)`` on fixed targets, split over the host's devices.

    With several devices (on CPU: ``--xla_force_host_platform_device_count``, set by the CLI
    to the core count) the population is padded to a multiple of the device count and each
    device rolls out its share on its own thread; XLA alone keeps a CPU rollout on one core.
    Splitting pays only for large batches: below ``min_episodes_per_device`` episodes per
    device the synchronisation costs more than it saves (measured: a 19 x 50 CMA-ES generation
    runs faster on one device), so small batches stay on one device.
    Usable inside ``jit`` and ``lax.scan``.
    """
    devices = jax.devices()
    targets = jnp.asarray(targets)
    obstacles = None if obstacles is None else jnp.asarray(obstacles, jnp.float32)
    starts = None if starts is None else jnp.asarray(starts, jnp.float32)

    def local(theta: jax.Array) -> Episodes:
        return rollout(task, mlp, theta, targets, obstacles, starts)

    if len(devices) == 1 or popsize * targets.shape[0] < min_episodes_per_device * len(devices):
        return local
    from jax.sharding import Mesh, PartitionSpec

    mesh = Mesh(devices, ("pop",))
    sharded = jax.shard_map(local, mesh=mesh, in_specs=PartitionSpec("pop"), out_specs=PartitionSpec("pop"),
                            check_vma=False)

    def evaluate(theta) -> Episodes:
        pop = _pop_size(theta)
        pad = -pop % len(devices)
        if pad:
            theta = jax.tree.map(lambda a: jnp.concatenate([a, jnp.broadcast_to(a[-1:], (pad,) + a.shape[1:])]), theta)
        out = sharded(theta)
        return jax.tree.map(lambda x: x[:pop], out) if pad else out

    return evaluate


@partial(jax.jit, static_argnums=(0, 1))
def rollout_policy(task: ReachTask, policy, targets: jax.Array,
                   obstacles: jax.Array | None = None) -> tuple[Episodes, jax.Array, jax.Array]:
    """Run a state-feedback controller ``policy(task, state) -> action`` (a hashable callable, e.g.
    the IK or potential-field baselines) on every target (E, 3) through the same task step.

    Returns:
        :class:`Episodes` (1, E), tool paths (T+1, 1, E, 3) and joint paths (T+1, 1, E, J), like
        :func:`rollout_paths` with a population of one.
    """
    state = initial_states(task, targets.astype(jnp.float32), 1, obstacles)

    def body(s, _):
        s = task.step(s, policy(task, s))
        return s, (s.tool, s.q)

    final, (tools, qs) = jax.lax.scan(body, state, None, length=task.n_steps)
    tools = jnp.moveaxis(jnp.concatenate([state.tool[None], tools]), 1, -1)
    qs = jnp.moveaxis(jnp.concatenate([state.q[None], qs]), 1, -1)
    return _episodes(final), tools, qs
