"""Replay of controllers in MuJoCo with dynamics (beyond both studies, which are kinematic).

Both studies move the arm kinematically: the commanded pose is reached at once. Here the same
controller drives a MuJoCo model of the arm (:class:`neuroarm.arms.mjcf.Dynamics`: capsule links
with mass, a position servo per joint, gravity) in lockstep with the task:

1. the controller observes the *measured* state (one batched JAX call over the E episodes);
2. the kinematic ``task.step`` turns its action into a commanded pose (clipping, stop, safety
   filter and collision checks are the task's own code);
3. the commanded joint angles go to the servos, MuJoCo simulates ``step_s`` seconds;
4. the next state has the measured pose: the tool from our forward kinematics, the path length
   from the measured tool motion, a collision also where the measured pose touches a sphere.

An episode the task ends (stop, collision, step limit) sends no further commands, nor does a
step that the stop, a collision or the safety filter keeps from moving: the servos keep their
last targets, as a real arm holds its last command. Inactive and locked joints are held at the
start pose by their servos. The final distance is that of the measured pose after
``n_steps * step_s`` seconds.
"""

from __future__ import annotations

import dataclasses
from functools import partial
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from neuroarm.arms.kinematics import tool_position_jf
from neuroarm.arms.mjcf import Dynamics, arm_to_mjcf
from neuroarm.errors import UserError
from neuroarm.evaluate.rollout import (
    initial_states,
    outputs_to_action,
    rollout,
    rollout_policy,
)
from neuroarm.experiments.evaluation import controller_from_run, run_scenarios
from neuroarm.tasks.obstacles import collides_chain
from neuroarm.tasks.reach import ReachState, ReachTask, distance


@partial(jax.jit, static_argnums=(0, 1))
def _net_command(task: ReachTask, controller, params, state: ReachState) -> ReachState:
    """The commanded state of one network step (``params`` with a population axis of 1)."""
    return task.step(state, outputs_to_action(task, controller.apply(params, task.observe(state))))


@partial(jax.jit, static_argnums=(0, 1))
def _policy_command(task: ReachTask, policy, state: ReachState) -> ReachState:
    """The commanded state of one step of a ``policy(task, state) -> action``."""
    return task.step(state, policy(task, state))


@partial(jax.jit, static_argnums=0)
def _measured(task: ReachTask, before: ReachState, cmd: ReachState, q: jax.Array) -> ReachState:
    """``cmd`` (the commanded step from ``before``) with the measured pose ``q`` (J, 1, E) rad: tool
    and path length from the measured motion, and a collision where the measured pose touches."""
    tool = tool_position_jf(task.arm, q)
    hit = collides_chain(task.arm, q, cmd.obstacles, task.link_radius) if task.n_obstacles \
        else jnp.zeros(cmd.done.shape, bool)
    return dataclasses.replace(
        cmd, q=q, tool=tool, path_length=before.path_length + jnp.sqrt(((tool - before.tool) ** 2).sum(axis=0)),
        collided=cmd.collided | hit, done=cmd.done | hit)


def _sent(before: ReachState, cmd: ReachState) -> np.ndarray:
    """(E,) bool: episodes whose step moves the commanded pose (live, and not ended by the stop
    value or a collision, nor held by the safety filter, in this step)."""
    ended = (cmd.stopped & ~before.stopped) | (cmd.collided & ~before.collided) | (cmd.held != before.held)
    return np.asarray(~before.done & ~ended)[0]


def _start(model, q0: np.ndarray) -> list:
    """One MjData per episode at rest at ``q0`` (E, J) rad, the servos holding it."""
    import mujoco

    datas = []
    for q in q0:
        data = mujoco.MjData(model)
        data.qpos[:], data.ctrl[:] = q, q
        mujoco.mj_forward(model, data)
        datas.append(data)
    return datas


def _advance(model, datas: list, ctrl: np.ndarray, sent: np.ndarray, n_sub: int) -> np.ndarray:
    """Send ``ctrl`` (E, J) rad to the episodes marked ``sent`` (E,), simulate ``n_sub`` MuJoCo
    steps in every episode; returns the measured pose (E, J) rad."""
    import mujoco

    q = np.empty_like(ctrl)
    for e, data in enumerate(datas):
        if sent[e]:
            data.ctrl[:] = ctrl[e]
        mujoco.mj_step(model, data, nstep=n_sub)
        q[e] = data.qpos
    return q


def _held_joints(task: ReachTask, state: ReachState) -> np.ndarray:
    """(E, J) bool: joints whose servo holds the start pose (inactive, locked, or not ``free``)."""
    held = ~np.asarray(task.arm.active) | np.isin(np.arange(task.arm.n_joints), task.locked)
    free = getattr(state, "free", None)  # (J, 1, E) per-episode locked joints, where the task has them
    return held[None] if free is None else held[None] | ~np.asarray(free[:, 0].T)


def _check(task: ReachTask, step_s: float, dyn: Dynamics) -> int:
    """MuJoCo steps per control step; rejects what the replay does not model."""
    if getattr(task, "sensor_noise", 0.0) or getattr(task, "actuation_noise", 0.0):
        raise ValueError("replay_mujoco: the task's sensor or actuation noise is not modelled; use a noise-free task")
    n_sub = round(step_s / dyn.timestep)
    if n_sub < 1 or abs(n_sub * dyn.timestep - step_s) > 1e-9:
        raise ValueError(f"step_s must be a positive multiple of the timestep {dyn.timestep} s, got {step_s}")
    return n_sub


def _replay(task: ReachTask, command, targets: np.ndarray, obstacles: np.ndarray | None, step_s: float,
            dyn: Dynamics) -> tuple[ReachState, np.ndarray]:
    """The lockstep loop of the module docstring; returns the final measured state (leaves
    (F, 1, E)) and each episode's largest servo tracking error |ctrl - q| over active joints, rad."""
    import mujoco

    n_sub = _check(task, step_s, dyn)
    model = mujoco.MjModel.from_xml_string(arm_to_mjcf(task.arm, dyn))
    state = initial_states(task, jnp.asarray(targets, jnp.float32), 1,
                           None if obstacles is None else jnp.asarray(obstacles, jnp.float32))
    q0 = np.asarray(state.q[:, 0].T, np.float64)  # (E, J)
    hold = _held_joints(task, state)
    active = np.asarray(task.arm.active_indices)
    datas = _start(model, q0)
    track = np.zeros(q0.shape[0])
    for _ in range(task.n_steps):
        cmd = command(state)
        ctrl = np.where(hold, q0, np.asarray(cmd.q[:, 0].T, np.float64))
        q = _advance(model, datas, ctrl, _sent(state, cmd), n_sub)
        servo = np.stack([d.ctrl for d in datas])
        track = np.maximum(track, np.abs(servo - q)[:, active].max(axis=1))
        state = _measured(task, state, cmd, jnp.asarray(q.T[:, None], jnp.float32))
    return state, track


def _summary(state: ReachState, track: np.ndarray, kinematic) -> dict:
    """Per-episode arrays (E,) and their summaries."""
    d, dk = np.asarray(distance(state))[0], np.asarray(kinematic.final_distance)[0]
    return {
        "final_distance": d, "final_distance_kinematic": dk,
        "collided": np.asarray(state.collided)[0], "collided_kinematic": np.asarray(kinematic.collided)[0],
        "stopped": np.asarray(state.stopped)[0], "path_length": np.asarray(state.path_length)[0],
        "steps": np.asarray(state.t)[0], "steps_kinematic": np.asarray(kinematic.steps)[0],
        "q_final": np.asarray(state.q[:, 0].T),
        "tracking_error": track, "max_tracking_error": float(track.max()),
        "mean_final_distance": float(d.mean()), "median_final_distance": float(np.median(d)),
        "mean_final_distance_kinematic": float(dk.mean()), "median_final_distance_kinematic": float(np.median(dk)),
    }


def replay_mujoco(task: ReachTask, controller, params, targets, obstacles=None, step_s: float = 0.1,
                  dynamics: Dynamics | None = None) -> dict:
    """Replay a controller (``apply(params, x (n_in, 1, E))``, ``params`` with a population axis
    of 1) on E episodes in MuJoCo, and in the kinematic simulator for comparison.

    Args:
        targets: (E, 3) m; obstacles: (E, K, 4) spheres x, y, z, radius (m) or ``None``.
        step_s: simulated seconds per control step (a multiple of ``dynamics.timestep``).
        dynamics: the arm's physics (default :class:`Dynamics` with the task's link radius).

    Returns:
        numpy arrays (E,): ``final_distance`` (m, measured pose), ``final_distance_kinematic``
        (m, :func:`rollout`), ``collided``, ``collided_kinematic``, ``stopped``, ``steps``,
        ``steps_kinematic``, ``path_length`` (m, measured), ``tracking_error`` (rad, the largest
        |servo target - joint angle| of an active joint at the end of a step); ``q_final`` (E, J)
        rad, measured; floats ``max_tracking_error`` and mean/median final distances of both.
    """
    dyn = dynamics or Dynamics(link_radius=task.link_radius)
    state, track = _replay(task, partial(_net_command, task, controller, params), targets, obstacles, step_s, dyn)
    kinematic = rollout(task, controller, params, jnp.asarray(targets, jnp.float32),
                        None if obstacles is None else jnp.asarray(obstacles, jnp.float32))
    return _summary(state, track, kinematic)


def replay_policy(task: ReachTask, policy, targets, obstacles=None, step_s: float = 0.1,
                  dynamics: Dynamics | None = None) -> dict:
    """:func:`replay_mujoco` for a state-feedback ``policy(task, state) -> action`` (a hashable
    callable such as :class:`neuroarm.baselines.controllers.IKController`), compared with
    :func:`rollout_policy`."""
    dyn = dynamics or Dynamics(link_radius=task.link_radius)
    state, track = _replay(task, partial(_policy_command, task, policy), targets, obstacles, step_s, dyn)
    kinematic = rollout_policy(task, policy, jnp.asarray(targets, jnp.float32),
                               None if obstacles is None else jnp.asarray(obstacles, jnp.float32))[0]
    return _summary(state, track, kinematic)


def replay_run(run_dir: str | Path, targets=None, obstacles=None, step_s: float = 0.1,
               dynamics: Dynamics | None = None) -> dict:
    """:func:`replay_mujoco` of a saved run's controller; ``targets`` ``None``: the run's
    protocol test set and its obstacles (:func:`neuroarm.experiments.evaluation.run_scenarios`)."""
    meta, task, controller, params = controller_from_run(run_dir)
    if task.scene_slots:  # replay_mujoco builds the arm among spheres only
        raise UserError(f"{run_dir}: a scene run (protocol {meta['protocol']!r}); the MuJoCo replay models "
                        "spheres only, not a scene's primitives, floor or self-collision")
    if targets is None:
        targets, obstacles, _ = run_scenarios(meta, task, None)
    return replay_mujoco(task, controller, params, targets, obstacles, step_s, dynamics)
