"""What a run minimises: ``cost(theta (P, n)) -> (P,)``, plus per-generation extras of the best.

``distance`` (the thesis's movement tasks): mean final tool-target distance over the training
targets, metres. ``report`` (report eq. 3.1): minus the mean of 0.6 TargetDistanceRatio +
0.4 PathLengthRatio, 0 for an episode that hit an obstacle. ``report-improved``: mean final
distance + 0.3 x the path beyond the straight line + 1 m per collision (metres; the report's
PathLengthRatio is 1 for any path shorter than the straight line, so it rewards barely moving).
``scene`` (scene-reach-ik): what a scene's success counts: mean final distance + 0.1 m per episode
that ends farther than 1 cm + 0.03 x the path beyond the straight line + 1 m per collision (the
improved cost's 0.3 per metre of detour made the network trade reached targets for shorter paths:
on the Panda in table-boxes its test success fell from 94.3 % with the output zero to 87.2 %). ``imitation`` (thesis §3.2.4): mean squared error, rad², between the network's
joint angles and the IK expert's on the training targets; each generation's best is also scored
on the single-step task itself (``task_cost``, m) and on held-out expert demonstrations
(``imitation_test``, rad²), the two curves of thesis Fig. 5.6.
"""

from __future__ import annotations

from collections.abc import Callable

import jax
import jax.numpy as jnp
import numpy as np

from neuroarm.baselines import expert_demonstrations
from neuroarm.evaluate.metrics import report_fitness
from neuroarm.evaluate.rollout import population_evaluator
from neuroarm.tasks import ReachTask

N_HELD_OUT_DEMOS = 200  # test targets whose expert angles measure imitation generalisation
PATH_WEIGHT = 0.3  # report-improved: metres of cost per metre of path beyond the straight line
SCENE_PATH_WEIGHT, SCENE_MISS_COST, SCENE_SUCCESS_M = 0.03, 0.1, 0.01  # scene: per metre of detour, per miss; success


def expert_angles(task: ReachTask, targets: np.ndarray) -> np.ndarray:
    """IK expert joint angles (E, n_active) for ``targets`` (E, 3): approach from above (thesis §3.2.4)."""
    demo = expert_demonstrations(task.arm, targets, task.start_pose)
    return demo["q"][:, list(task.arm.active_indices)]


def _imitation_cost(task: ReachTask, mlp, targets: np.ndarray) -> Callable[[jax.Array], jax.Array]:
    obs = task.observe(task.reset(None, jnp.asarray(targets.T, jnp.float32)))  # (n_in, E)
    expert = jnp.asarray(expert_angles(task, targets).T, jnp.float32)[:, None, :]  # (J, 1, E)

    def cost(theta: jax.Array) -> jax.Array:
        x = jnp.broadcast_to(obs[:, None, :], (obs.shape[0], theta.shape[0], obs.shape[1]))
        q = task.action_from_unit(mlp.apply(theta, x))  # (J, P, E) rad
        return ((q - expert) ** 2).mean(axis=(0, 2))

    return cost


def episode_cost(objective: str, ep) -> jax.Array:
    """Cost (P,) of each network from its episodes (P, E): lower is better."""
    if objective == "distance":
        return ep.final_distance.mean(axis=1)
    if objective == "report":
        return -report_fitness(ep.d_start, ep.final_distance, ep.path_length, ep.collided).mean(axis=1)
    if objective == "tracking":  # metres: mean distance over the second half, + 1 m per hit
        return (ep.tracking_error + ep.collided.astype(ep.final_distance.dtype)).mean(axis=1)
    if objective == "report-improved":  # metres: distance, + path beyond the straight line, + 1 m per hit
        excess = jnp.maximum(ep.path_length - ep.d_start, 0.0)
        return (ep.final_distance + PATH_WEIGHT * excess + ep.collided.astype(ep.final_distance.dtype)).mean(axis=1)
    if objective == "scene":  # metres: distance, + a miss, + a little for the detour, + 1 m per hit
        excess = jnp.maximum(ep.path_length - ep.d_start, 0.0)
        miss = (ep.final_distance > SCENE_SUCCESS_M).astype(ep.final_distance.dtype)
        return (ep.final_distance + SCENE_MISS_COST * miss + SCENE_PATH_WEIGHT * excess
                + ep.collided.astype(ep.final_distance.dtype)).mean(axis=1)
    raise ValueError(f"objective {objective!r} is not computed from episodes")


def make_objective(setup, popsize: int):
    """``(cost, extras)``: ``cost(theta (P, n)) -> (P,)``; ``extras(best (n,)) -> dict of scalars``."""
    task, mlp = setup.task, setup.mlp
    train = jnp.asarray(setup.train_targets, jnp.float32)
    if setup.protocol.objective in ("distance", "report", "report-improved", "tracking", "scene"):
        evaluate = population_evaluator(task, mlp, train, popsize, **setup.split("train"))
        return (lambda theta: episode_cost(setup.protocol.objective, evaluate(theta))), (lambda best: {})
    if setup.protocol.objective != "imitation":
        raise ValueError(f"unknown objective {setup.protocol.objective!r}")
    if task.mode != "absolute":
        raise ValueError("the imitation objective needs a single-step (absolute) task")
    cost = _imitation_cost(task, mlp, setup.train_targets)
    held_out = _imitation_cost(task, mlp, setup.test_targets[:N_HELD_OUT_DEMOS])
    single = population_evaluator(task, mlp, train, 1)

    def extras(best: jax.Array) -> dict:
        return {"task_cost": single(best[None]).final_distance.mean(), "imitation_test": held_out(best[None])[0]}

    return cost, extras
