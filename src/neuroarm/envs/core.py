"""What the single and the vector environments share: the task, the spaces, the jitted step.

Every function here calls :class:`neuroarm.tasks.ReachTask`'s own ``reset``/``step``/``observe``;
nothing below computes kinematics. Batches follow the task's feature-first layout: a target
is (3, ...) and an action (n_active, ...), with zero (one env) or one (N envs) batch axes.
"""

from __future__ import annotations

import dataclasses
from functools import partial
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
from gymnasium import spaces

from neuroarm.arms import Arm, get_arm
from neuroarm.arms.urdf import import_urdf
from neuroarm.experiments.protocols import ARM_TARGET_FAMILIES, Protocol, arm_pose_targets, get_protocol
from neuroarm.tasks import ReachState, ReachTask, distance
from neuroarm.tasks.inputs import observation_bounds

# The task's own step limit is set out of reach: episodes end by the reach tolerance
# (terminated) or by gymnasium's TimeLimit / the vector env's step counter (truncated).
NO_STEP_LIMIT = 2**31 - 1
DEFAULT_TOLERANCE = 0.01  # metres: an episode terminates when the tool is within 1 cm of the target


def resolve_arm(arm: str | Path | Arm | None) -> Arm | None:
    """``arm`` as an :class:`Arm`: a preset name, a DH arm file (.yaml/.yml/.toml, docs/arms.md), a
    URDF file (.urdf, imported as ``neuroarm arms --import`` does) or an Arm; ``None`` stays ``None``
    (the protocol's arm). A bad name or file is a ValueError naming it."""
    if arm is None or isinstance(arm, Arm):
        return arm
    if Path(arm).suffix.lower() == ".urdf":
        return import_urdf(arm).arm
    return get_arm(str(arm))


def check_scene(scene) -> None:
    """Only ``scene=None`` for now: no scene files exist yet (issue 17); obstacles come from the protocol."""
    if scene is not None:
        raise ValueError(f"scene={scene!r}: scene files are not supported yet; pass scene=None (obstacles, if "
                         "any, come from the protocol, e.g. neuroarm/ReachObstacles-v0 with report-obstacles)")


def env_protocol(protocol: str, arm: Arm | None = None) -> Protocol:
    """The protocol as a run on ``arm`` uses it (``neuroarm evolve --arm``: an arm with another number
    of joints than the protocol's starts at its own start pose)."""
    proto = get_protocol(protocol)
    if arm is not None and arm.n_joints != get_arm(proto.arm).n_joints and proto.start is not None:
        proto = dataclasses.replace(proto, start=arm.start_pose)
    return proto


def env_task(protocol: str, inputs: tuple[str, ...] | None = None, obstacles: bool = False,
             arm: Arm | None = None) -> ReachTask:
    """The protocol's task (arm, start pose, 5 deg per step) without its step limit; ``inputs`` replaces
    the observation blocks, ``arm`` the protocol's arm. One rule decides which protocols an environment
    takes (ValueError, one line, otherwise): the environments step joint deltas (``delta`` mode) without
    noise, and a protocol places a sphere per episode exactly when the environment is the obstacle one
    (``obstacles``)."""
    task = env_protocol(protocol, arm).make_task(arm)
    if task.mode != "delta":
        raise ValueError(f"protocol {protocol!r} has {task.mode!r} actions; the environments step joint deltas: "
                         "choose a multi-step protocol (neuroarm protocols)")
    if task.sensor_noise or task.actuation_noise:
        raise ValueError(f"protocol {protocol!r} trains with sensor or actuation noise; the environments are "
                         "noise-free: choose its noise-free twin (beyond-noise-free)")
    if bool(task.n_obstacles) != obstacles or task.n_obstacles > 1:
        raise ValueError(f"protocol {protocol!r} has {task.n_obstacles} obstacle(s) per episode; "
                         + ("neuroarm/ReachObstacles-v0 takes a protocol with one sphere (report-obstacles)" if obstacles
                            else "use neuroarm/ReachObstacles-v0 for a protocol with one sphere"))
    return dataclasses.replace(task, n_steps=NO_STEP_LIMIT, inputs=task.inputs if inputs is None else inputs)


def sample_targets(protocol: str, rng: np.random.Generator, n: int, task: ReachTask | None = None) -> np.ndarray:
    """``n`` targets (n, 3) metres from the protocol's family (thesis: uniform on the floor sector);
    on another arm than the protocol's (``task.arm``), from poses of that arm within +-60 deg of its
    start on every active joint (family ``arm-poses``, as ``neuroarm targets --arm``), within its reach."""
    proto = get_protocol(protocol)
    if task is None or task.arm == get_arm(proto.arm) or proto.targets in ARM_TARGET_FAMILIES:
        return proto.draw_targets(rng, n, None if task is None else task.arm)
    return arm_pose_targets(rng, n, task.arm, task.start_pose)


def check_tolerance(tolerance: float) -> float:
    if not tolerance > 0:
        raise ValueError(f"tolerance must be > 0 metres, got {tolerance}")
    return float(tolerance)


def check_target(target, n: int | None = None) -> np.ndarray:
    """A finite target (3,) metres, or ``n`` of them (n, 3) when ``n`` is given."""
    shape = (3,) if n is None else (n, 3)
    arr = np.asarray(target, dtype=np.float64)
    if arr.shape != shape or not np.isfinite(arr).all():
        raise ValueError(f"options target(s) must be finite metres of shape {shape}, got {arr.shape}")
    return arr


def position_box(task: ReachTask) -> spaces.Box:
    """Positions within the arm's reach of the base on each axis, metres."""
    r = task.arm.reach()
    return spaces.Box(-r, r, (3,), np.float32)


def observation_box(task: ReachTask) -> spaces.Box:
    """Bounds of ``task.observe`` block by block (:func:`neuroarm.tasks.inputs.observation_bounds`):
    joints (rad, within the limits), target (m, within reach), relative (m, within 2 x reach)."""
    return spaces.Box(*observation_bounds(task), dtype=np.float32)


def action_box(task: ReachTask) -> spaces.Box:
    """One value per active joint in [-1, 1]; times ``task.max_delta`` it is the joint change in radians."""
    return spaces.Box(-1.0, 1.0, (task.arm.n_active,), np.float32)


@partial(jax.jit, static_argnums=0)
def reset(task: ReachTask, target: jax.Array, obstacles: jax.Array | None = None) -> tuple[ReachState, jax.Array, jax.Array]:
    """Episodes at the start pose for ``target`` (3, ...) and ``obstacles`` (K, 4, ...) when the task
    has them; returns (state, observation (F, ...), distance (...))."""
    state = task.reset(None, target, obstacles)
    return state, task.observe(state), distance(state)


def _apply(task: ReachTask, state: ReachState, action: jax.Array) -> ReachState:
    # [-1, 1] -> [-max_delta, max_delta] rad; the stop value is held at 0, below the task's
    # threshold: a stop that ends the episode would, under a reward of minus the distance at every
    # step, pay an agent for stopping at once.
    delta = jnp.clip(action, -1.0, 1.0) * task.max_delta
    return task.step(state, jnp.concatenate([delta, jnp.zeros_like(delta[:1])]))


@partial(jax.jit, static_argnums=0)
def step(task: ReachTask, state: ReachState, action: jax.Array) -> tuple[ReachState, jax.Array, jax.Array]:
    """One step of ``action`` (n_active, ...) in [-1, 1]; returns (state, observation, distance in metres)."""
    state = _apply(task, state, action)
    return state, task.observe(state), distance(state)


@partial(jax.jit, static_argnums=0)
def step_autoreset(task: ReachTask, state: ReachState, action: jax.Array, reset_mask: jax.Array,
                   target: jax.Array) -> tuple[ReachState, jax.Array, jax.Array]:
    """Batched step (batch axis last) where episodes in ``reset_mask`` (N,) restart at ``target`` (3, N) instead."""
    stepped = _apply(task, state, action)
    fresh = task.reset(None, target)
    state = jax.tree.map(lambda s, f: jnp.where(reset_mask, f, s), stepped, fresh)
    return state, task.observe(state), distance(state)
