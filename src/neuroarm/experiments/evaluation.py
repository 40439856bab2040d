"""Re-evaluate an exported controller on a target set (``neuroarm evaluate``)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import jax.numpy as jnp
import numpy as np

from neuroarm.controllers import MLP
from neuroarm.controllers.neat_net import NeatNet
from neuroarm.errors import UserError
from neuroarm.evaluate import episode_metrics, rollout_paths, rollout_trace
from neuroarm.evaluate.clearance import trace_clearances
from neuroarm.experiments.controller_io import arm_from_meta, load_controller, task_from_meta
from neuroarm.experiments.protocols import TEST_SEED, get_protocol
from neuroarm.experiments.scene_setup import file_split, run_split
from neuroarm.experiments.setup import load_scenarios
from neuroarm.tasks import ReachTask
from neuroarm.tasks import scene as scene_core
from neuroarm.tasks.inputs import BLOCKS


def controller_from_run(run_dir: str | Path, locked: tuple[int, ...] = ()):
    """Rebuild task and controller from ``controller.json``; returns (meta, task, controller,
    params) with ``params`` batched over a population axis of 1 (MLP weights or a compiled NEAT net).
    ``locked``: 1-based joints disabled at test time (they keep the start pose; thesis §5.4)."""
    meta, theta = load_controller(run_dir)
    arm = arm_from_meta(meta["arm"])
    bad = [j for j in locked if not 1 <= j <= arm.n_joints]
    if bad:
        raise UserError(f"--disable-joint {bad[0]}: arm {arm.name!r} has joints 1..{arm.n_joints}")
    task = dataclasses.replace(task_from_meta(meta, arm), locked=tuple(j - 1 for j in locked))
    if meta.get("kind") == "neat":
        n = meta["network"]
        return meta, task, NeatNet(n["n_in"], n["n_out"], n["max_nodes"], tuple(n["activations"])), \
            {k: jnp.asarray(v) for k, v in theta.items()}
    sizes = meta["network"]["sizes"]
    mlp = MLP(sizes[0], tuple(sizes[1:-1]), sizes[-1])
    if theta.shape != (mlp.n_params,):
        raise UserError(f"{run_dir}: controller.npz has {theta.shape} parameters, network needs {mlp.n_params}")
    return meta, task, mlp, jnp.asarray(theta)[None]


def run_scenarios(meta: dict, task: ReachTask, targets: str | Path | None, run_dir: str | Path | None = None):
    """Targets (E, 3), obstacles (E, K, 4) or None and the :class:`World` (or None): a file's
    targets and obstacles, else the protocol's test set; a changing-world protocol's spheres and
    world are drawn for the targets as its test set's are. A scene run's (``task.scene_slots``):
    a scenario file's, else the test scenarios kept in ``run_dir``
    (:mod:`neuroarm.experiments.scene_setup`)."""
    if task.scene_slots:
        if targets is None and run_dir is None:
            raise UserError(f"protocol {meta['protocol']!r}: a scene run's test set is in its run directory")
        split = run_split(run_dir, "test", task.scene_slots) if targets is None else \
            file_split(targets, task.arm, None)  # the file's own slots (evaluated() resizes the task)
        return split.targets, None, split.world
    protocol = get_protocol(meta["protocol"])
    if targets is None:
        points, obstacles = protocol.test_targets(task.arm), None
    else:
        points, obstacles = load_scenarios(targets, task.arm, task.start_pose)
    world_obstacles, world = protocol.world_for(points, TEST_SEED + 2, task.arm, task.start_pose)
    if obstacles is None:
        obstacles = world_obstacles
    if obstacles is None and protocol.n_obstacles:
        obstacles = protocol.obstacles_for(points, task.arm, task.start_pose)
    return points, obstacles, world


def with_obstacles(task: ReachTask, obstacles: np.ndarray | None, source: str) -> ReachTask:
    """``task`` resized to the K spheres of ``obstacles`` (E, K, 4): a controller without obstacle
    inputs can be tested among any number of them; one that senses them needs its own K."""
    if obstacles is None or task.n_obstacles == obstacles.shape[1]:
        return task
    if any(BLOCKS[k].needs_obstacles for k in task.inputs):
        raise UserError(f"{source}: {obstacles.shape[1]} obstacles per target; the controller senses {task.n_obstacles}")
    return dataclasses.replace(task, n_obstacles=obstacles.shape[1])


def evaluated(run_dir: str | Path, targets: str | Path | None = None, locked: tuple[int, ...] = ()):
    """``(meta, task, points, episodes, metrics)`` of a run's controller on ``targets`` (default: its
    protocol's test set), traced: ``metrics`` are :func:`~neuroarm.evaluate.episode_metrics` with the
    smallest clearance over every pose (:func:`~neuroarm.evaluate.clearance.trace_clearances`)."""
    meta, task, controller, params = controller_from_run(run_dir, locked)
    points, obstacles, world = run_scenarios(meta, task, targets, run_dir)
    task = with_obstacles(task, obstacles, str(targets))
    if world is not None and world.scene is not None:  # a scenario file of another scene: its own primitive slots
        task = dataclasses.replace(task, scene_slots=scene_core.slots_of(world.scene))
    protocol = get_protocol(meta["protocol"])
    starts = protocol.starts_for(points, TEST_SEED + 1, task.arm)  # the run's own test starts
    ep, trace = rollout_trace(task, controller, params, jnp.asarray(points, jnp.float32), obstacles, starts, world,
                              protocol.noise_key("test"))
    return meta, task, points, ep, episode_metrics(ep, clearance=trace_clearances(task, trace, world))


def evaluate_run(run_dir: str | Path, targets: str | Path | None = None, locked: tuple[int, ...] = ()) -> dict:
    """Test metrics of a run's controller (default targets: its protocol's test set). A scenario
    file's obstacles are used even for a controller trained without them (it has no sensors)."""
    return evaluated(run_dir, targets, locked)[-1]


def paths_for(run_dir: str | Path, points: np.ndarray, obstacles: np.ndarray | None = None, world=None):
    """Episodes, tool paths (T+1, E, 3) and joint paths (T+1, E, J) of the run's controller
    (obstacles (E, K, 4): default, the protocol's rule for these targets; ``world``: a changing
    world's episodes, :class:`~neuroarm.evaluate.World`)."""
    meta, task, controller, params = controller_from_run(run_dir)
    if task.scene_slots and world is None:
        raise UserError(f"{run_dir}: a scene run's episodes need their scenarios (neuroarm evaluate --targets FILE)")
    protocol = get_protocol(meta["protocol"])
    if world is None and protocol.world:  # a changing world drawn for these targets
        world_obstacles, world = protocol.world_for(points, TEST_SEED + 2, task.arm, task.start_pose)
        obstacles = world_obstacles if obstacles is None else obstacles
    if obstacles is None and task.n_obstacles:
        obstacles = protocol.obstacles_for(points, task.arm, task.start_pose)
    task = with_obstacles(task, obstacles, str(run_dir))
    starts = protocol.starts_for(points, TEST_SEED + 1, task.arm)
    ep, tools, qs = rollout_paths(task, controller, params, jnp.asarray(points, jnp.float32), obstacles, starts, world,
                                  protocol.noise_key("test"))
    return task, ep, np.asarray(tools[:, 0]), np.asarray(qs[:, 0])
