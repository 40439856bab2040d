"""The pick-and-place supervisor (thesis §3.3, §5.6): data set, costs and the 1000-episode evaluation.

Supervisor: a 12-20-4 MLP with a softmax over the four sub-tasks. The thesis fits it by CMA-ES to
(state, sub-task) pairs from scripted episodes (MSE to one-hot labels); ``success_cost`` instead
scores a supervisor by running whole episodes (beyond the thesis).
"""

from __future__ import annotations

import dataclasses
from functools import partial

import jax
import jax.numpy as jnp
import numpy as np

from neuroarm.controllers import MLP
from neuroarm.evaluate.rollout import final_states
from neuroarm.experiments.evaluation import controller_from_run
from neuroarm.experiments.protocols import THESIS_SECTOR
from neuroarm.tasks import ReachTask
from neuroarm.tasks.pick_place import N_DECISIONS, N_SUPERVISOR_INPUTS, OUTCOMES, SUBTASKS, PickPlace, outcomes, scripted

SUPERVISOR = MLP(N_SUPERVISOR_INPUTS, (20,), len(SUBTASKS), output="softmax")  # thesis §3.3: one hidden layer of 20
MIN_SEPARATION = 0.05  # m between object and target: closer, the object would already cover the target


@dataclasses.dataclass(frozen=True, eq=False)
class NetworkMover:
    """The movement routine: a multi-step network run from each episode's pose, ``(q0 (J, N), goal
    (3, N)) -> q (J, N)``. Hashed by identity (it holds the weights), so it can be static in ``jit``."""

    task: ReachTask
    mlp: object
    theta: jax.Array  # (1, n_params) or a compiled NEAT population of one

    def __call__(self, q0: jax.Array, goal: jax.Array) -> jax.Array:
        return final_states(self.task, self.mlp, self.theta, goal.T, None, q0.T).q[:, 0]


@dataclasses.dataclass(frozen=True)
class PolicyMover:
    """The movement routine as a state-feedback controller ``policy(task, state) -> action`` (e.g. the
    potential-field baseline) run for ``task.n_steps`` from each episode's pose."""

    task: ReachTask
    policy: object

    def __call__(self, q0: jax.Array, goal: jax.Array) -> jax.Array:
        state = self.task.reset(None, goal, None, q0)
        state, _ = jax.lax.scan(lambda s, _: (self.task.step(s, self.policy(self.task, s)), None), state, None,
                                length=self.task.n_steps)
        return state.q


def mover_from_run(run_dir) -> NetworkMover:
    _, task, controller, params = controller_from_run(run_dir)
    return NetworkMover(task, controller, params)


def sample_episodes(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Object and target floor positions (n, 2) each, uniform on the thesis floor sector, at
    least ``MIN_SEPARATION`` apart (the target is redrawn until it is)."""
    obj = THESIS_SECTOR.uniform(rng, n)[:, :2]
    target = THESIS_SECTOR.uniform(rng, n)[:, :2]
    close = np.linalg.norm(obj - target, axis=1) < MIN_SEPARATION
    while close.any():
        target[close] = THESIS_SECTOR.uniform(rng, int(close.sum()))[:, :2]
        close = np.linalg.norm(obj - target, axis=1) < MIN_SEPARATION
    return obj, target


@partial(jax.jit, static_argnums=0)
def _scripted(pp: PickPlace, obj: jax.Array, target: jax.Array):
    state, x, choices = pp.run(obj.T, target.T, scripted)
    return x, choices, outcomes(pp, state, choices)


def scripted_dataset(pp: PickPlace, n_episodes: int, seed: int) -> dict[str, np.ndarray]:
    """(state, sub-task) pairs of ``n_episodes`` scripted episodes, sub-tasks in the correct order
    (thesis §3.3: 5000 episodes give 20,000 pairs). ``x`` (4n, 12), ``y`` (4n,) in episode-major
    order, plus each episode's scripted ``outcome`` (index into OUTCOMES)."""
    obj, target = sample_episodes(np.random.default_rng(seed), n_episodes)
    x, y, outcome = _scripted(pp, jnp.asarray(obj, jnp.float32), jnp.asarray(target, jnp.float32))
    x = np.moveaxis(np.asarray(x), 2, 0).reshape(-1, N_SUPERVISOR_INPUTS)  # (E, 4, 12) -> (4E, 12)
    return {"x": x, "y": np.asarray(y).T.reshape(-1), "outcome": np.asarray(outcome)}


def supervisor_probs(mlp: MLP, theta: jax.Array, x: jax.Array) -> jax.Array:
    """Softmax outputs (4, P, N) of every network ``theta`` (P, n) on pairs ``x`` (12, N), equal to
    ``mlp.apply`` on ``x`` broadcast over the population (tested). Many pairs, few networks: the first layer of the whole population is one
    matrix product (P*20, 12) @ (12, N), about 2x faster on CPU than a batched product per network."""
    (w1, b1), *rest = mlp.unflatten(theta)
    p, n_in, n_hidden = w1.shape
    h = (jnp.moveaxis(w1, 2, 1).reshape(p * n_hidden, n_in) @ x + b1.reshape(-1, 1)).reshape(p, n_hidden, -1)
    for k, (w, b) in enumerate(rest):
        h = jnp.einsum("pin,pio->pon", jax.nn.relu(h), w) + b[:, :, None]
    return jax.nn.softmax(jnp.moveaxis(h, 1, 0), axis=0)


def label_cost(mlp: MLP, x: np.ndarray, y: np.ndarray):
    """``theta (P, n) -> (P,)``: mean squared error between the softmax outputs and one-hot labels."""
    xs, onehot = jnp.asarray(x.T, jnp.float32), jax.nn.one_hot(jnp.asarray(y), mlp.n_out).T[:, None, :]

    def cost(theta: jax.Array) -> jax.Array:
        return ((supervisor_probs(mlp, theta, xs) - onehot) ** 2).mean(axis=(0, 2))

    return cost


def accuracy(mlp: MLP, theta: np.ndarray, x: np.ndarray, y: np.ndarray) -> float:
    """Share of pairs whose largest output is the label."""
    p = supervisor_probs(mlp, jnp.asarray(theta, jnp.float32)[None], jnp.asarray(x.T, jnp.float32))[:, 0]
    return float((np.asarray(p.argmax(0)) == y).mean())


def supervised_choice(mlp: MLP, theta: jax.Array):
    """``choose(k, x (12, P or 1, E)) -> (P, E)``: each network's most probable sub-task (an input
    shared by the population, such as a decision tree's root, is broadcast over it)."""
    p = jax.tree.leaves(theta)[0].shape[0]
    return lambda k, x: mlp.apply(theta, jnp.broadcast_to(x, (x.shape[0], p, x.shape[2]))).argmax(axis=0)


@partial(jax.jit, static_argnums=(0, 1))
def _episodes(pp: PickPlace, mlp: MLP, theta: jax.Array, obj: jax.Array, target: jax.Array):
    p = jax.tree.leaves(theta)[0].shape[0]
    shape = (2, p, obj.shape[0])
    state, _, choices = pp.run(jnp.broadcast_to(obj.T[:, None], shape), jnp.broadcast_to(target.T[:, None], shape),
                               supervised_choice(mlp, theta))
    return outcomes(pp, state, choices), choices, jnp.linalg.norm(state.obj - state.target, axis=0)


def evaluate_supervisor(pp: PickPlace, theta: np.ndarray, n_episodes: int, seed: int, mlp: MLP = SUPERVISOR) -> dict:
    """Run ``n_episodes`` pick-and-place episodes with the supervisor: counts per outcome (they add
    up to ``n_episodes``: each episode is counted once, OUTCOMES order) and the sub-task sequences."""
    obj, target = sample_episodes(np.random.default_rng(seed), n_episodes)
    out, choices, miss = _episodes(pp, mlp, jnp.asarray(theta, jnp.float32)[None], jnp.asarray(obj, jnp.float32),
                                   jnp.asarray(target, jnp.float32))
    out, choices = np.asarray(out[0]), np.asarray(choices[:, 0])
    counts = {name: int((out == i).sum()) for i, name in enumerate(OUTCOMES)}
    wrong_at = [int((choices[k] != k).sum()) for k in range(N_DECISIONS)]
    return {"n_episodes": n_episodes, **counts, "wrong_choices_per_decision": wrong_at,
            "object_target_distance_m": {"mean": float(np.asarray(miss[0]).mean()),
                                         "p95": float(np.quantile(np.asarray(miss[0]), 0.95))},
            "episodes": {"object_xy": obj, "target_xy": target, "outcome": out, "choices": choices.T}}


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class DecisionTree:
    """Every sub-task sequence of fixed episodes, simulated once: with a deterministic world, an
    episode's course is fixed by its four choices, so a supervisor is scored by walking the tree.

    Node ``n`` of level k (0..4) is the state after choices c1..ck, ``n = c1 4^(k-1) + ... + ck``.
    """

    observations: tuple[jax.Array, ...]  # level k: (12, 4^k, E), the supervisor's input at decision k+1
    outcome: jax.Array  # (256, E) OUTCOMES index of each complete sequence


@partial(jax.jit, static_argnums=0)
def decision_tree(pp: PickPlace, obj: jax.Array, target: jax.Array) -> DecisionTree:
    """Simulate all 4 + 16 + 64 + 256 routine calls of each episode (``obj``, ``target`` (E, 2) m)."""
    n = len(SUBTASKS)
    state = jax.tree.map(lambda a: a[..., None, :], pp.reset(obj.T, target.T))  # batch (1, E)
    observations, paths = [], jnp.zeros((1, 0), jnp.int32)
    for _ in range(N_DECISIONS):
        observations.append(pp.observe(state))
        width = state.held.shape[0]
        state = jax.tree.map(lambda a: jnp.repeat(a, n, axis=-2), state)  # node 4m + c holds parent m
        choice = jnp.tile(jnp.arange(n), width)[:, None]
        state = pp.apply(state, jnp.broadcast_to(choice, state.held.shape))
        paths = jnp.concatenate([jnp.repeat(paths, n, axis=0), choice], axis=1)
    choices = jnp.broadcast_to(paths.T[:, :, None], (N_DECISIONS,) + state.held.shape)
    return DecisionTree(tuple(observations), outcomes(pp, state, choices))


def tree_outcomes(tree: DecisionTree, choose) -> jax.Array:
    """Outcome (P, E) of the supervisor ``choose(k, x (12, P, E)) -> (P, E)`` on the tree's episodes."""
    e = tree.outcome.shape[1]
    node = None
    for k, obs in enumerate(tree.observations):
        x = obs if node is None else obs[:, node, jnp.arange(e)]  # (12, 1, E) at the root, then (12, P, E)
        c = choose(k, x)
        node = c if node is None else node * len(SUBTASKS) + c
    return tree.outcome[node, jnp.arange(e)]


def success_cost(pp: PickPlace, mlp: MLP, obj: np.ndarray, target: np.ndarray):
    """``theta (P, n) -> (P,)``: 1 - share of successful episodes on fixed (object, target) pairs
    (beyond the thesis: the supervisor is scored on the task itself, no labels), by a
    :class:`DecisionTree` simulated once."""
    tree = decision_tree(pp, jnp.asarray(obj, jnp.float32), jnp.asarray(target, jnp.float32))

    def cost(theta: jax.Array) -> jax.Array:
        return 1.0 - (tree_outcomes(tree, supervised_choice(mlp, theta)) == 0).mean(axis=1)

    return cost
